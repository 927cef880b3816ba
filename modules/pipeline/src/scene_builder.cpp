#include <cubist/pipeline/scene_builder.h>
#include <cubist/pipeline/windowed_style.h>

#include <cubist/pipeline/assets.h>
#include <cubist/pipeline/data_map.h>
#include <cubist/pipeline/frame_sources.h>

#include <cubist/analysis/cache.h>
#include <cubist/analysis/margins.h>
#include <cubist/core/error.h>
#include <cubist/solids/shards.h>
#include <cubist/solids/solids_file.h>
#include <cubist/volume/io.h>

#include <cubist/core/hash.h>
#include <cubist/core/input_file.h>
#include <cubist/core/json.h>
#include <cubist/core/text.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <optional>

namespace cubist::pipeline {

using namespace cubist::style;

namespace {

const char* typeName(const nlohmann::json& j)
{
    switch (j.type()) {
    case nlohmann::json::value_t::null: return "null";
    case nlohmann::json::value_t::object: return "an object";
    case nlohmann::json::value_t::array: return "an array";
    case nlohmann::json::value_t::string: return "a string";
    case nlohmann::json::value_t::boolean: return "a boolean";
    case nlohmann::json::value_t::binary: return "binary";
    case nlohmann::json::value_t::discarded: return "nothing";
    default: return "a number";
    }
}

/// The string `key` of a solids file's metadata (JSON text of an object), or "" where the
/// metadata has no such key. Throws IoError naming `file` for metadata that is not a JSON
/// object or a key that is not a string: never nlohmann's own words.
std::string metadataString(const std::string& metadata, const std::string& key, const std::string& file)
{
    if (metadata.find_first_not_of(" \t\r\n") == std::string::npos) return ""; // none recorded
    const nlohmann::json j = parseJson(metadata, file + " (its metadata)");
    if (!j.is_object())
        throw IoError(printable(file) + ": solids metadata is " + typeName(j) + " (expected a JSON object)");
    const auto it = j.find(key);
    if (it == j.end()) return "";
    if (!it->is_string())
        throw IoError(printable(file) + ": solids metadata \"" + key + "\" is " + typeName(*it) +
                      " (expected a string)");
    return it->get<std::string>();
}

std::string solidsFile(const std::string& input, const std::string& kind, const std::string& key, analysis::CacheUse use)
{
    char hexKey[17];
    std::snprintf(hexKey, sizeof hexKey, "%016llx", static_cast<unsigned long long>(fnv1a64(key)));
    return analysis::cacheDir(input, use) + "/" + kind + "-" + hexKey + ".cbs";
}

/// The cached solids of `kind` under `key`, when its file holds them; nothing otherwise (no
/// file, another key, unreadable: cachedSolids, on the loaded cube, says why and remakes them).
std::optional<solids::SolidsFile> probeSolids(const std::string& input, const std::string& kind, const std::string& key)
{
    const std::string file = solidsFile(input, kind, key, analysis::CacheUse::Read);
    std::error_code ec;
    if (!std::filesystem::is_regular_file(file, ec)) return std::nullopt;
    try {
        auto f = solids::readSolids(file);
        if (metadataString(f.metadata, "cache_key", file) != key) return std::nullopt;
        analysis::touchCacheFile(file); // its last use, for eviction
        return f;
    } catch (const Error&) {
        return std::nullopt;
    }
}

/// The metadata of a cached solids file: its kind, input, cache key and recipe.
std::string cacheMetadata(const std::string& input, const std::string& kind, const std::string& key,
                          const std::string& recipeJson)
{
    return nlohmann::json{{"kind", kind}, {"input", input}, {"cache_key", key}, {"recipe", nlohmann::json::parse(recipeJson)}}
        .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

/// Solids made from a cube are cached beside its derived fields (analysis::locateCache), as
/// <cache folder>/<kind>-<key>.cbs, keyed by the keys of the fields they were made from
/// and by their recipe (cacheKey in recipes.h: its hash and the keys of those fields); a file with another key, or one that cannot
/// be read, is remade (and `notes` says why).
std::vector<solids::Solid> cachedSolids(const std::string& input, const std::string& kind, const std::string& key,
                                        const std::string& recipeJson, const std::function<std::vector<solids::Solid>()>& make,
                                        std::vector<std::string>& notes)
{
    if (input.empty()) return make();
    const std::string file = solidsFile(input, kind, key, analysis::CacheUse::Write);
    std::error_code ec;
    if (std::filesystem::exists(file, ec)) {
        try {
            auto f = solids::readSolids(file);
            if (metadataString(f.metadata, "cache_key", file) == key) {
                analysis::touchCacheFile(file); // its last use, for eviction
                return std::move(f.solids);
            }
            notes.push_back(printable(file) + ": made with other parameters; remade");
        } catch (const Error& e) {
            notes.push_back(std::string(e.what()) + "; remade");
        }
    }
    solids::SolidsFile f;
    f.solids = make();
    f.metadata = cacheMetadata(input, kind, key, recipeJson);
    try {
        solids::writeSolids(f, file);
        for (auto& n : analysis::cacheFileWritten(input, file)) notes.push_back(std::move(n));
    } catch (const Error& e) { // a read-only folder: render anyway, without the cache
        notes.push_back(std::string(e.what()) + " (solids not cached)");
    }
    return std::move(f.solids);
}

/// probeSolids, the file left open for reading a few solids at a time (SolidsReader).
std::shared_ptr<const solids::SolidsReader> probeSolidsFile(const std::string& input, const std::string& kind,
                                                           const std::string& key)
{
    const std::string file = solidsFile(input, kind, key, analysis::CacheUse::Read);
    std::error_code ec;
    if (!std::filesystem::is_regular_file(file, ec)) return nullptr;
    try {
        auto f = std::make_shared<const solids::SolidsReader>(file);
        if (metadataString(f->metadata(), "cache_key", file) != key) return nullptr;
        analysis::touchCacheFile(file); // its last use, for eviction
        return f;
    } catch (const Error&) {
        return nullptr;
    }
}

/// cachedSolids for solids too many to hold: a cached file under `key` is opened, or `make`
/// hands each solid to the sink as it is made, which writes it into the cache
/// (solids::SolidsWriter: the file appears whole or not at all); the file is then opened.
/// Throws IoError naming the file when the cache cannot be written (the solids are not held).
std::shared_ptr<const solids::SolidsReader>
streamedSolidsFile(const std::string& input, const std::string& kind, const std::string& key, const std::string& recipeJson,
                   const std::function<void(const std::function<void(solids::Solid&&)>&)>& make, std::vector<std::string>& notes)
{
    const std::string file = solidsFile(input, kind, key, analysis::CacheUse::Write);
    std::error_code ec;
    if (std::filesystem::exists(file, ec)) {
        try {
            auto f = std::make_shared<const solids::SolidsReader>(file);
            if (metadataString(f->metadata(), "cache_key", file) == key) {
                analysis::touchCacheFile(file);
                return f;
            }
            notes.push_back(printable(file) + ": made with other parameters; remade");
        } catch (const Error& e) {
            notes.push_back(std::string(e.what()) + "; remade");
        }
    }
    const std::string metadata = cacheMetadata(input, kind, key, recipeJson);
    {
        solids::SolidsWriter out(file, metadata);
        make([&](solids::Solid&& s) { out.add(s); });
        out.finish();
    }
    for (auto& n : analysis::cacheFileWritten(input, file)) notes.push_back(std::move(n));
    return std::make_shared<const solids::SolidsReader>(file);
}

/// Solids made on a window whose frame 0 is the input's frame `by`, moved into the input's
/// frame numbers: intervals and every track's knots shifted by `by` frames (exact: integers).
void shiftSolids(std::vector<solids::Solid>& all, int by)
{
    if (by == 0) return;
    for (auto& s : all) {
        s.t0 += by;
        s.t1 += by;
        for (auto& [name, t] : s.tracks)
            t.layout = solids::BSplineLayout(t.layout.t0() + by, t.layout.t1() + by, t.layout.count());
    }
}

} // namespace

std::array<double, 2> sourceTimesOf(const StyleParams& p, int T0, int T1)
{
    double lo = p.time.at(T0), hi = lo;
    auto take = [&](double t) { lo = std::min(lo, t), hi = std::max(hi, t); };
    take(p.time.at(T1));
    for (const auto& k : p.time.keys) // the curve is piecewise linear: extremes at its keys
        if (k[0] > T0 && k[0] < T1) take(p.time.at(k[0]));
    const double j = std::abs(p.transform.jitterTime);
    return {lo + p.transform.timeShift - j, hi + p.transform.timeShift + j};
}

std::array<double, 2> sourceTimesOf(const StyleParams& p, const std::vector<volume::SliceGeometry>& planes)
{
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const auto& g : planes)
        for (int i : {0, std::max(0, g.width - 1)})
            for (int j : {0, std::max(0, g.height - 1)}) {
                const double t = g.pixelCenter(i, j).z;
                lo = std::min(lo, t), hi = std::max(hi, t);
            }
    const double j = std::abs(p.transform.jitterTime);
    return {lo + p.transform.timeShift - j, hi + p.transform.timeShift + j}; // none: lo > hi, no window
}

FrameWindow windowFrames(const StyleParams& p, const SceneRequest& r, int D, double fps)
{
    if (!r.sourceTimes || D < 1 || !r.solids.empty() || r.importanceLayer || r.sweep != SweepAxis::Z) return {};
    const Needs needs = needsOf(p);
    if (!(needs.worms || needs.kdCells) || needs.cube || needs.video || !needs.fields.empty()) return {};
    const double lo = (*r.sourceTimes)[0], hi = (*r.sourceTimes)[1];
    if (!(std::isfinite(lo) && std::isfinite(hi) && lo <= hi)) return {};
    // The frames the times fall between (times outside the input: render refuses them).
    const int a = int(std::clamp(std::floor(lo), 0.0, double(D - 1)));
    const int b = int(std::clamp(std::ceil(hi), 0.0, double(D - 1)));
    analysis::FrameMargin fields; // what the fields at the grown frames read
    int look = 0;
    bool flow = false;
    if (needs.worms) {
        const WormRecipe w = r.worms ? *r.worms : defaultRecipe(p).worms;
        look = std::clamp(r.wormLookBack, 0, D);
        analysis::FlowOptions fo;
        if (w.field.rfind("isodensity:", 0) == 0) fo.method = analysis::FlowMethod::IsoDensity;
        if (w.field == "flow" || fo.method == analysis::FlowMethod::IsoDensity) {
            flow = true;
            fields = analysis::widest(fields, analysis::flowMargin(fo));
        }
        if (w.density || w.importanceTrack) fields = analysis::widest(fields, analysis::importanceMargin());
        if (w.orientation) fields = analysis::widest(fields, analysis::orientationMargin());
    } else {
        // The cuts at t balance the importance of the slab [t - s, t + s] (solids::buildKdTree).
        const KdTreeRecipe k = r.kdTree ? *r.kdTree : defaultRecipe(p).kdTree;
        const double s = k.slab >= 0 ? k.slab : std::max(1.0, std::round(0.25 * (fps > 0 ? fps : 24)));
        // (before the recipe is validated: clamped, so that no value converts out of range)
        look = std::clamp(r.kdLookBack, 0, D) + int(std::ceil(std::clamp(s, 0.0, double(D))));
        fields = analysis::importanceMargin(); // colour's or a float field's (the same support)
    }
    const analysis::FrameSpan grown{std::max(0, a - look), std::min(D - 1, b + look)};
    const analysis::FrameSpan s = analysis::framesToLoad(grown, fields, D, flow);
    if (s.first == 0 && s.last == D - 1) return {}; // the whole input: as without a window
    return {s.first, s.last};
}

std::unique_ptr<SceneData> buildScene(const StyleParams& given0, const SceneRequest& r, const StageProgress& stage)
{
    auto progress = [&](const std::string& name) { return stage ? stage(name) : ProgressFn{}; };
    auto d = std::make_unique<SceneData>();
    d->params = given0;
    const StyleParams& p = d->params; // shrunk below where the clip is short
    const Needs needs = needsOf(p);
    Scene& scene = d->scene;
    const bool given = !r.solids.empty();
    const bool turned = r.sweep != SweepAxis::Z;
    // Worms left in their file, read a window of frames at a time (SceneRequest::windowSolids)
    const bool leaveInFile = r.windowSolids && !turned && drawsFromLiveSolids(p) && needs.worms && needs.fields.empty() &&
                             !needs.cube && !needs.video && !r.importanceLayer;
    if (given && leaveInFile) {
        d->solidsFile = std::make_shared<const solids::SolidsReader>(r.solids);
        d->solidsMetadata = d->solidsFile->metadata();
    } else if (given) {
        auto f = solids::readSolids(r.solids);
        d->solids = std::move(f.solids);
        d->solidsMetadata = f.metadata;
    }
    // Solids cached under the key that the input's header gives (analysis::keyCube: the keys
    // of the fields they are made from come from headers and parameters, not voxels): then
    // neither the cube nor its fields are read, only the solids file, and of the cube only
    // the fields the style maps, if any. Any miss (no file, another key, a header that cannot
    // key them) is decided again below on the loaded cube, which says why.
    bool hit = false;
    // A turned volume (SceneRequest::sweep) is made from the whole cube and caches nothing.
    const std::string cacheInput = turned ? std::string() : r.input;
    // A window of the input (SceneRequest::sourceTimes): its frames, from the header.
    std::optional<volume::Cube> head0;
    if (r.sourceTimes && !given) head0 = analysis::keyCube(r.input);
    if (head0) d->window = windowFrames(p, r, head0->info.depth, head0->info.fps);
    FrameWindow win = d->window;
    const int sourceDepth = head0 ? head0->info.depth : 0;
    if (!turned && !given && (needs.worms || needs.kdCells) && !needs.cube && !needs.video && !r.importanceLayer) {
        // The whole input's solids first: cached (by a whole render, or the preparing job of
        // frame-range chunks, render --whole), they are used for a window too, so that chunks
        // give one render's frames; then the window's own.
        const std::optional<volume::Cube> whole = head0 ? head0 : analysis::keyCube(r.input);
        for (int pass = 0; pass < (win.empty() ? 1 : 2) && !hit && whole; ++pass) {
            std::optional<volume::Cube> head = whole;
            if (pass == 1) { // the window's key: its frames (as the loaded window's)
                head->info.firstFrame += win.first;
                head->info.depth = win.count();
            }
            try {
                std::optional<solids::SolidsFile> f;
                if (needs.worms && pass == 0 && leaveInFile) { // the whole's worms, left in their file
                    const WormRecipe recipe = r.worms ? *r.worms : defaultRecipe(p).worms;
                    validate(recipe);
                    d->solidsFile = probeSolidsFile(r.input, "worms", cacheKey(recipe, *head, r.input));
                    if (d->solidsFile) f.emplace(); // the file's solids stay in it
                } else if (needs.worms) {
                    const WormRecipe recipe = r.worms ? *r.worms : defaultRecipe(p).worms;
                    validate(recipe);
                    f = probeSolids(r.input, "worms", cacheKey(recipe, *head, r.input));
                } else {
                    const KdTreeRecipe recipe = r.kdTree ? *r.kdTree : defaultRecipe(p).kdTree;
                    validate(recipe);
                    f = probeSolids(r.input, "kdtree", cacheKey(recipe, *head, r.input));
                }
                if (f) {
                    hit = true;
                    if (pass == 0) win = d->window = FrameWindow{}; // the whole's solids
                    d->solids = std::move(f->solids);
                    scene.width = head->info.width;
                    scene.height = head->info.height;
                    scene.depth = head->info.depth;
                    scene.fps = head->info.fps;
                }
            } catch (const Error&) {
                // decided on the loaded cube, whose path names what is wrong
            }
            if (hit && !needs.fields.empty()) { // the mapped fields alone, where the file holds each
                volume::LoadOptions lo;
                lo.progress = progress("load " + r.input);
                bool all = volume::detectSource(r.input) == volume::SourceKind::Vdb;
                for (const auto& f : needs.fields) all = all && head->hasField(f);
                if (all) lo.fields = needs.fields;
                d->cube = std::make_unique<volume::Cube>(volume::loadCube(r.input, lo));
                const auto& i = d->cube->info; // a file without cubist's metadata sizes itself by the grids read
                if (all && (i.width != scene.width || i.height != scene.height || i.depth != scene.depth)) {
                    lo.fields.clear();
                    d->cube = std::make_unique<volume::Cube>(volume::loadCube(r.input, lo));
                }
            }
        }
    }
    // A chunked cube's worms along its flow, over the whole input: grown a window at a time
    // into the solids cache (issue 15, item 4), the cube never held; paint and voronoi then
    // draw from the solids alone.
    if (!hit && !turned && !given && win.empty() && needs.worms && !needs.cube && !needs.video && !r.importanceLayer &&
        needs.fields.empty()) {
        const WormRecipe recipe = r.worms ? *r.worms : defaultRecipe(p).worms;
        validate(recipe);
        if (streamsWorms(r.input, recipe)) {
            const std::optional<volume::Cube> head = analysis::keyCube(r.input);
            if (head && leaveInFile) { // grown into the cache a worm at a time, and left there
                d->solidsFile = streamedSolidsFile(cacheInput, "worms", cacheKey(recipe, *head, r.input), toJson(recipe),
                                                   [&](const std::function<void(solids::Solid&&)>& sink) {
                                                       BuildReport rep;
                                                       buildWormsStreamed(r.input, recipe, stage, &rep, sink);
                                                       d->notes.insert(d->notes.end(), rep.notes.begin(), rep.notes.end());
                                                   },
                                                   d->notes);
            } else if (head) {
                d->solids = cachedSolids(cacheInput, "worms", cacheKey(recipe, *head, r.input), toJson(recipe), [&] {
                    BuildReport rep;
                    auto w = buildWormsStreamed(r.input, recipe, stage, &rep);
                    d->notes.insert(d->notes.end(), rep.notes.begin(), rep.notes.end());
                    return w;
                }, d->notes);
            }
            if (head) { // the cube is never loaded
                hit = true;
                scene.width = head->info.width;
                scene.height = head->info.height;
                scene.depth = head->info.depth;
                scene.fps = head->info.fps;
            }
        }
    }
    // The whole cube only where it is needed: slicing, an importance layer, or solids to make.
    // Data mapped at render time (StyleParams::data) is sampled from the cube.
    const bool loadWhole =
        !hit && (turned || needs.cube || r.importanceLayer || ((needs.worms || needs.kdCells) && !given) || !needs.fields.empty());
    if (loadWhole) {
        volume::LoadOptions lo;
        lo.progress = progress("load " + r.input);
        if (!win.empty()) lo.frames = FrameRange{win.first, win.last == sourceDepth - 1 ? -1 : win.last};
        // Where only mapped data needs the cube (shards textured from a field, given solids
        // sampling their data tracks), a .vdb that holds each of those fields loads them alone,
        // not every grid of the dataset.
        const bool onlyMapped = !turned && !needs.cube && !r.importanceLayer && !((needs.worms || needs.kdCells) && !given) &&
                                !needs.fields.empty() && volume::detectSource(r.input) == volume::SourceKind::Vdb;
        std::optional<volume::Cube> mappedHead; // its header (keyCube: no voxels)
        if (onlyMapped) {
            mappedHead = analysis::keyCube(r.input);
            bool all = mappedHead.has_value();
            for (const auto& f : needs.fields) all = all && mappedHead->hasField(f);
            if (all) lo.fields = needs.fields;
        }
        d->cube = std::make_unique<volume::Cube>(sweepCube(volume::loadCube(r.input, lo), r.sweep));
        if (!lo.fields.empty()) { // a file without cubist's metadata sizes itself by the grids read
            const auto& i = d->cube->info;
            const auto& h = mappedHead->info;
            if (i.width != h.width || i.height != h.height || (win.empty() && i.depth != h.depth)) {
                lo.fields.clear();
                d->cube = std::make_unique<volume::Cube>(volume::loadCube(r.input, lo));
            }
        }
        scene.width = d->cube->info.width;
        scene.height = d->cube->info.height;
        scene.depth = d->cube->info.depth;
        scene.fps = d->cube->info.fps;
        // Worms on a scalar volume take their colour from a field through a colour map (the
        // recipe's colour); kd-tree cells balance a field's gradient and take a field's colour
        // (the recipe's importance "gradient:NAME" and data.colour), or need colour.
        const bool byValue = (needs.worms && r.worms && !colourOf(*r.worms).field.empty()) ||
                             (needs.kdCells && r.kdTree && r.kdTree->importance != "colour" && !p.data.colour.field.empty());
        if ((needs.worms || needs.kdCells) && !given && !byValue && !d->cube->hasField(volume::kColorField)) {
            std::string names;
            for (const auto& f : d->cube->fields()) names += (names.empty() ? "" : ", ") + f.name;
            throw ValueError(r.input + ": the " + std::string(toString(p.style)) + " style grows its solids from colour video (a \"" +
                             volume::kColorField + "\" field); this cube has " + names +
                             (needs.worms ? " (for a scalar volume give the worms' recipe a colour)"
                                          : " (for a scalar volume give the kd-tree's recipe importance \"gradient:FIELD\" and "
                                            "the style file data.colour.field)"));
        }
    }
    // Given solids drawn alone (no frames, cube or field read): the frame size and length from
    // a .vdb's header, no frame source opened (which opens every chunk of a chunked cube).
    bool sized = false;
    if (given && !d->cube && !hit && !needs.video && volume::detectSource(r.input) == volume::SourceKind::Vdb) {
        const std::optional<volume::Cube> head = analysis::keyCube(r.input);
        if (head && head->info.width > 0 && head->info.height > 0 && head->info.depth > 0) {
            scene.width = head->info.width;
            scene.height = head->info.height;
            scene.depth = head->info.depth;
            sized = true;
        }
    }
    if (needs.video || (!d->cube && !hit && !sized)) { // frames streamed (or, with the cube loaded, read from it)
        // shards with data.colour texture from the field's values (the style maps each sample)
        const bool byField = p.style == StyleKind::Shards && !p.data.colour.field.empty() && d->cube;
        d->video = byField ? fieldFrames(*d->cube, p.data.colour.field) : d->cube ? cubeFrames(*d->cube) : fileFrames(r.input);
        scene.width = d->video->width();
        scene.height = d->video->height();
        scene.depth = d->video->frameCount();
        if (needs.video) scene.video = d->video.get();
        // A ring of 2N + 1 frames on a shorter clip: N shrinks to fit (a still: N = 0).
        const int frames = d->video->frameCount();
        for (auto [ring, key] : {std::pair<int*, const char*>{&d->params.shards.ring, "shards.ring"},
                                 std::pair<int*, const char*>{&d->params.mosaic.ring, "mosaic.ring"}}) {
            const bool used = (p.style == StyleKind::Shards && ring == &d->params.shards.ring) ||
                              (p.style == StyleKind::Mosaic && ring == &d->params.mosaic.ring);
            if (!used || frames < 1 || 2 * std::int64_t(*ring) + 1 <= frames) continue;
            const int fit = (frames - 1) / 2;
            d->notes.push_back(std::string(key) + " " + std::to_string(*ring) + " shrank to " + std::to_string(fit) +
                               ": the clip has " + std::to_string(frames) + (frames == 1 ? " frame" : " frames") +
                               " and the ring holds 2N + 1");
            *ring = fit;
        }
    }
    if (p.style == style::StyleKind::Shards && !p.shards.videoB.empty()) {
        // one file (not a sequence or a folder of frames): a regular file, never a FIFO or device
        std::error_code ec;
        if (!isSequencePattern(p.shards.videoB) && !std::filesystem::is_directory(p.shards.videoB, ec))
            requireRegularFile(p.shards.videoB, "second video (shards.video_b)");
        d->videoB = fileFrames(p.shards.videoB);
        scene.videoB = d->videoB.get();
    }
    if (d->cube && r.importanceLayer) { // the fields of solids to make: only when they are made
        analysis::AnalysisRequest req;
        req.importance = true;
        const auto rep = analysis::ensureFields(*d->cube, cacheInput, req, progress("analyze " + r.input));
        d->notes = rep.notes;
    }
    if (needs.worms && !given && !hit) {
        const WormRecipe recipe = r.worms ? *r.worms : defaultRecipe(p).worms;
        validate(recipe); // before the key: a bad field is named, not hashed
        d->solids = cachedSolids(cacheInput, "worms", cacheKey(recipe, *d->cube, r.input), toJson(recipe), [&] {
            BuildReport rep;
            auto w = buildWorms(*d->cube, cacheInput, recipe, stage, &rep);
            d->notes.insert(d->notes.end(), rep.notes.begin(), rep.notes.end());
            return w;
        }, d->notes);
    }
    if (needs.kdCells && !given && !hit) {
        const KdTreeRecipe recipe = r.kdTree ? *r.kdTree : defaultRecipe(p).kdTree;
        validate(recipe);
        d->solids = cachedSolids(cacheInput, "kdtree", cacheKey(recipe, *d->cube, r.input), toJson(recipe), [&] {
            BuildReport rep;
            auto k = buildKdTree(*d->cube, cacheInput, recipe, stage, &rep);
            d->notes.insert(d->notes.end(), rep.notes.begin(), rep.notes.end());
            return k;
        }, d->notes);
    }
    if (!win.empty()) { // into the input's frame numbers
        shiftSolids(d->solids, win.first);
        scene.depth = sourceDepth;
        d->notes.push_back(r.input + ": frames " + std::to_string(win.first) + ".." + std::to_string(win.last) + " of " +
                           std::to_string(sourceDepth) + " loaded (the output's window and its margins)");
    }
    if (!needs.fields.empty()) { // fields the style maps, along the worms that lack them
        sampleDataTracks(d->solids, *d->cube, needs.fields);
        resolveDataRanges(d->params.data, d->cube.get(), d->solids);
    }
    scene.solids = &d->solids;
    scene.solidsName = r.solids;
    if (needs.shardLines) {
        if (!p.shards.lines.empty())
            scene.lines = solids::readCuttingLines(p.shards.lines, scene.width, scene.height);
        else if (given && metadataString(d->solidsMetadata, "kind", r.solids) == "shards")
            scene.lines = solids::parseCuttingLines(d->solidsMetadata, r.solids, scene.width, scene.height);
        else
            throw ValueError("shards style: no cutting lines (give ShardParams::lines, or SceneRequest::solids of kind shards)");
    }
    if (needs.cube) scene.cube = d->cube.get();
    scene.textures = loadStyleTextures(p);
    if (scene.width <= 0) throw ValueError(r.input + ": no frames to render");
    return d;
}

namespace {
template <class R>
R recipeOver(const R& base, const std::string& text, const std::string& file,
             R (*fromJson)(const std::string&, const std::string&))
{
    fromJson(text, file);
    nlohmann::json merged = parseJson(toJson(base), "default recipe");
    merged.update(parseJson(text, file));
    return fromJson(merged.dump(), file);
}
} // namespace

void applyRecipeFile(const StyleParams& p, const std::string& file, SceneRequest& req)
{
    const std::string name = printable(file);
    if (!req.solids.empty())
        throw ValueError("--recipe " + name + " with --solids: the solids are made already (expected one or the other)");
    const StyleRecipe defaults = defaultRecipe(p);
    if (defaults.kind != StyleRecipe::Kind::Worms && defaults.kind != StyleRecipe::Kind::KdTree)
        throw ValueError("--recipe " + name + ": the " + style::toString(p.style) +
                         " style makes no solids from a recipe (expected --style paint or voronoi for worms, "
                         "tiles for a kd-tree)");
    const std::string text = readInputFile(file, std::size_t(1) << 20, "recipe");
    if (defaults.kind == StyleRecipe::Kind::Worms)
        req.worms = recipeOver(defaults.worms, text, file, &wormRecipeFromJson);
    else
        req.kdTree = recipeOver(defaults.kdTree, text, file, &kdTreeRecipeFromJson);
}

} // namespace cubist::pipeline

namespace cubist::pipeline {

std::unique_ptr<style::Style> makeSceneStyle(const SceneData& d, int chunk)
{
    if (chunk <= 0) {
        chunk = 16;
        if (const char* e = std::getenv("CUBIST_SOLIDS_CHUNK"); e && *e) {
            char* end = nullptr;
            errno = 0;
            const long v = std::strtol(e, &end, 10);
            if (errno != 0 || end == e || *end != '\0' || v < 1 || v > 1000000)
                throw ValueError("CUBIST_SOLIDS_CHUNK = " + printable(e) +
                                 ": expected the output frames whose solids are read at once, 1 to 1000000");
            chunk = int(v);
        }
    }
    if (d.solidsFile) return std::make_unique<WindowedStyle>(d.params, d.scene, d.solidsFile, chunk);
    return style::makeStyle(d.params, d.scene);
}

} // namespace cubist::pipeline
