#include <cubist/style/params.h>

#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/core/json.h>
#include <cubist/core/text.h>
#include <cubist/style/transfer.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

namespace cubist::style {

using nlohmann::json;

namespace {

std::string fmt(double v)
{
    std::ostringstream s;
    s << v;
    return s.str();
}

/// JSON text of `j`, stopping once past `limit` characters (never the whole of a large value).
/// Recursion is bounded: every value comes from parseJson, nested at most kMaxJsonDepth deep.
void briefTo(const json& j, std::string& out, std::size_t limit)
{
    const auto text = [](const json& v) { return v.dump(-1, ' ', false, json::error_handler_t::replace); };
    if (out.size() > limit) return;
    if (j.is_object()) {
        out += '{';
        for (auto it = j.begin(); it != j.end() && out.size() <= limit; ++it) {
            if (it != j.begin()) out += ',';
            out += text(json(it.key().substr(0, limit))) + ':';
            briefTo(it.value(), out, limit);
        }
        out += '}';
    } else if (j.is_array()) {
        out += '[';
        for (auto it = j.begin(); it != j.end() && out.size() <= limit; ++it) {
            if (it != j.begin()) out += ',';
            briefTo(*it, out, limit);
        }
        out += ']';
    } else if (j.is_string()) {
        out += text(json(j.get_ref<const std::string&>().substr(0, limit + 1)));
    } else {
        out += text(j);
    }
}

/// At most about 40 characters of `j` as JSON, "..." where cut, escaped for one line.
std::string brief(const json& j)
{
    constexpr std::size_t kQuote = 40;
    std::string out;
    briefTo(j, out, kQuote);
    if (out.size() > kQuote) {
        std::size_t cut = kQuote;
        while (cut > 0 && (static_cast<unsigned char>(out[cut]) & 0xC0) == 0x80) --cut; // not inside a UTF-8 character
        out = out.substr(0, cut) + "...";
    }
    return printable(out);
}

/// One object of the file: reads known keys with their ranges, then rejects the rest.
class Section {
public:
    /// `file` is printable already.
    Section(const json& j, std::string file, std::string prefix) : mJ(j), mFile(std::move(file)), mPrefix(std::move(prefix))
    {
        if (!mJ.is_object())
            throw ValueError(mFile + ": " + (mPrefix.empty() ? "the style file" : mPrefix.substr(0, mPrefix.size() - 1)) +
                             " = " + brief(mJ) + ": expected an object");
    }
    [[noreturn]] void fail(const std::string& key, const std::string& what) const
    {
        const auto it = mJ.find(key);
        throw ValueError(mFile + ": " + mPrefix + key + (it == mJ.end() ? "" : " = " + brief(*it)) + ": " + what);
    }
    const json* get(const std::string& key)
    {
        mAllowed.insert(key);
        auto it = mJ.find(key);
        return it == mJ.end() ? nullptr : &*it;
    }
    /// lo < v <= hi when lowOpen, else lo <= v <= hi.
    void num(const std::string& key, double& v, double lo, double hi, bool lowOpen = false)
    {
        const json* j = get(key);
        if (!j) return;
        const std::string range = std::string(lowOpen ? "(" : "[") + fmt(lo) + ", " + fmt(hi) + "]";
        if (!j->is_number()) fail(key, "expected a number in " + range);
        const double x = j->get<double>();
        if (!std::isfinite(x) || (lowOpen ? x <= lo : x < lo) || x > hi) fail(key, "expected a number in " + range);
        v = x;
    }
    void integer(const std::string& key, int& v, int lo, int hi)
    {
        const json* j = get(key);
        if (!j) return;
        if (!j->is_number_integer() || j->get<long long>() < lo || j->get<long long>() > hi)
            fail(key, "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
        v = j->get<int>();
    }
    void seed(const std::string& key, std::uint64_t& v)
    {
        const json* j = get(key);
        if (!j) return;
        if (!j->is_number_unsigned()) fail(key, "expected a non-negative integer");
        v = j->get<std::uint64_t>();
    }
    void str(const std::string& key, std::string& v, std::vector<std::string> allowed = {}, bool orFile = false)
    {
        const json* j = get(key);
        if (!j) return;
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        if (orFile) list += (list.empty() ? "" : " or ") + std::string("an image file");
        if (!j->is_string()) fail(key, allowed.empty() && !orFile ? "expected a string" : "expected " + list);
        const std::string x = j->get<std::string>();
        if (!allowed.empty() && !orFile && std::find(allowed.begin(), allowed.end(), x) == allowed.end())
            fail(key, "expected " + list);
        if (orFile && x.empty()) fail(key, "expected " + list);
        v = x;
    }
    /// An enumeration spelled in JSON by `names` (value, spelling), in the order listed.
    template <class E>
    void choice(const std::string& key, E& v, const std::vector<std::pair<E, const char*>>& names)
    {
        std::vector<std::string> allowed;
        for (const auto& [e, n] : names) allowed.push_back(n);
        std::string s;
        for (const auto& [e, n] : names)
            if (e == v) s = n;
        str(key, s, allowed);
        for (const auto& [e, n] : names)
            if (s == n) v = e;
    }
    void strings(const std::string& key, std::vector<std::string>& v)
    {
        const json* j = get(key);
        if (!j) return;
        if (!j->is_array()) fail(key, "expected an array of file names");
        std::vector<std::string> out;
        for (const auto& e : *j) {
            if (!e.is_string() || e.get<std::string>().empty()) fail(key, "expected an array of file names");
            out.push_back(e.get<std::string>());
        }
        v = out;
    }
    template <std::size_t N, class T>
    void array(const std::string& key, std::array<T, N>& v, double lo, double hi)
    {
        const json* j = get(key);
        if (!j) return;
        const std::string what = "expected " + std::to_string(N) + " numbers in [" + fmt(lo) + ", " + fmt(hi) + "]";
        if (!j->is_array() || j->size() != N) fail(key, what);
        std::array<T, N> out;
        for (std::size_t i = 0; i < N; ++i) {
            if (!(*j)[i].is_number()) fail(key, what);
            const double x = (*j)[i].get<double>();
            if (!std::isfinite(x) || x < lo || x > hi) fail(key, what);
            out[i] = T(x);
        }
        v = out;
    }
    /// A vector of 3 numbers in [lo, hi], not all zero.
    void nonZero(const std::string& key, std::array<double, 3>& v, double lo, double hi)
    {
        array(key, v, lo, hi);
        if (v[0] == 0 && v[1] == 0 && v[2] == 0) fail(key, "expected a non-zero vector");
    }
    /// [[T, value], ...] with T strictly increasing.
    void keys(const std::string& key, std::vector<std::array<double, 2>>& v, double lo, double hi)
    {
        const json* j = get(key);
        if (!j) return;
        const std::string what = "expected [[T, value], ...] with T increasing and values in [" + fmt(lo) + ", " + fmt(hi) + "]";
        if (!j->is_array()) fail(key, what);
        std::vector<std::array<double, 2>> out;
        for (const auto& e : *j) {
            if (!e.is_array() || e.size() != 2 || !e[0].is_number() || !e[1].is_number()) fail(key, what);
            const double T = e[0].get<double>(), x = e[1].get<double>();
            if (!std::isfinite(T) || !std::isfinite(x) || x < lo || x > hi) fail(key, what);
            if (!out.empty() && !(T > out.back()[0])) fail(key, what);
            out.push_back({T, x});
        }
        v = out;
    }
    void boolean(const std::string& key, bool& v)
    {
        const json* j = get(key);
        if (!j) return;
        if (!j->is_boolean()) fail(key, "expected true or false");
        v = j->get<bool>();
    }
    /// [[u, r, g, b], ...]: at least two, u strictly increasing from 0 to 1, all in [0, 1].
    void points(const std::string& key, std::vector<std::array<double, 4>>& v)
    {
        const json* j = get(key);
        if (!j) return;
        const std::string what = "expected [] or [[u, r, g, b], ...] (sRGB, all in [0, 1]) with u rising from 0 to 1";
        if (!j->is_array() || j->size() == 1) fail(key, what);
        std::vector<std::array<double, 4>> out;
        for (const auto& e : *j) {
            if (!e.is_array() || e.size() != 4) fail(key, what);
            std::array<double, 4> q;
            for (int k = 0; k < 4; ++k) {
                if (!e[k].is_number()) fail(key, what);
                q[k] = e[k].get<double>();
                if (!(q[k] >= 0 && q[k] <= 1)) fail(key, what);
            }
            if (!out.empty() && !(q[0] > out.back()[0])) fail(key, what);
            out.push_back(q);
        }
        if (!out.empty() && (out.front()[0] != 0 || out.back()[0] != 1)) fail(key, what);
        v = out;
    }
    /// Fails with `what` on `key` unless `ok` (a check across values just read).
    void check(const std::string& key, bool ok, const std::string& what) const
    {
        if (!ok) fail(key, what);
    }
    Section sub(const std::string& key)
    {
        static const json empty = json::object();
        const json* j = get(key);
        return Section(j ? *j : empty, mFile, mPrefix + key + ".");
    }
    void finish() const
    {
        for (auto it = mJ.begin(); it != mJ.end(); ++it)
            if (!mAllowed.count(it.key())) {
                std::string list;
                for (const auto& a : mAllowed) list += (list.empty() ? "" : ", ") + a;
                throw ValueError(mFile + ": unknown key " + mPrefix + printable(it.key().substr(0, 200)) +
                                 (it.key().size() > 200 ? "..." : "") + ": expected one of " + list);
            }
    }

private:
    const json& mJ;
    std::string mFile, mPrefix;
    std::set<std::string> mAllowed;
};

/// Writes what Section reads, key for key (ranges and allowed values are the reader's).
class Writer {
public:
    explicit Writer(json& j) : mJ(j) { mJ = json::object(); }
    void num(const std::string& key, double v, double, double, bool = false) { mJ[key] = v; }
    void integer(const std::string& key, int v, int, int) { mJ[key] = v; }
    void seed(const std::string& key, std::uint64_t v) { mJ[key] = v; }
    void str(const std::string& key, const std::string& v, const std::vector<std::string>& = {}, bool = false)
    {
        mJ[key] = v;
    }
    void strings(const std::string& key, const std::vector<std::string>& v) { mJ[key] = v; }
    template <class E>
    void choice(const std::string& key, const E& v, const std::vector<std::pair<E, const char*>>& names)
    {
        for (const auto& [e, n] : names)
            if (e == v) mJ[key] = n;
    }
    template <std::size_t N, class T>
    void array(const std::string& key, const std::array<T, N>& v, double, double)
    {
        mJ[key] = v;
    }
    void nonZero(const std::string& key, const std::array<double, 3>& v, double, double) { mJ[key] = v; }
    void keys(const std::string& key, const std::vector<std::array<double, 2>>& v, double, double)
    {
        json a = json::array();
        for (const auto& e : v) a.push_back({e[0], e[1]});
        mJ[key] = a;
    }
    void boolean(const std::string& key, bool v) { mJ[key] = v; }
    void points(const std::string& key, const std::vector<std::array<double, 4>>& v)
    {
        json a = json::array();
        for (const auto& e : v) a.push_back({e[0], e[1], e[2], e[3]});
        mJ[key] = a;
    }
    void check(const std::string&, bool, const std::string&) const {}
    Writer sub(const std::string& key) { return Writer(mJ[key]); }
    void finish() const {}

private:
    json& mJ;
};

const std::vector<std::string> kTextures = {"none", "edges", "stipple"};
constexpr double kBig = 1e6;

} // namespace

namespace {

/// Piecewise linear through keys sorted by T; outside them, `slopeOutside` (1: time runs on;
/// 0: the end value holds).
double piecewise(const std::vector<std::array<double, 2>>& keys, double T, double slopeOutside)
{
    if (T <= keys.front()[0]) return keys.front()[1] + slopeOutside * (T - keys.front()[0]);
    if (T >= keys.back()[0]) return keys.back()[1] + slopeOutside * (T - keys.back()[0]);
    const auto it = std::upper_bound(keys.begin(), keys.end(), T, [](double x, const std::array<double, 2>& k) { return x < k[0]; });
    const auto& b = *it;
    const auto& a = *(it - 1);
    return a[1] + (T - a[0]) / (b[0] - a[0]) * (b[1] - a[1]);
}

} // namespace

double TimeParams::at(double T) const { return keys.empty() ? T : piecewise(keys, T, 1); }

double TileParams::depthAt(double T) const { return depthKeys.empty() ? depth : piecewise(depthKeys, T, 0); }

bool TransformParams::identity() const
{
    return timeShift == 0 && translate[0] == 0 && translate[1] == 0 && rotate == 0 && scale == 1 && jitterTime == 0 &&
           jitterOffset == 0 && jitterRotate == 0 && jitterScale == 0;
}

const std::vector<std::string>& styleNames()
{
    static const std::vector<std::string> n = {"paint", "voronoi", "shards", "mosaic", "tiles", "slice"};
    return n;
}

namespace {

/// Every key of a style file, once: the reader (Section) checks and reads them, the writer
/// (Writer) writes them, so the two cannot drift apart.
const std::vector<std::pair<BrushSelect, const char*>> kBrushSelects = {
    {BrushSelect::Random, "random"}, {BrushSelect::Size, "size"}, {BrushSelect::Orientation, "orientation"},
    {BrushSelect::Time, "time"}};
const std::vector<std::pair<StrokeOrientation, const char*>> kOrientations = {
    {StrokeOrientation::Track, "track"}, {StrokeOrientation::Motion, "motion"}, {StrokeOrientation::Fixed, "fixed"}};
const std::vector<std::pair<StyleKind, const char*>> kStyles = {
    {StyleKind::Paint, "paint"}, {StyleKind::Voronoi, "voronoi"}, {StyleKind::Shards, "shards"},
    {StyleKind::Mosaic, "mosaic"}, {StyleKind::Tiles, "tiles"}, {StyleKind::Slice, "slice"}};
const std::vector<std::pair<VoronoiExtend, const char*>> kExtends = {
    {VoronoiExtend::Both, "both"}, {VoronoiExtend::Forward, "forward"}, {VoronoiExtend::Backward, "backward"},
    {VoronoiExtend::Off, "off"}};
const std::vector<std::pair<volume::Interp, const char*>> kInterps = {
    {volume::Interp::Nearest, "nearest"}, {volume::Interp::Linear, "linear"}, {volume::Interp::Cubic, "cubic"}};
const std::vector<std::pair<DataScale, const char*>> kScales = {{DataScale::Linear, "linear"}, {DataScale::Log, "log"}};

/// data.*.range: [0, 0] (the field's range) or lo < hi, and lo > 0 on a log scale.
template <class S>
void dataRange(S& t, std::array<double, 2>& range, DataScale scale)
{
    t.array("range", range, -1e30, 1e30);
    const bool unset = range[0] == 0 && range[1] == 0;
    t.check("range", unset || range[0] < range[1], "expected [lo, hi] with lo < hi, or [0, 0] for the field's range");
    t.check("range", unset || scale != DataScale::Log || range[0] > 0, "expected lo > 0 on a log scale");
}

template <class E>
const char* nameOf(const std::vector<std::pair<E, const char*>>& names, E v)
{
    for (const auto& [e, n] : names)
        if (e == v) return n;
    return "?";
}

template <class V>
void visit(V& v, StyleParams& p)
{
    v.choice("style", p.style, kStyles);
    {
        auto t = v.sub("time");
        t.keys("keys", p.time.keys, -kBig, kBig);
        t.finish();
    }
    {
        auto t = v.sub("transform");
        auto& x = p.transform;
        t.num("time_shift", x.timeShift, -kBig, kBig);
        t.array("translate", x.translate, -kBig, kBig);
        t.num("rotate", x.rotate, -360, 360);
        t.num("scale", x.scale, 0, 100, true);
        t.num("jitter_time", x.jitterTime, 0, kBig);
        t.num("jitter_offset", x.jitterOffset, 0, kBig);
        t.num("jitter_rotate", x.jitterRotate, 0, 180);
        t.num("jitter_scale", x.jitterScale, 0, 0.9);
        t.seed("seed", x.seed);
        t.finish();
    }
    {
        auto t = v.sub("paint");
        auto& x = p.paint;
        t.num("length", x.length, 0, 1000, true);
        t.num("width", x.width, 0, 1000, true);
        t.num("size_jitter", x.sizeJitter, 0, 0.9);
        t.num("importance_scale", x.importanceScale, 0, 1, true);
        t.num("stretch", x.stretch, 0, 100);
        t.num("fraction", x.fraction, 0, 1, true);
        t.num("fade_frames", x.fadeFrames, 0, 1000);
        t.num("opacity", x.opacity, 0, 1, true);
        t.num("saturation", x.saturation, 0, 10);
        t.choice("brush_select", x.brushSelect, kBrushSelects);
        t.strings("atlas", x.atlas);
        t.str("texture", x.texture, kTextures, true);
        t.num("texture_strength", x.textureStrength, 0, 1);
        t.choice("orientation", x.orientation, kOrientations);
        t.num("angle", x.angle, -360, 360);
        t.array("background", x.background, 0, kBig);
        t.finish();
    }
    {
        auto t = v.sub("voronoi");
        auto& x = p.voronoi;
        t.num("radius", x.radius, 0, kBig);
        t.choice("extend", x.extend, kExtends);
        t.num("extent", x.extent, 0, 1000);
        t.num("jitter", x.jitter, 0, 1000);
        t.num("fraction", x.fraction, 0, 1, true);
        t.num("saturation", x.saturation, 0, 10);
        t.str("texture", x.texture, kTextures, true);
        t.num("texture_strength", x.textureStrength, 0, 1);
        t.num("texture_scale", x.textureScale, 0, 1000, true);
        t.array("background", x.background, 0, kBig);
        t.num("time_scale", x.timeScale, 0, kBig, true);
        t.finish();
    }
    {
        auto t = v.sub("shards");
        auto& x = p.shards;
        t.str("lines", x.lines);
        t.integer("ring", x.ring, 0, 1000);
        t.num("zoom", x.zoom, 0, 100, true);
        t.num("zoom_jitter", x.zoomJitter, 0, 0.9);
        t.num("time_offset", x.timeOffset, -1000, 1000);
        t.num("time_by_size", x.timeBySize, -1000, 1000);
        t.num("time_jitter", x.timeJitter, 0, 1000);
        t.str("texture", x.texture, kTextures, true);
        t.num("texture_strength", x.textureStrength, 0, 1);
        t.str("video_b", x.videoB);
        t.num("fraction_b", x.fractionB, 0, 1);
        t.num("outline", x.outline, 0, 100);
        t.array("outline_colour", x.outlineColour, 0, kBig);
        t.num("saturation", x.saturation, 0, 10);
        t.finish();
    }
    {
        auto t = v.sub("mosaic");
        auto& x = p.mosaic;
        t.integer("cols", x.cols, 1, 64);
        t.integer("rows", x.rows, 1, 64);
        t.integer("ring", x.ring, 0, 1000);
        t.num("rotate_jitter", x.rotateJitter, 0, 90);
        t.num("zoom_jitter", x.zoomJitter, 0, 0.9);
        t.num("time_jitter", x.timeJitter, 0, 1000);
        t.num("border", x.border, 0, 100);
        t.array("border_colour", x.borderColour, 0, kBig);
        t.num("saturation", x.saturation, 0, 10);
        t.seed("seed", x.seed);
        t.finish();
    }
    {
        auto t = v.sub("tiles");
        auto& x = p.tiles;
        t.num("depth", x.depth, 0, 16);
        t.keys("depth_keys", x.depthKeys, 0, 16);
        t.num("line_width", x.lineWidth, 0, 100);
        t.array("line_colour", x.lineColour, 0, kBig);
        t.num("saturation", x.saturation, 0, 10);
        t.finish();
    }
    {
        auto t = v.sub("slice");
        auto& x = p.slice;
        t.nonZero("normal", x.normal, -kBig, kBig);
        t.choice("interp", x.interp, kInterps);
        t.num("saturation", x.saturation, 0, 10);
        t.finish();
    }
    {
        auto t = v.sub("data");
        {
            auto c = t.sub("colour");
            auto& x = p.data.colour;
            c.str("field", x.field);
            c.str("map", x.map, TransferFunction::names());
            c.points("points", x.points);
            c.choice("scale", x.scale, kScales);
            dataRange(c, x.range, x.scale);
            c.array("nan_colour", x.nanColour, 0, kBig);
            c.boolean("legend", x.legend);
            c.finish();
        }
        for (auto [key, x] : {std::pair<const char*, ScalarByParams*>{"size", &p.data.size}, {"opacity", &p.data.opacity},
                              {"texture", &p.data.texture}}) {
            auto c = t.sub(key);
            c.str("field", x->field);
            c.choice("scale", x->scale, kScales);
            dataRange(c, x->range, x->scale);
            c.array("out", x->out, 0, std::string(key) == "opacity" ? 1 : std::string(key) == "texture" ? 10 : 100);
            c.finish();
        }
        t.finish();
    }
}

} // namespace

const char* toString(BrushSelect b) { return nameOf(kBrushSelects, b); }
const char* toString(StrokeOrientation o) { return nameOf(kOrientations, o); }
const char* toString(StyleKind s) { return nameOf(kStyles, s); }
const char* toString(VoronoiExtend e) { return nameOf(kExtends, e); }
const char* toString(DataScale e) { return nameOf(kScales, e); }

std::vector<std::string> DataParams::fields() const
{
    std::vector<std::string> f;
    for (const std::string* n : {&colour.field, &size.field, &opacity.field, &texture.field})
        if (!n->empty() && std::find(f.begin(), f.end(), *n) == f.end()) f.push_back(*n);
    return f;
}
void checkDataUse(const StyleParams& p, const std::string& file)
{
    const DataParams& d = p.data;
    const std::string style = toString(p.style);
    const auto refuse = [&](const char* key, const std::string& field, const std::string& why) {
        throw ValueError(printable(file) + ": data." + key + ".field = \"" + printable(field) + "\": " + why);
    };
    if (p.style == StyleKind::Mosaic || p.style == StyleKind::Slice) {
        for (auto [key, f] : {std::pair<const char*, const std::string*>{"colour", &d.colour.field}, {"size", &d.size.field},
                              {"opacity", &d.opacity.field}, {"texture", &d.texture.field}})
            if (!f->empty())
                refuse(key, *f, "the " + style + " style maps no data field (expected paint, voronoi, tiles or shards, or no data section)");
        return;
    }
    if (p.style != StyleKind::Paint)
        for (auto [key, f] : {std::pair<const char*, const std::string*>{"size", &d.size.field}, {"opacity", &d.opacity.field},
                              {"texture", &d.texture.field}})
            if (!f->empty())
                refuse(key, *f, "the " + style + " style has no stroke " + key +
                                    " to map (data.size, data.opacity and data.texture are paint's; expected data.colour only)");
    if (p.style == StyleKind::Paint && !d.texture.field.empty() && (p.paint.texture == "none" || !(p.paint.textureStrength > 0))) {
        std::ostringstream why;
        why << "paint.texture is \"" << printable(p.paint.texture) << "\" with texture_strength " << p.paint.textureStrength
            << ": no texture to vary (expected paint.texture edges, stipple or an image, and paint.texture_strength above 0)";
        refuse("texture", d.texture.field, why.str());
    }
    if (p.style == StyleKind::Shards && !d.colour.field.empty() && !p.shards.videoB.empty())
        refuse("colour", d.colour.field, "with shards.video_b the second video's shards would show no data (expected one or the other)");
}

bool styleKindOf(const std::string& name, StyleKind& out)
{
    for (const auto& [e, n] : kStyles)
        if (name == n) {
            out = e;
            return true;
        }
    return false;
}

StyleParams parseStyleParams(const std::string& text, const std::string& name)
{
    json root;
    try {
        root = parseJson(text, name);
    } catch (const IoError& e) { // syntax, nesting, number overflow: a wrong value of the file
        throw ValueError(e.what());
    }
    StyleParams p;
    try {
        Section s(root, printable(name), "");
        visit(s, p);
        s.finish();
    } catch (const json::exception& e) { // every access is checked first; this is a guard
        throw ValueError(printable(name) + ": unexpected JSON (" + jsonMessage(e) + ")");
    }
    checkDataUse(p, name);
    return p;
}

StyleParams readStyleParams(const std::string& path)
{
    return parseStyleParams(readInputFile(path, kMaxStyleFileBytes, "style"), path);
}

std::string toJson(const StyleParams& params)
{
    StyleParams p = params; // visit takes the parameters by reference, for the reader
    json j;
    Writer w(j);
    visit(w, p);
    return j.dump(2) + "\n";
}

} // namespace cubist::style
