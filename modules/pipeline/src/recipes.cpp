#include <cubist/pipeline/recipes.h>

#include <cubist/pipeline/colour_map.h>

#include <cubist/analysis/scalar_importance.h>
#include <cubist/analysis/cache.h>
#include <cubist/analysis/sat.h>
#include <cubist/core/error.h>
#include <cubist/core/hash.h>
#include <cubist/core/input_file.h>
#include <cubist/core/json.h>
#include <cubist/core/memory.h>
#include <cubist/core/text.h>
#include <cubist/growth/grower.h>
#include <cubist/growth/still.h>
#include <cubist/solids/kdtree.h>
#include <cubist/style/styles.h>
#include <cubist/volume/cube.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/slice.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <sstream>

namespace cubist::pipeline {

using nlohmann::json;

namespace {

constexpr double kBig = 1e6;

std::string fmtNum(double v)
{
    std::ostringstream s;
    s << v;
    return s.str();
}

std::string hex(std::uint64_t v)
{
    char s[17];
    std::snprintf(s, sizeof s, "%016llx", static_cast<unsigned long long>(v));
    return s;
}

/// A closed or half-open interval of a number field.
struct Range {
    double lo, hi;
    bool lowOpen = false, highOpen = false;
    bool contains(double x) const
    {
        return std::isfinite(x) && (lowOpen ? x > lo : x >= lo) && (highOpen ? x < hi : x <= hi);
    }
    std::string text() const
    {
        return std::string(lowOpen ? "(" : "[") + fmtNum(lo) + ", " + fmtNum(hi) + (highOpen ? ")" : "]");
    }
};

/// What is wrong with a worm field name ("" when nothing is).
std::string fieldProblem(const std::string& f)
{
    if (f.empty())
        return "expected flow, isodensity:NAME, projected:NAME[:SPEED], constant:dx,dy, shards:LINES.json or a vec3 "
               "field's name";
    if (f.rfind("projected:", 0) == 0) {
        const auto parts = split(f.substr(10), ':');
        if (parts.empty() || parts[0].empty() || parts.size() > 2)
            return "expected projected:NAME or projected:NAME:SPEED, NAME a vec3 field's";
        if (parts.size() == 2) {
            try {
                const double v = parseVec3(parts[1] + ",0,0", "speed").x;
                if (!(v > 0 && v <= 1e6)) return "expected projected:NAME:SPEED with SPEED in (0, 10^6] voxels a slice";
            } catch (const Error&) {
                return "expected projected:NAME:SPEED with SPEED a number of voxels a slice";
            }
        }
    }
    if (f.rfind("constant:", 0) == 0) {
        const auto parts = split(f.substr(9), ',');
        if (parts.size() != 2) return "expected constant:dx,dy";
        try {
            parseVec3(parts[0] + "," + parts[1] + ",1", "constant");
        } catch (const Error&) {
            return "expected constant:dx,dy with finite numbers";
        }
    }
    if (f.rfind("shards:", 0) == 0 && f.size() == 7) return "expected shards:LINES.json";
    if (f.rfind("isodensity:", 0) == 0 && f.size() == 11) return "expected isodensity:NAME, a float field's name";
    return "";
}

std::string anyText(const std::string&) { return ""; }

/// What is wrong with a kd-tree recipe's "importance" ("" when nothing is).
std::string importanceProblem(const std::string& i)
{
    if (i == "colour" || (i.rfind("gradient:", 0) == 0 && i.size() > 9)) return "";
    return "expected colour or gradient:NAME, a float field's name";
}

/// What is wrong with a recipe's "colour" ("" when nothing is): "", FIELD or MAP:FIELD.
std::string colourProblem(const std::string& c)
{
    const auto colon = c.find(':');
    if (colon == std::string::npos) return "";
    const std::string map = c.substr(0, colon);
    std::string list;
    for (const auto& n : ColourMap::names()) {
        if (n == map) return colon + 1 < c.size() ? "" : "expected MAP:FIELD with a field's name";
        list += (list.empty() ? "" : ", ") + n;
    }
    return "expected FIELD or MAP:FIELD with MAP one of " + list;
}

/// Every field of each recipe, once: JSON name, member, range, and the library option it
/// sets (for messages). The defaults are the structs' initialisers. Readers, writers, the
/// checker, the hash and the field list all walk these, so they cannot drift apart.
template <class V>
void visit(WormRecipe& r, V& v)
{
    v.text("field", r.field, "GrowOptions::field", fieldProblem);
    v.num("separation", r.separation, {growth::kMinSeparation, kBig}, "GrowOptions::separation", " voxels");
    v.num("min_separation", r.minSeparation, {growth::kMinSeparation, kBig}, "GrowOptions::minSeparation", " voxels");
    v.flag("density", r.density, "GrowOptions::importance");
    v.num("importance_ref", r.importanceRef, {0, kBig}, "GrowOptions::importanceRef", "");
    v.num("test_ratio", r.testRatio, {0, 1, true}, "GrowOptions::testRatio", "");
    v.num("step", r.step, {growth::kMinStep, 1}, "GrowOptions::step", " frames");
    v.choice("integrator", r.integrator, {"euler", "rk2", "rk4"}, "GrowOptions::integrator");
    v.integer("min_frames", r.minFrames, 1, 1000000, "GrowOptions::minFrames");
    v.num("spacing", r.spacing, {0, kBig, true}, "makeWorms spacing", " frames");
    v.flag("orientation", r.orientation, "AnalysisRequest::orientation");
    v.flag("importance_track", r.importanceTrack, "AnalysisRequest::importance");
    v.text("flow_field", r.flowField, "FlowOptions::field", anyText);
    v.num("eps", r.eps, {0, kBig}, "FlowOptions::eps", " of the field's range per voxel");
    v.flag("keep_level", r.keepLevel, "GrowOptions::level");
    v.text("colour", r.colour, "ValueLook::field", colourProblem);
    v.num("colour_min", r.colourMin, {-1e30, 1e30}, "ColourMap::lo", "");
    v.num("colour_max", r.colourMax, {-1e30, 1e30}, "ColourMap::hi", "");
}

template <class V>
void visit(KdTreeRecipe& r, V& v)
{
    v.integer("depth", r.depth, 1, 16, "KdTreeOptions::depth");
    v.num("slab", r.slab, {-1, kBig}, "KdTreeOptions::slabHalfWidth", " frames");
    v.num("balance", r.balance, {0, 0.5, false, true}, "KdTreeOptions::balance", "");
    v.num("spacing", r.spacing, {0, kBig, true}, "KdTreeOptions::spacing", " frames");
    v.text("importance", r.importance, "KdTreeRecipe::importance", importanceProblem);
}

template <class V>
void visit(ShardRecipe& r, V& v)
{
    v.num("spacing", r.spacing, {0, kBig, true}, "shardSolids spacing", " frames");
}

using Check = std::string (*)(const std::string&);

/// Reads a JSON object field by field, checking types and ranges; rejects unknown keys.
class Reader {
public:
    Reader(const json& j, std::string name) : mJ(j), mName(std::move(name))
    {
        if (!mJ.is_object()) throw ValueError(mName + ": a recipe must be a JSON object");
    }
    void num(const char* key, double& v, Range r, const char*, const char*)
    {
        const json* j = get(key);
        if (!j) return;
        if (!j->is_number() || !r.contains(j->get<double>())) fail(key, "expected a number in " + r.text());
        v = j->get<double>();
    }
    void integer(const char* key, int& v, int lo, int hi, const char*)
    {
        const json* j = get(key);
        if (!j) return;
        if (!j->is_number_integer() || j->get<long long>() < lo || j->get<long long>() > hi)
            fail(key, "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
        v = j->get<int>();
    }
    void flag(const char* key, bool& v, const char*)
    {
        const json* j = get(key);
        if (!j) return;
        if (!j->is_boolean()) fail(key, "expected true or false");
        v = j->get<bool>();
    }
    void choice(const char* key, std::string& v, const std::vector<std::string>& allowed, const char*)
    {
        const json* j = get(key);
        if (!j) return;
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        if (!j->is_string() || std::find(allowed.begin(), allowed.end(), j->get<std::string>()) == allowed.end())
            fail(key, "expected " + list);
        v = j->get<std::string>();
    }
    void text(const char* key, std::string& v, const char*, Check check)
    {
        const json* j = get(key);
        if (!j) return;
        if (!j->is_string()) fail(key, "expected a string");
        const std::string problem = check(j->get<std::string>());
        if (!problem.empty()) fail(key, problem);
        v = j->get<std::string>();
    }
    void finish() const
    {
        for (auto it = mJ.begin(); it != mJ.end(); ++it)
            if (!mAllowed.count(it.key())) {
                std::string list;
                for (const auto& a : mAllowed) list += (list.empty() ? "" : ", ") + a;
                throw ValueError(mName + ": unknown key " + printable(it.key().substr(0, 200)) + ": expected one of " + list);
            }
    }

private:
    const json* get(const char* key)
    {
        mAllowed.insert(key);
        const auto it = mJ.find(key);
        return it == mJ.end() ? nullptr : &*it;
    }
    [[noreturn]] void fail(const char* key, const std::string& what) const
    {
        std::string value = mJ.at(key).dump(-1, ' ', false, json::error_handler_t::replace);
        if (value.size() > 40) value = value.substr(0, 40) + "...";
        throw ValueError(mName + ": " + key + " = " + printable(value) + ": " + what);
    }
    const json& mJ;
    std::string mName;
    std::set<std::string> mAllowed;
};

class Writer {
public:
    json j = json::object();
    void num(const char* key, double v, Range, const char*, const char*) { j[key] = v; }
    void integer(const char* key, int v, int, int, const char*) { j[key] = v; }
    void flag(const char* key, bool v, const char*) { j[key] = v; }
    void choice(const char* key, const std::string& v, const std::vector<std::string>&, const char*) { j[key] = v; }
    void text(const char* key, const std::string& v, const char*, Check) { j[key] = v; }
};

/// Checks every field's range, naming the library option ("GrowOptions::step 2 is outside ...").
class Checker {
public:
    void num(const char*, double v, Range r, const char* option, const char* unit)
    {
        if (!r.contains(v)) throw ValueError(std::string(option) + " " + num_(v) + " is outside " + r.text() + unit);
    }
    void integer(const char*, int v, int lo, int hi, const char* option)
    {
        if (v < lo || v > hi)
            throw ValueError(std::string(option) + " " + std::to_string(v) + " is outside [" + std::to_string(lo) + ", " +
                             std::to_string(hi) + "]");
    }
    void flag(const char*, bool, const char*) {}
    void choice(const char*, const std::string& v, const std::vector<std::string>& allowed, const char* option)
    {
        if (std::find(allowed.begin(), allowed.end(), v) != allowed.end()) return;
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        throw ValueError(std::string(option) + " '" + printable(v) + "': expected " + list);
    }
    void text(const char*, const std::string& v, const char* option, Check check)
    {
        const std::string problem = check(v);
        if (!problem.empty()) throw ValueError(std::string(option) + " '" + printable(v) + "': " + problem);
    }

private:
    static std::string num_(double v) { return fmtNum(v); }
};

class Lister {
public:
    std::vector<RecipeField> fields;
    void num(const char* k, double, Range, const char* o, const char*) { fields.push_back({k, o}); }
    void integer(const char* k, int, int, int, const char* o) { fields.push_back({k, o}); }
    void flag(const char* k, bool, const char* o) { fields.push_back({k, o}); }
    void choice(const char* k, const std::string&, const std::vector<std::string>&, const char* o) { fields.push_back({k, o}); }
    void text(const char* k, const std::string&, const char* o, Check) { fields.push_back({k, o}); }
};

template <class R>
std::string toJsonOf(const R& recipe)
{
    R r = recipe; // visit takes the recipe by reference, for the reader
    Writer w;
    visit(r, w);
    return w.j.dump(-1, ' ', false, json::error_handler_t::replace);
}

template <class R>
R fromJsonOf(const std::string& text, const std::string& name)
{
    json root;
    try {
        root = parseJson(text, name);
    } catch (const IoError& e) {
        throw ValueError(e.what());
    }
    R r;
    try {
        Reader reader(root, printable(name));
        visit(r, reader);
        reader.finish();
    } catch (const json::exception& e) { // every access is checked first; this is a guard
        throw ValueError(printable(name) + ": unexpected JSON (" + jsonMessage(e) + ")");
    }
    return r;
}

template <class R>
std::vector<RecipeField> fieldsOfR(const R& recipe)
{
    R r = recipe;
    Lister l;
    visit(r, l);
    return l.fields;
}

template <class R>
void validateOf(const R& recipe)
{
    R r = recipe;
    Checker c;
    visit(r, c);
}

/// The key of one analysis field group of this cube (default analysis parameters).
std::string fieldKey(const volume::Cube& cube, const std::string& input, const std::string& group)
{
    return analysis::cacheKey(cube, input, group, analysis::parseFieldList(group));
}

bool isIsoDensity(const WormRecipe& r) { return r.field.rfind("isodensity:", 0) == 0; }

/// The flow a worm recipe grows along (field "flow"): its method, field and regulariser, the
/// other options at their defaults.
analysis::AnalysisRequest flowRequest(const volume::Cube& cube, const WormRecipe& r)
{
    analysis::AnalysisRequest req = analysis::parseFieldList("flow");
    if (isIsoDensity(r)) req.flowOptions.method = analysis::FlowMethod::IsoDensity;
    req.flowOptions.field = flowFieldOf(r, cube);
    req.flowOptions.eps = r.eps;
    return req;
}

/// The recipe as it is built on this cube: without colour (a scalar volume) there is no
/// importance or orientation field for analysis to compute (it reads colour). The worms'
/// orientation and importance tracks come from the colour field's gradient instead
/// (makeValueWorms), and density seeds by that field's importance (analysis::scalarImportance,
/// issue 14 item 3; buildWorms takes it from the cache, ensureImportance).
WormRecipe effective(const WormRecipe& r, const volume::Cube& cube, std::vector<std::string>*)
{
    if (cube.hasField(volume::kColorField) || !(r.density || r.orientation || r.importanceTrack)) return r;
    WormRecipe e = r;
    e.orientation = false; // recorded by makeValueWorms
    e.importanceTrack = r.density || r.importanceTrack;
    return e;
}

/// What buildWorms computes: the groups the recipe needs and the cube lacks.
analysis::AnalysisRequest wormFields(const volume::Cube& cube, const WormRecipe& r)
{
    analysis::AnalysisRequest req = flowRequest(cube, r);
    // The cube's own "flow" is used as it is; isodensity's is always this recipe's own.
    req.flow = (r.field == "flow" && !cube.hasField(analysis::kFlowField)) || isIsoDensity(r);
    const bool colour = cube.hasField(volume::kColorField) && r.colour.empty();
    req.importance = colour && (r.density || r.importanceTrack) && !cube.hasField(analysis::kImportanceField);
    req.orientation = r.orientation && !cube.hasField(analysis::kOrientationField);
    return req;
}

void ensure(volume::Cube& cube, const std::string& cachePath, const analysis::AnalysisRequest& req,
            const StageProgress& stage, BuildReport* report)
{
    if (!(req.flow || req.importance || req.orientation)) return;
    const auto rep = analysis::ensureFields(cube, cachePath, req, stage ? stage("analyze " + (cachePath.empty() ? cube.info.source : cachePath)) : ProgressFn{});
    if (report) report->notes.insert(report->notes.end(), rep.notes.begin(), rep.notes.end());
}

/// The importance of the float field `field` as the grid `grid` ("importance.FIELD"), cached
/// as that field's importance group (analysis::ensureImportanceOf: `cubist analyze --fields
/// importance --field FIELD` makes and reads the same file).
void ensureImportance(volume::Cube& cube, const std::string& cachePath, const std::string& field,
                      const std::string& grid, const StageProgress& stage, BuildReport* report)
{
    const auto rep = analysis::ensureImportanceOf(cube, cachePath, field, grid, {},
                                                  stage ? stage("importance of " + field) : ProgressFn{});
    if (report) report->notes.insert(report->notes.end(), rep.notes.begin(), rep.notes.end());
}

} // namespace

bool WormRecipe::operator==(const WormRecipe& o) const { return toJson(*this) == toJson(o); }
bool KdTreeRecipe::operator==(const KdTreeRecipe& o) const { return toJson(*this) == toJson(o); }
bool ShardRecipe::operator==(const ShardRecipe& o) const { return toJson(*this) == toJson(o); }

std::vector<RecipeField> fieldsOf(const WormRecipe& r) { return fieldsOfR(r); }
std::vector<RecipeField> fieldsOf(const KdTreeRecipe& r) { return fieldsOfR(r); }
std::vector<RecipeField> fieldsOf(const ShardRecipe& r) { return fieldsOfR(r); }

std::string toJson(const WormRecipe& r) { return toJsonOf(r); }
std::string toJson(const KdTreeRecipe& r) { return toJsonOf(r); }
std::string toJson(const ShardRecipe& r) { return toJsonOf(r); }

WormRecipe wormRecipeFromJson(const std::string& j, const std::string& name) { return fromJsonOf<WormRecipe>(j, name); }
KdTreeRecipe kdTreeRecipeFromJson(const std::string& j, const std::string& name) { return fromJsonOf<KdTreeRecipe>(j, name); }
ShardRecipe shardRecipeFromJson(const std::string& j, const std::string& name) { return fromJsonOf<ShardRecipe>(j, name); }

std::uint64_t hash(const WormRecipe& r) { return fnv1a64(toJson(r)); }
std::uint64_t hash(const KdTreeRecipe& r) { return fnv1a64(toJson(r)); }
std::uint64_t hash(const ShardRecipe& r) { return fnv1a64(toJson(r)); }

void validate(const WormRecipe& r) { validateOf(r); }
void validate(const KdTreeRecipe& r) { validateOf(r); }
void validate(const ShardRecipe& r) { validateOf(r); }

StyleRecipe defaultRecipe(const style::StyleParams& p)
{
    StyleRecipe s;
    const style::Needs needs = style::needsOf(p);
    if (p.style == style::StyleKind::Paint || p.style == style::StyleKind::Voronoi) {
        s.kind = StyleRecipe::Kind::Worms;
        s.worms.separation = p.style == style::StyleKind::Voronoi ? 14 : 6;
        s.worms.minSeparation = 3;
        s.worms.density = needs.importance;
        s.worms.orientation = needs.orientation;
    } else if (p.style == style::StyleKind::Tiles) {
        s.kind = StyleRecipe::Kind::KdTree;
        double deepest = p.tiles.depth;
        for (const auto& k : p.tiles.depthKeys) deepest = std::max(deepest, k[1]);
        s.kdTree.depth = std::max(1, int(std::ceil(deepest)));
    } else if (p.style == style::StyleKind::Shards) {
        s.kind = StyleRecipe::Kind::Shards;
    }
    return s;
}

ColourSpec colourOf(const WormRecipe& r)
{
    const auto colon = r.colour.find(':');
    if (colon == std::string::npos) return {"viridis", r.colour};
    return {r.colour.substr(0, colon), r.colour.substr(colon + 1)};
}

std::string flowFieldOf(const WormRecipe& r, const volume::Cube& cube)
{
    if (isIsoDensity(r)) return r.field.substr(11);
    if (!r.flowField.empty()) return r.flowField;
    if (cube.hasField(volume::kColorField)) return volume::kColorField;
    if (!colourOf(r).field.empty()) return colourOf(r).field;
    const auto names = cube.fieldNames();
    if (names.size() == 1) return names[0];
    std::string list;
    for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
    throw ValueError(printable(cube.info.source) + ": WormRecipe flow_field is not set and the cube has no colour (fields: " +
                     printable(list.empty() ? "none" : list) + "); expected the field to compute the flow from");
}

std::string cacheKey(const WormRecipe& recipe, const volume::Cube& cube, const std::string& input)
{
    const WormRecipe r = effective(recipe, cube, nullptr);
    // The flow key holds the cube's identity (path, size, time, frames, scale): colour comes
    // from the cube whatever the field.
    std::string key = "worms recipe v1|" + hex(hash(r)) + "|cube " +
                      analysis::cacheKey(cube, input, "flow", flowRequest(cube, r));
    // Worms coloured by a field take their importance from its gradient, not from analysis.
    const bool byValue = !r.colour.empty() || !cube.hasField(volume::kColorField);
    if (byValue) key += "|value worms v1";
    else if (r.density || r.importanceTrack) key += "|importance " + fieldKey(cube, input, "importance");
    if (r.orientation) key += "|orientation " + fieldKey(cube, input, "orientation");
    if (r.field.rfind("shards:", 0) == 0)
        key += "|lines " + hex(fnv1a64(readInputFile(r.field.substr(7), std::size_t(16) << 20, "cutting lines")));
    return key;
}

std::string cacheKey(const KdTreeRecipe& r, const volume::Cube& cube, const std::string& input)
{
    // a field's gradient is computed from the cube itself: the key of that field's importance
    // group holds the cube's identity and the field
    if (r.importance != "colour") {
        analysis::AnalysisRequest req = analysis::parseFieldList("importance");
        req.fields.field = r.importance.substr(9);
        return "kdtree recipe v1|" + hex(hash(r)) + "|gradient " + analysis::cacheKey(cube, input, "importance", req);
    }
    return "kdtree recipe v1|" + hex(hash(r)) + "|importance " + fieldKey(cube, input, "importance");
}

namespace {

/// The grower's options of a recipe on a clip of `depth` frames (density's separation and
/// reference too; the importance cube is the caller's).
growth::GrowOptions growOptionsOf(const WormRecipe& r, int depth, BuildReport* report)
{
    growth::GrowOptions o;
    o.separation = r.separation;
    o.testRatio = r.testRatio;
    o.step = r.step;
    o.integrator = growth::parseIntegrator(r.integrator);
    o.minFrames = r.minFrames;
    if (depth >= 1 && o.minFrames > depth) { // a still or a short clip: every worm would be dropped
        o.minFrames = depth;
        if (report)
            report->notes.push_back("GrowOptions::minFrames " + std::to_string(r.minFrames) + " shrank to " +
                                    std::to_string(o.minFrames) + ": the clip has " + std::to_string(depth) +
                                    (depth == 1 ? " frame" : " frames"));
    }
    if (r.density) {
        o.minSeparation = r.minSeparation;
        o.importanceRef = r.importanceRef;
    }
    return o;
}

} // namespace

int streamWindowStep(double frameBytes)
{
    double bytes = double(kStreamWindowBytes);
    if (const char* e = std::getenv("CUBIST_STREAM_WINDOW"); e && *e) bytes = double(parseMemorySize(e, "CUBIST_STREAM_WINDOW"));
    const double frames = bytes / std::max(1.0, frameBytes) - 8;
    return std::clamp(int(frames) / 8 * 8, 8, 1024);
}

bool streamsWorms(const std::string& input, const WormRecipe& r)
{
    try {
        if (volume::detectSource(input) != volume::SourceKind::Vdb || volume::vdbChunkFrames(input) <= 0) return false;
        const volume::Cube head = volume::readVdbHeader(input);
        return head.hasField(volume::kColorField) && !head.hasField(analysis::kFlowField) && r.colour.empty() &&
               r.field == "flow" && flowFieldOf(r, head) == volume::kColorField;
    } catch (const Error&) {
        return false;
    }
}

std::vector<solids::Solid> buildWormsStreamed(const std::string& input, const WormRecipe& recipe, const StageProgress& stage,
                                              BuildReport* report, const std::function<void(solids::Solid&&)>& sink)
{
    validate(recipe);
    if (!streamsWorms(input, recipe))
        throw ValueError(printable(input) + ": worms are streamed from a chunked .vdb of colour video along its optical flow "
                                            "(expected ingest --chunk-frames's cube and a recipe with field flow)");
    const volume::Cube head = volume::readVdbHeader(input);
    const WormRecipe r = effective(recipe, head, report ? &report->notes : nullptr);
    const analysis::AnalysisRequest req = wormFields(head, r);
    const int W = head.info.width, H = head.info.height, D = head.info.depth;
    // Windows of K + 8 frames from frame t - 1 rounded down to a multiple of 8 (leaves move
    // whole; frame t's flow pair and still mask read frame t - 1), K a multiple of 8 such that
    // a window's colour and fields take about kStreamWindowBytes (at least 8).
    const double frameBytes = double(W) * H * (12.0 + 12.0 + (req.importance ? 4.0 : 0.0) + (req.orientation ? 8.0 : 0.0));
    const int K = streamWindowStep(frameBytes);
    const auto rep = analysis::ensureFieldsStreamed(input, req, 0, stage ? stage("analyze " + input) : ProgressFn{});
    if (report) report->notes.insert(report->notes.end(), rep.notes.begin(), rep.notes.end());
    if (!rep.uncached.empty())
        throw IoError(printable(input) + ": its fields are streamed through the cache, which cannot be written (" +
                      (rep.notes.empty() ? std::string("no cache folder") : rep.notes.back()) +
                      "); give --cache-dir a writable folder");
    growth::GrowOptions o = growOptionsOf(r, head.info.depth, report);
    auto windowFor = [&](int t) {
        const int first = t == 0 ? 0 : (t - 1) / 8 * 8;
        const int last = std::min(D - 1, first + K + 7);
        volume::LoadOptions lo;
        lo.frames = FrameRange{first, last};
        auto w = std::make_shared<volume::Cube>(volume::loadCube(input, lo));
        analysis::loadCachedWindow(*w, input, req, first, last);
        return growth::GrowWindow{std::move(w), first};
    };
    growth::GrowStats st;
    auto worms = growth::growWormsStreamed(W, H, D, windowFor, o, r.density, analysis::kFlowField, r.spacing, &st,
                                           stage ? stage("grow worms") : ProgressFn{}, sink);
    if (report) {
        report->born = st.born;
        report->tooClose = st.tooClose;
        report->leftVolume = st.leftVolume;
        report->dropped = st.dropped;
    }
    return worms;
}

std::vector<solids::Solid> buildWorms(volume::Cube& cube, const std::string& cachePath, const WormRecipe& recipe,
                                      const StageProgress& stage, BuildReport* report)
{
    validate(recipe);
    const WormRecipe r = effective(recipe, cube, report ? &report->notes : nullptr);
    // A scalar volume's look: its value, through a colour map (checked before any work).
    const ColourSpec colour = colourOf(r);
    const bool byValue = !colour.field.empty() || !cube.hasField(volume::kColorField);
    growth::ValueLook look;
    if (byValue) {
        if (colour.field.empty()) {
            std::string list;
            for (const auto& n : cube.fieldNames()) list += (list.empty() ? "" : ", ") + n;
            throw ValueError(printable(cube.info.source) + ": no colour field (fields: " + printable(list) +
                             "); expected WormRecipe colour, a float field to colour the worms by");
        }
        if (cube.fieldType(colour.field) != volume::FieldType::Float)
            throw ValueError(printable(cube.info.source) + ": WormRecipe colour '" + printable(colour.field) +
                             "' is a vec3 field; expected a float field");
        auto map = std::make_shared<ColourMap>(ColourMap::named(colour.map));
        double lo = r.colourMin, hi = r.colourMax;
        if (lo == 0 && hi == 0)
            for (const auto& f : cube.fields())
                if (f.name == colour.field) {
                    lo = f.min;
                    hi = f.max > f.min ? f.max : f.min + 1; // a constant field: its value at the low end
                }
        map->setRange(lo, hi);
        look.field = colour.field;
        look.colour = [map](double v) { return map->linear(v); };
        if (r.importanceTrack) {
            look.gradientRef = growth::gradientQuantile(cube, colour.field, 0.99);
            if (!(look.gradientRef > 0)) look.gradientRef = 1; // a constant field: importance 0
        }
    }
    ensure(cube, cachePath, wormFields(cube, r), stage, report);
    growth::GrowOptions o = growOptionsOf(r, cube.info.depth, report);
    if (isIsoDensity(r) && r.keepLevel) {
        o.level = &cube;
        o.levelField = flowFieldOf(r, cube);
    }
    if (r.density) {
        o.importance = &cube;
        if (byValue && !cube.hasField(analysis::kImportanceField)) {
            // a scalar volume: seeded by the importance of the field the worms are coloured by
            o.importanceField = "importance." + colour.field;
            if (!cube.hasField(o.importanceField)) // cached as that field's importance group
                ensureImportance(cube, cachePath, colour.field, o.importanceField, stage, report);
        }
    }
    std::unique_ptr<growth::VectorField> field;
    const int W = cube.info.width, H = cube.info.height, D = cube.info.depth;
    if (r.field.rfind("shards:", 0) == 0) { // the paper's own source of worms
        field = growth::shardFlowField(solids::readCuttingLines(r.field.substr(7), W, H), W, H, D);
    } else if (r.field.rfind("constant:", 0) == 0) {
        const auto parts = split(r.field.substr(9), ',');
        field = growth::constantField(parseVec3(parts[0] + "," + parts[1] + ",1", "GrowOptions::field"), W, H, D);
    } else if (r.field.rfind("projected:", 0) == 0) { // a dataset's vector field (issue 14)
        const auto parts = split(r.field.substr(10), ':');
        field = growth::projectedField(cube, parts[0], parts.size() > 1 ? parseVec3(parts[1] + ",0,0", "GrowOptions::field").x : 1.0);
    } else {
        field = growth::gridField(cube, isIsoDensity(r) ? std::string(analysis::kFlowField) : r.field);
    }
    // Where the video holds still: computed once for the grower and the fit (each would make
    // the same mask of this cube), only for a field of the cube (the others take none here)
    std::unique_ptr<growth::StillMask> still;
    if (r.field.rfind("shards:", 0) != 0 && r.field.rfind("constant:", 0) != 0 && cube.hasField(volume::kColorField)) {
        still = std::make_unique<growth::StillMask>(cube);
        o.still = still.get();
    }
    growth::GrowStats st;
    const auto curves = growth::growCurves(*field, o, &st, stage ? stage("grow worms") : ProgressFn{});
    if (report) {
        report->born = st.born;
        report->tooClose = st.tooClose;
        report->leftVolume = st.leftVolume;
        report->dropped = st.dropped;
    }
    if (byValue) return growth::makeValueWorms(curves, cube, look, r.spacing);
    return growth::makeWorms(curves, &cube, r.spacing, still.get());
}

std::vector<solids::Solid> buildKdTree(volume::Cube& cube, const std::string& cachePath, const KdTreeRecipe& r,
                                       const StageProgress& stage, BuildReport* report)
{
    validate(r);
    analysis::SummedAreaTable sat;
    const volume::Cube* colour = &cube;
    if (r.importance != "colour") { // a float field's gradient (issue 14, item 3)
        const std::string field = r.importance.substr(9), grid = "importance." + field;
        if (!cube.hasField(grid)) ensureImportance(cube, cachePath, field, grid, stage, report);
        // frame by frame with the default options, as from the computed frames (not
        // SummedAreaTable::build(cube, ...), whose bound from the stored range differs)
        std::vector<float> frame;
        sat = analysis::SummedAreaTable::build(cube.info.width, cube.info.height, cube.info.depth, [&](int t, float* out) {
            volume::readFrame(cube, grid, t, frame);
            std::copy(frame.begin(), frame.end(), out);
        });
        if (!cube.hasField(volume::kColorField)) colour = nullptr; // cells without r, g, b
    } else {
        analysis::AnalysisRequest req;
        req.importance = !cube.hasField(analysis::kImportanceField);
        ensure(cube, cachePath, req, stage, report);
        sat = analysis::SummedAreaTable::build(cube, analysis::kImportanceField);
    }
    // Kd-tree cells balance the importance of quarter-second slabs (section 3.2).
    solids::KdTreeOptions ko;
    ko.depth = r.depth;
    ko.slabHalfWidth = r.slab;
    ko.balance = r.balance;
    ko.spacing = r.spacing;
    return solids::buildKdTree(sat, colour, cube.info.fps, ko,
                               stage ? stage("kd-tree depth " + std::to_string(ko.depth)) : ProgressFn{});
}

std::vector<solids::Solid> buildShardSolids(const volume::Cube& cube, const std::vector<solids::CuttingSurface>& lines,
                                            const ShardRecipe& r)
{
    validate(r);
    volume::FieldSampler colour(cube, cube.defaultField(), volume::Interp::Linear);
    return solids::shardSolids(lines, cube.info.width, cube.info.height, cube.info.depth,
                               [&](double x, double y, double t) { return colour.at({x, y, t}); }, r.spacing);
}

} // namespace cubist::pipeline
