#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/core/json.h>
#include <cubist/core/memory.h>
#include <cubist/core/text.h>
#include <cubist/volume/plane.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <sstream>

namespace cubist::volume {
namespace {

std::string str(Vec3 v)
{
    std::ostringstream s;
    s << v.x << "," << v.y << "," << v.z;
    return s.str();
}

/// Largest absolute component: a direction is any vector whose largest component is finite
/// and non-zero, whatever its scale (1e300 and 1e-150 alike).
double maxComponent(Vec3 v) { return std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)}); }

Vec3 normalized(Vec3 v, const std::string& what)
{
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z))
        throw ValueError(what + " " + str(v) + " is not finite");
    const double m = maxComponent(v);
    if (!(m > 0)) throw ValueError(what + " " + str(v) + " has zero length");
    // Divided by the largest component first (each quotient in [-1, 1]), so that squaring
    // neither overflows (1e300) nor underflows (1e-150) on the way to the unit vector.
    const Vec3 s{v.x / m, v.y / m, v.z / m};
    return (1.0 / length(s)) * s;
}

/// Output size from a plane's extent in voxels and the user's request (0 = choose), computed
/// in double and refused beyond kMaxPlaneSide before it is turned into ints.
std::pair<int, int> outputSize(double extW, double extH, int outW, int outH, const std::string& what)
{
    double w = outW, h = outH;
    if (outW <= 0 && outH <= 0) {
        w = std::max(1.0, std::round(extW));
        h = std::max(1.0, std::round(extH));
    } else if (outW <= 0) {
        w = std::max(1.0, std::round(outH * extW / extH));
    } else if (outH <= 0) {
        h = std::max(1.0, std::round(outW * extH / extW));
    }
    if (!(w <= kMaxPlaneSide && h <= kMaxPlaneSide)) {
        std::ostringstream s;
        s << what << ": the slice would be " << w << "x" << h << " pixels; at most " << kMaxPlaneSide
          << " on each side (give a smaller plane, extent or output size)";
        throw ValueError(s.str());
    }
    // one RGBA float image of it, the most a slice holds per frame
    checkMemory(w * h * 16, what + ": a " + std::to_string(int(w)) + "x" + std::to_string(int(h)) + " slice");
    return {int(w), int(h)};
}

SliceGeometry fromCorners(Vec3 p0, Vec3 p1, Vec3 p2, int outW, int outH)
{
    const Vec3 U = p1 - p0, V = p2 - p0;
    if (length(cross(U, V)) < 1e-9 * std::max(1.0, length(U) * length(V)))
        throw ValueError("plane through " + str(p0) + "; " + str(p1) + "; " + str(p2) +
                         ": the three points are collinear");
    const auto [w, h] = outputSize(length(U), length(V), outW, outH,
                                   "plane through " + str(p0) + "; " + str(p1) + "; " + str(p2));
    SliceGeometry g;
    g.origin = p0;
    g.width = w;
    g.height = h;
    g.du = (1.0 / w) * U;
    g.dv = (1.0 / h) * V;
    return g;
}

/// Right and down axes of a plane with normal n and up vector `up` (right x down = n).
void planeAxes(Vec3 n, Vec3 up, Vec3& right, Vec3& down)
{
    n = normalized(n, "plane normal");
    if (maxComponent(up) == 0) up = std::abs(n.y) < 0.9 ? Vec3(0, -1, 0) : Vec3(0, 0, -1);
    else up = normalized(up, "plane up vector"); // unit, so that "parallel" below is relative
    const Vec3 r = cross(n, up);
    if (length(r) < 1e-9)
        throw ValueError("plane up vector " + str(up) + " is parallel to the normal " + str(n));
    right = normalized(r, "plane right axis");
    down = cross(n, right);
}

} // namespace

PlaneSpec PlaneSpec::time(double t)
{
    PlaneSpec p;
    p.kind = Kind::Time;
    p.value = t;
    return p;
}
PlaneSpec PlaneSpec::xt(double y)
{
    PlaneSpec p;
    p.kind = Kind::XT;
    p.value = y;
    return p;
}
PlaneSpec PlaneSpec::yt(double x)
{
    PlaneSpec p;
    p.kind = Kind::YT;
    p.value = x;
    return p;
}
PlaneSpec PlaneSpec::pointNormal(Vec3 c, Vec3 n, Vec3 up)
{
    PlaneSpec p;
    p.kind = Kind::PointNormal;
    p.center = c;
    p.normal = n;
    p.up = up;
    return p;
}
PlaneSpec PlaneSpec::threePoints(Vec3 a, Vec3 b, Vec3 c)
{
    PlaneSpec p;
    p.kind = Kind::ThreePoints;
    p.p0 = a;
    p.p1 = b;
    p.p2 = c;
    return p;
}

std::string PlaneSpec::describe() const
{
    std::ostringstream s;
    switch (kind) {
    case Kind::Time: s << "time slice t=" << value; break;
    case Kind::XT: s << "x-t slice y=" << value; break;
    case Kind::YT: s << "y-t slice x=" << value; break;
    case Kind::PointNormal: s << "plane at " << str(center) << " normal " << str(normal); break;
    case Kind::ThreePoints: s << "plane " << str(p0) << "; " << str(p1) << "; " << str(p2); break;
    }
    return s.str();
}

SliceGeometry resolvePlane(const PlaneSpec& p, const CubeInfo& d, int outW, int outH)
{
    const double W = d.width, H = d.height, D = d.depth;
    if (W <= 0 || H <= 0 || D <= 0) throw ValueError(d.source + ": cube is empty");
    switch (p.kind) {
    case PlaneSpec::Kind::Time:
        return fromCorners({-0.5, -0.5, p.value}, {W - 0.5, -0.5, p.value}, {-0.5, H - 0.5, p.value},
                           outW, outH);
    case PlaneSpec::Kind::XT:
        return fromCorners({-0.5, p.value, -0.5}, {W - 0.5, p.value, -0.5}, {-0.5, p.value, D - 0.5},
                           outW, outH);
    case PlaneSpec::Kind::YT:
        return fromCorners({p.value, -0.5, -0.5}, {p.value, -0.5, D - 0.5}, {p.value, H - 0.5, -0.5},
                           outW, outH);
    case PlaneSpec::Kind::ThreePoints: return fromCorners(p.p0, p.p1, p.p2, outW, outH);
    case PlaneSpec::Kind::PointNormal: {
        Vec3 right, down;
        planeAxes(p.normal, p.up, right, down);
        double u0, u1, v0, v1;
        if (p.extentW > 0 && p.extentH > 0) {
            u0 = -p.extentW / 2;
            u1 = p.extentW / 2;
            v0 = -p.extentH / 2;
            v1 = p.extentH / 2;
        } else { // fit the projection of the cube's eight corners
            u0 = v0 = 1e300;
            u1 = v1 = -1e300;
            for (int c = 0; c < 8; ++c) {
                const Vec3 q{(c & 1) ? W - 0.5 : -0.5, (c & 2) ? H - 0.5 : -0.5,
                             (c & 4) ? D - 0.5 : -0.5};
                const double u = dot(q - p.center, right), v = dot(q - p.center, down);
                u0 = std::min(u0, u);
                u1 = std::max(u1, u);
                v0 = std::min(v0, v);
                v1 = std::max(v1, v);
            }
        }
        const Vec3 o = p.center + u0 * right + v0 * down;
        return fromCorners(o, o + (u1 - u0) * right, o + (v1 - v0) * down, outW, outH);
    }
    }
    throw ValueError("unknown plane kind");
}

namespace {

Vec3 jsonVec3(const nlohmann::json& j, const std::string& where)
{
    if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() || !j[2].is_number())
        throw ValueError(where + ": expected an array of three numbers");
    return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

/// A resolved lattice as centre, normal, up and extent: the form keys interpolate in.
PlaneSpec canonical(const SliceGeometry& g)
{
    const Vec3 U = double(g.width) * g.du, V = double(g.height) * g.dv;
    PlaneSpec p = PlaneSpec::pointNormal(g.origin + 0.5 * U + 0.5 * V,
                                         cross(normalized(U, "plane axis"), normalized(V, "plane axis")),
                                         -1.0 * normalized(V, "plane axis"));
    p.extentW = length(U);
    p.extentH = length(V);
    return p;
}

} // namespace

namespace {

std::string num(double v)
{
    std::ostringstream s;
    s << v;
    return s.str();
}

const std::string kCoordinateRange = "coordinates within +-" + std::to_string(kMaxPlaneCoordinate) + " voxels";
const std::string kComponentRange = "components within +-" + std::to_string(kMaxPlaneCoordinate);

/// A number of key `k` bounded to +-limit.
double boundedNumber(const nlohmann::json& k, const char* name, const std::string& where, double limit,
                     const std::string& range)
{
    const auto it = k.find(name);
    if (it == k.end() || !it->is_number()) throw ValueError(where + ": \"" + name + "\" must be a number");
    const double v = it->get<double>();
    if (!(std::fabs(v) <= limit))
        throw ValueError(where + ": \"" + name + "\" " + num(v) + " is out of range (expected " + range + ")");
    return v;
}

/// Three numbers, each within +-limit.
Vec3 boundedVec3(const nlohmann::json& j, const std::string& where, double limit, const std::string& range)
{
    const Vec3 v = jsonVec3(j, where);
    if (!(std::fabs(v.x) <= limit && std::fabs(v.y) <= limit && std::fabs(v.z) <= limit))
        throw ValueError(where + " " + str(v) + ": out of range (expected " + range + ")");
    return v;
}

std::vector<PlaneKey> planeKeys(const nlohmann::json& j, const std::string& path, int& frames)
{
    if (!j.is_object() || !j.contains("keys") || !j["keys"].is_array() || j["keys"].empty())
        throw ValueError(path + ": expected {\"keys\": [...]} with at least one key");
    const double coord = double(kMaxPlaneCoordinate);
    const std::string frameRange = "a frame in [-" + std::to_string(kMaxPlaneFrames) + ", " +
                                   std::to_string(kMaxPlaneFrames) + "]";
    std::vector<PlaneKey> keys;
    int i = 0;
    for (const auto& k : j["keys"]) {
        const std::string where = path + ": key " + std::to_string(i++);
        if (!k.is_object() || !k.contains("frame") || !k["frame"].is_number())
            throw ValueError(where + ": needs a numeric \"frame\"");
        PlaneKey key;
        key.file = path;
        key.index = i - 1;
        key.frame = boundedNumber(k, "frame", where, double(kMaxPlaneFrames), frameRange);
        auto value = [&](const char* name) { return boundedNumber(k, name, where, coord, kCoordinateRange); };
        auto point = [&](const nlohmann::json& v, const std::string& w) { return boundedVec3(v, w, coord, kCoordinateRange); };
        auto direction = [&](const nlohmann::json& v, const std::string& w, bool nonZero) {
            const Vec3 d = boundedVec3(v, w, coord, kComponentRange);
            if (nonZero && !(maxComponent(d) > 0)) throw ValueError(w + " " + str(d) + ": has zero length (expected a non-zero vector)");
            return d;
        };
        if (k.contains("time")) key.plane = PlaneSpec::time(value("time"));
        else if (k.contains("xt")) key.plane = PlaneSpec::xt(value("xt"));
        else if (k.contains("yt")) key.plane = PlaneSpec::yt(value("yt"));
        else if (k.contains("points")) {
            const auto& p = k["points"];
            if (!p.is_array() || p.size() != 3)
                throw ValueError(where + ": \"points\" needs three points");
            key.plane = PlaneSpec::threePoints(point(p[0], where + " points[0]"), point(p[1], where + " points[1]"),
                                               point(p[2], where + " points[2]"));
        } else if (k.contains("center") && k.contains("normal")) {
            key.plane = PlaneSpec::pointNormal(point(k["center"], where + " center"),
                                               direction(k["normal"], where + " normal", true),
                                               k.contains("up") ? direction(k["up"], where + " up", false)
                                                                : Vec3{0, 0, 0});
            if (k.contains("extent")) {
                const auto& e = k["extent"];
                if (!e.is_array() || e.size() != 2 || !e[0].is_number() || !e[1].is_number() ||
                    !(e[0].get<double>() > 0) || !(e[1].get<double>() > 0))
                    throw ValueError(where + ": \"extent\" must be two positive numbers");
                const double w = e[0].get<double>(), h = e[1].get<double>();
                if (!(w <= kMaxPlaneSide && h <= kMaxPlaneSide))
                    throw ValueError(where + ": \"extent\" " + num(w) + "x" + num(h) + " is out of range (expected at most " +
                                     std::to_string(kMaxPlaneSide) + " voxels on each side)");
                key.plane.extentW = w;
                key.plane.extentH = h;
            }
        } else {
            throw ValueError(where + ": needs one of time, xt, yt, points, or center+normal");
        }
        keys.push_back(key);
    }
    std::stable_sort(keys.begin(), keys.end(),
                     [](const PlaneKey& a, const PlaneKey& b) { return a.frame < b.frame; });
    const std::string framesRange = "an integer in [1, " + std::to_string(kMaxPlaneFrames) + "]";
    if (j.contains("frames")) {
        const auto& f = j["frames"];
        if (!f.is_number_integer())
            throw ValueError(path + ": \"frames\" " + (f.is_number() ? num(f.get<double>()) : std::string("")) +
                             (f.is_number() ? " " : "") + "must be " + framesRange);
        const bool big = f.is_number_unsigned() ? f.get<std::uint64_t>() > std::uint64_t(kMaxPlaneFrames)
                                                : f.get<std::int64_t>() > kMaxPlaneFrames;
        const bool small = !f.is_number_unsigned() && f.get<std::int64_t>() < 1;
        if (big || small)
            throw ValueError(path + ": \"frames\" " + f.dump() + " is out of range (expected " + framesRange + ")");
        frames = int(f.get<std::int64_t>());
    } else {
        const double last = std::floor(keys.back().frame) + 1;
        if (last < 1)
            throw ValueError(path + ": the last key is at frame " + num(keys.back().frame) +
                             ", so the sequence has no frames (give \"frames\", or a key at frame 0 or later)");
        if (last > kMaxPlaneFrames)
            throw ValueError(path + ": the last key at frame " + num(keys.back().frame) + " makes " + num(last) +
                             " frames; at most " + std::to_string(kMaxPlaneFrames) + " (give \"frames\")");
        frames = int(last);
    }
    return keys;
}

} // namespace

std::vector<PlaneKey> parsePlaneKeys(const std::string& text, const std::string& name, int& frames)
{
    const std::string path = printable(name);
    const nlohmann::json j = parseJson(text, name);
    try {
        return planeKeys(j, path, frames);
    } catch (const nlohmann::json::exception& e) { // every access is checked first; this is a guard
        throw ValueError(path + ": unexpected JSON (" + jsonMessage(e) + ")");
    }
}

std::vector<PlaneKey> readPlaneKeys(const std::string& path, int& frames)
{
    return parsePlaneKeys(readInputFile(path, kMaxTextInputBytes, "keyframe"), path, frames);
}

SliceGeometry interpolatePlane(const std::vector<PlaneKey>& keys, double T, const CubeInfo& dims,
                               int outW, int outH)
{
    if (keys.empty()) throw ValueError("keyed plane has no keys");
    // errors of a key's plane name the file and the key
    auto named = [&](const std::string& where, const auto& f) {
        try {
            return f();
        } catch (const ValueError& e) {
            if (where.empty()) throw;
            throw ValueError(where + ": " + e.what());
        }
    };
    auto keyName = [&](std::size_t i) {
        return keys[i].file.empty() ? std::string() : keys[i].file + ": key " + std::to_string(keys[i].index);
    };
    // The output size is that of the first key (or the user's), fixed over the sequence.
    const SliceGeometry first = named(keyName(0), [&] { return resolvePlane(keys.front().plane, dims, outW, outH); });
    outW = first.width;
    outH = first.height;
    auto at = [&](std::size_t i) {
        return named(keyName(i), [&] { return canonical(resolvePlane(keys[i].plane, dims, outW, outH)); });
    };
    if (keys.size() == 1 || T <= keys.front().frame) return resolvePlane(at(0), dims, outW, outH);
    if (T >= keys.back().frame) return resolvePlane(at(keys.size() - 1), dims, outW, outH);
    // the last key before T (keys are sorted; a search, not a walk: a file may hold many)
    const auto it = std::lower_bound(keys.begin(), keys.end(), T,
                                     [](const PlaneKey& k, double x) { return k.frame < x; });
    const std::size_t i = std::size_t(it - keys.begin()) - 1;
    const double span = keys[i + 1].frame - keys[i].frame;
    const double s = span > 0 ? (T - keys[i].frame) / span : 1.0;
    const PlaneSpec a = at(i), b = at(i + 1);
    PlaneSpec p = PlaneSpec::pointNormal(lerp(a.center, b.center, s), lerp(a.normal, b.normal, s),
                                         lerp(a.up, b.up, s));
    p.extentW = a.extentW + s * (b.extentW - a.extentW);
    p.extentH = a.extentH + s * (b.extentH - a.extentH);
    const std::string between = keyName(i).empty() ? std::string()
                                                   : keyName(i) + " and key " + std::to_string(keys[i + 1].index) +
                                                         " (between them at output frame " + num(T) + ")";
    return named(between, [&] { return resolvePlane(p, dims, outW, outH); });
}

} // namespace cubist::volume
