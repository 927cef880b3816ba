#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/core/json.h>
#include <cubist/core/text.h>
#include <cubist/solids/shards.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace cubist::solids {

void CuttingSurface::at(double t, Point2& c, Point2& d) const
{
    const CuttingLineKey* a = &keys.front();
    const CuttingLineKey* b = a;
    double s = 0;
    if (t >= keys.back().frame) {
        a = b = &keys.back();
    } else if (t > keys.front().frame) {
        // the last key at or before t (keys are sorted; a search, not a walk: files may hold many)
        const auto it = std::upper_bound(keys.begin(), keys.end(), t,
                                         [](double x, const CuttingLineKey& k) { return x < k.frame; });
        a = &*(it - 1);
        b = &*it;
        s = (t - a->frame) / (b->frame - a->frame);
    }
    c = {a->center[0] + s * (b->center[0] - a->center[0]), a->center[1] + s * (b->center[1] - a->center[1])};
    Point2 da = a->direction, db = b->direction;
    const double la = std::hypot(da[0], da[1]), lb = std::hypot(db[0], db[1]);
    da = {da[0] / la, da[1] / la};
    db = {db[0] / lb, db[1] / lb};
    if (da[0] * db[0] + da[1] * db[1] < 0) db = {-db[0], -db[1]}; // a line has no sense: turn the short way
    d = {da[0] + s * (db[0] - da[0]), da[1] + s * (db[1] - da[1])};
    const double l = std::hypot(d[0], d[1]);
    d = l > 1e-12 ? Point2{d[0] / l, d[1] / l} : da;
}

std::vector<CuttingSurface> readCuttingLines(const std::string& path, int W, int H)
{
    return parseCuttingLines(readInputFile(path, kMaxTextInputBytes, "cutting-line"), path, W, H);
}

namespace {

std::string fmt(double v)
{
    std::ostringstream s;
    s << v;
    return s.str();
}

std::vector<CuttingSurface> cuttingLines(const nlohmann::json& j, const std::string& path)
{
    if (!j.is_object() || !j.contains("lines") || !j["lines"].is_array() || j["lines"].empty())
        throw ValueError(path + ": expected {\"lines\": [...]} with at least one line");
    if (j["lines"].size() > 64) throw ValueError(path + ": " + std::to_string(j["lines"].size()) + " lines; at most 64");
    std::vector<CuttingSurface> out;
    int li = 0;
    for (const auto& line : j["lines"]) {
        const std::string where = path + ": line " + std::to_string(li++);
        if (!line.is_object() || !line.contains("keys") || !line["keys"].is_array() || line["keys"].empty())
            throw ValueError(where + ": needs at least one key");
        CuttingSurface s;
        int ki = 0;
        for (const auto& k : line["keys"]) {
            const std::string w = where + " key " + std::to_string(ki++);
            if (!k.is_object()) throw ValueError(w + ": expected an object with frame, center and direction");
            auto vec2 = [&](const char* name, long long limit) {
                if (!k.contains(name) || !k[name].is_array() || k[name].size() != 2 || !k[name][0].is_number() ||
                    !k[name][1].is_number())
                    throw ValueError(w + ": \"" + name + "\" must be two numbers");
                const Point2 v{k[name][0].get<double>(), k[name][1].get<double>()};
                if (!(std::fabs(v[0]) <= double(limit) && std::fabs(v[1]) <= double(limit)))
                    throw ValueError(w + ": \"" + name + "\" (" + fmt(v[0]) + ", " + fmt(v[1]) +
                                     ") is out of range (expected components within +-" + std::to_string(limit) + ")");
                return v;
            };
            if (!k.contains("frame") || !k["frame"].is_number()) throw ValueError(w + ": needs a numeric \"frame\"");
            CuttingLineKey key;
            key.frame = k["frame"].get<double>();
            if (!(std::fabs(key.frame) <= double(kMaxKeyFrame)))
                throw ValueError(w + ": \"frame\" " + fmt(key.frame) + " is out of range (expected a frame in [-" +
                                 std::to_string(kMaxKeyFrame) + ", " + std::to_string(kMaxKeyFrame) + "])");
            key.center = vec2("center", kMaxCentre);
            key.direction = vec2("direction", kMaxDirection);
            if (!(std::hypot(key.direction[0], key.direction[1]) > 1e-9))
                throw ValueError(w + ": direction has zero length (a cutting line needs two distinct points)");
            s.keys.push_back(key);
        }
        std::stable_sort(s.keys.begin(), s.keys.end(), [](const auto& a, const auto& b) { return a.frame < b.frame; });
        out.push_back(std::move(s));
    }
    return out;
}

} // namespace

std::vector<CuttingSurface> parseCuttingLines(const std::string& text, const std::string& name, int W, int H)
{
    const std::string path = printable(name);
    const nlohmann::json j = parseJson(text, name);
    try {
        (void)W, (void)H; // lines are not limited to the frame (issue 10); the size stays in the API
        return cuttingLines(j, path);
    } catch (const nlohmann::json::exception& e) { // every access is checked first; this is a guard
        throw ValueError(path + ": unexpected JSON (" + jsonMessage(e) + ")");
    }
}

namespace {

double polygonArea(const std::vector<Point2>& v)
{
    double a = 0;
    for (std::size_t i = 0; i < v.size(); ++i) {
        const auto& p = v[i];
        const auto& q = v[(i + 1) % v.size()];
        a += p[0] * q[1] - q[0] * p[1];
    }
    return 0.5 * a;
}

/// Keeps the part of `poly` on the side `keepLeft` of the line (c, d); edges created on the
/// line are tagged `line`.
ShardPolygon clip(const ShardPolygon& poly, const Point2& c, const Point2& d, int line, bool keepLeft)
{
    ShardPolygon out;
    out.id = poly.id | (keepLeft ? (std::uint64_t(1) << line) : 0);
    const std::size_t n = poly.vertices.size();
    auto side = [&](const Point2& p) {
        const double s = d[0] * (p[1] - c[1]) - d[1] * (p[0] - c[0]);
        return keepLeft ? s : -s;
    };
    for (std::size_t i = 0; i < n; ++i) {
        const Point2& p = poly.vertices[i];
        const Point2& q = poly.vertices[(i + 1) % n];
        const double sp = side(p), sq = side(q);
        if (sp >= 0) {
            out.vertices.push_back(p);
            out.edgeLine.push_back(sq >= 0 ? poly.edgeLine[i] : poly.edgeLine[i]);
        }
        if ((sp >= 0) != (sq >= 0)) { // the edge crosses the line
            const double s = sp / (sp - sq);
            out.vertices.push_back({p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1])});
            // entering the kept side: the part continues along the old edge; leaving: along the line
            out.edgeLine.push_back(sp >= 0 ? line : poly.edgeLine[i]);
        }
    }
    out.area = out.vertices.size() >= 3 ? std::fabs(polygonArea(out.vertices)) : 0;
    return out;
}

} // namespace

std::vector<ShardPolygon> shardsAt(const std::vector<CuttingSurface>& lines, double W, double H, double t)
{
    if (lines.size() > 64) throw ValueError("shards: " + std::to_string(lines.size()) + " cutting lines; at most 64");
    ShardPolygon frame;
    frame.vertices = {{0, 0}, {0, H}, {W, H}, {W, 0}}; // counter-clockwise with y down as stored
    frame.edgeLine = {-1, -1, -1, -1};
    frame.area = W * H;
    std::vector<ShardPolygon> faces{frame};
    const double minArea = 1e-9 * W * H;
    for (std::size_t i = 0; i < lines.size(); ++i) {
        Point2 c, d;
        lines[i].at(t, c, d);
        std::vector<ShardPolygon> next;
        next.reserve(faces.size() * 2);
        for (const auto& f : faces)
            for (bool left : {false, true}) {
                ShardPolygon part = clip(f, c, d, int(i), left);
                if (part.area > minArea) next.push_back(std::move(part));
            }
        faces = std::move(next);
    }
    std::sort(faces.begin(), faces.end(), [](const auto& a, const auto& b) { return a.id < b.id; });
    return faces;
}

bool shardAt(const std::vector<CuttingSurface>& lines, double W, double H, double t, std::uint64_t id, ShardPolygon& out)
{
    if (lines.size() > 64) throw ValueError("shards: " + std::to_string(lines.size()) + " cutting lines; at most 64");
    if (lines.size() < 64 && id >> lines.size() != 0) return false;
    ShardPolygon face; // shardsAt's lineage of this face: the same clips in the same order
    face.vertices = {{0, 0}, {0, H}, {W, H}, {W, 0}};
    face.edgeLine = {-1, -1, -1, -1};
    face.area = W * H;
    const double minArea = 1e-9 * W * H;
    for (std::size_t i = 0; i < lines.size(); ++i) {
        Point2 c, d;
        lines[i].at(t, c, d);
        face = clip(face, c, d, int(i), (id >> i & 1) != 0);
        if (!(face.area > minArea)) return false;
    }
    out = std::move(face);
    return true;
}

std::uint64_t shardIdAt(const std::vector<CuttingSurface>& lines, double t, Point2 p)
{
    std::uint64_t id = 0;
    for (std::size_t i = 0; i < lines.size(); ++i) {
        Point2 c, d;
        lines[i].at(t, c, d);
        if (d[0] * (p[1] - c[1]) - d[1] * (p[0] - c[0]) > 0) id |= std::uint64_t(1) << i;
    }
    return id;
}

std::vector<Solid> shardSolids(const std::vector<CuttingSurface>& lines, int W, int H, int D,
                               const std::function<std::array<float, 3>(double, double, double)>& colour, double spacing)
{
    if (W < 1 || H < 1 || D < 1) throw ValueError("shard solids: the cube is empty");
    struct Samples {
        int first = -1, last = -1;
        std::vector<double> present, cx, cy, area, r, g, b;
    };
    std::map<std::uint64_t, Samples> byId;
    for (int t = 0; t < D; ++t) {
        for (const auto& s : shardsAt(lines, W, H, t)) {
            Samples& m = byId[s.id];
            if (m.first < 0) m.first = t;
            // frames the shard missed since it was last seen hold its last values, absent
            for (int u = m.last + 1; m.last >= 0 && u < t; ++u) {
                m.present.push_back(0);
                for (auto* v : {&m.cx, &m.cy, &m.area, &m.r, &m.g, &m.b})
                    if (!v->empty()) v->push_back(v->back());
            }
            m.last = t;
            double ax = 0, ay = 0, a2 = 0; // polygon centroid
            for (std::size_t k = 0; k < s.vertices.size(); ++k) {
                const auto& p = s.vertices[k];
                const auto& q = s.vertices[(k + 1) % s.vertices.size()];
                const double c = p[0] * q[1] - q[0] * p[1];
                a2 += c;
                ax += (p[0] + q[0]) * c;
                ay += (p[1] + q[1]) * c;
            }
            const double cx = ax / (3 * a2), cy = ay / (3 * a2);
            m.present.push_back(1);
            m.cx.push_back(cx);
            m.cy.push_back(cy);
            m.area.push_back(s.area);
            if (colour) {
                const auto c = colour(cx, cy, t);
                m.r.push_back(c[0]);
                m.g.push_back(c[1]);
                m.b.push_back(c[2]);
            }
        }
    }
    std::vector<Solid> out;
    for (const auto& [id, m] : byId) {
        Solid s;
        s.kind = SolidKind::Shard;
        s.id = id;
        s.t0 = m.first;
        s.t1 = m.last;
        s.tracks.emplace_back("present", fitFrames(m.first, m.present, spacing));
        s.tracks.emplace_back("cx", fitFrames(m.first, m.cx, spacing));
        s.tracks.emplace_back("cy", fitFrames(m.first, m.cy, spacing));
        s.tracks.emplace_back("area", fitFrames(m.first, m.area, spacing));
        if (colour) {
            s.tracks.emplace_back("r", fitFrames(m.first, m.r, spacing, kColourFit));
            s.tracks.emplace_back("g", fitFrames(m.first, m.g, spacing, kColourFit));
            s.tracks.emplace_back("b", fitFrames(m.first, m.b, spacing, kColourFit));
        }
        out.push_back(std::move(s));
    }
    return out;
}

Point2 shardFlow(const std::vector<CuttingSurface>& lines, const std::vector<ShardPolygon>& shards, double t, Point2 p,
                 double eps)
{
    const std::uint64_t id = shardIdAt(lines, t, p);
    const auto it = std::lower_bound(shards.begin(), shards.end(), id,
                                     [](const ShardPolygon& s, std::uint64_t v) { return s.id < v; });
    if (it == shards.end() || it->id != id) return {0, 0}; // p on a vanishing sliver
    const ShardPolygon& s = *it;
    double wsum = 0, fx = 0, fy = 0;
    for (std::size_t k = 0; k < s.vertices.size(); ++k) {
        const int li = s.edgeLine[k];
        if (li < 0) continue; // the frame's edges weigh 0
        const Point2& a = s.vertices[k];
        const Point2& b = s.vertices[(k + 1) % s.vertices.size()];
        const double len = std::hypot(b[0] - a[0], b[1] - a[1]);
        Point2 c0, d0, c1, d1;
        lines[li].at(t, c0, d0);
        lines[li].at(t + 1, c1, d1);
        const double dist = std::fabs(d0[0] * (p[1] - c0[1]) - d0[1] * (p[0] - c0[0]));
        const double w = len / (dist + eps);
        const double omega = d0[0] * d1[1] - d0[1] * d1[0]; // sin of the turn from t to t + 1
        const double vx = (c1[0] - c0[0]) - omega * (p[1] - c0[1]);
        const double vy = (c1[1] - c0[1]) + omega * (p[0] - c0[0]);
        fx += w * vx;
        fy += w * vy;
        wsum += w;
    }
    if (!(wsum > 0)) return {0, 0};
    return {fx / wsum, fy / wsum};
}

} // namespace cubist::solids
