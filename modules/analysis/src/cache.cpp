#include <cubist/analysis/cache.h>
#include <cubist/analysis/margins.h>
#include <cubist/analysis/scalar_importance.h>
#include <cubist/core/error.h>
#include <cubist/core/hash.h>
#include <cubist/core/memory.h>
#include <cubist/core/text.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/io.h>
#include <cubist/volume/precheck.h>
#include <cubist/volume/vdb.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace fs = std::filesystem;

namespace cubist::analysis {
namespace {

std::string hex(std::uint64_t v)
{
    char b[17];
    std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
    return b;
}

/// The parameters a group depends on, as readable text (stored beside the key).
std::string params(const std::string& group, const AnalysisRequest& r, const std::string& field,
                   const std::array<double, 2>& grey = {0, 1})
{
    std::ostringstream s;
    s.precision(17);
    s << group << " field=" << field;
    if (group == "flow" && r.flowOptions.method == FlowMethod::IsoDensity) {
        s << " method=" << toString(r.flowOptions.method) << " eps=" << r.flowOptions.eps;
    } else if (group == "flow") {
        s << " method=" << toString(r.flowOptions.method);
        if (r.flowOptions.method == FlowMethod::Dis) s << " preset=" << r.flowOptions.disPreset;
        s << " confidence=" << toString(r.flowOptions.confidence);
        if (r.flowOptions.confidence != FlowConfidence::None)
            s << " change_low=" << r.flowOptions.changeLow << " change_high=" << r.flowOptions.changeHigh
              << " noise=" << r.flowOptions.noiseLevel;
        // A scalar's slices are mapped from its range onto [0, 1] first (greyRange).
        if (grey[0] != 0 || grey[1] != 1) s << " grey=" << grey[0] << "," << grey[1];
    } else {
        s << " sigma_d=" << r.fields.derivativeSigma << " sigma_s=" << r.fields.spatialSigma
          << " sigma_t=" << r.fields.temporalSigma;
    }
    // Bump when a computation changes. Fields 2: gradients and tensors in double, flatness
    // relative to the field's peak (issue 10). Flow 2: times its confidence (issue 12).
    s << " algorithm=" << 2;
    return s.str();
}

/// What of the cube a field depends on besides the input's identity: the frames and scale loaded.
std::string window(const volume::Cube& c)
{
    std::ostringstream s;
    const auto& i = c.info;
    s << "dims=" << i.width << "x" << i.height << "x" << i.depth << " first=" << i.firstFrame << " scale=" << i.scale;
    return s.str();
}

std::string identity(const volume::Cube& c, const std::string& inputPath)
{
    std::ostringstream s;
    std::error_code ec;
    const auto canon = fs::weakly_canonical(inputPath, ec);
    s << (ec ? inputPath : canon.string());
    if (fs::is_regular_file(inputPath, ec)) {
        s << " size=" << fs::file_size(inputPath, ec)
          << " mtime=" << fs::last_write_time(inputPath, ec).time_since_epoch().count();
    }
    s << " " << window(c);
    return s.str();
}

std::vector<std::string> gridsOf(const std::string& group)
{
    if (group == "importance") return {kImportanceField};
    if (group == "orientation") return {kOrientationField, kCoherenceField};
    return {kFlowField};
}

void compute(volume::Cube& cube, const std::string& group, const AnalysisRequest& r,
             const ProgressFn& p)
{
    if (group == "importance") computeImportance(cube, r.fields, p);
    else if (group == "orientation") computeOrientation(cube, r.fields, p);
    else computeFlow(cube, r.flowOptions, p);
}

} // namespace

std::string cacheKey(const volume::Cube&, const std::string&, const std::string&, const AnalysisRequest&);

namespace {
/// What a cache file says of itself, from its header only. Throws cubist::Error when it
/// cannot be read; key and params are empty when the metadata is missing.
struct Stored {
    std::string key, params;
    std::vector<std::string> grids;
};
Stored readStored(const std::string& file, const std::string& group)
{
    const volume::Cube head = volume::readVdbHeader(file);
    const auto g = volume::findGrid(head, gridsOf(group).front());
    Stored s;
    s.grids = head.fieldNames();
    if (auto k = g->getMetadata<openvdb::StringMetadata>("cache_key")) s.key = k->value();
    if (auto p = g->getMetadata<openvdb::StringMetadata>("cache_params")) s.params = p->value();
    return s;
}

std::string resolvedParams(const volume::Cube& c, const std::string& group, const AnalysisRequest& r);

/// The groups a request asks for, in the order they are computed.
std::vector<std::string> groupsOf(const AnalysisRequest& r)
{
    std::vector<std::string> g;
    if (r.importance) g.push_back("importance");
    if (r.orientation) g.push_back("orientation");
    if (r.flow) g.push_back("flow");
    return g;
}

/// The request with the field it analyses named: a cube's only field stops being its
/// default once a derived grid is added, so it is named before any is.
AnalysisRequest withField(const AnalysisRequest& request, const volume::Cube& cube)
{
    AnalysisRequest r = request;
    if (r.fields.field.empty() && cube.fieldNames().size() == 1) r.fields.field = cube.defaultField();
    if (r.flowOptions.field.empty() && cube.fieldNames().size() == 1) r.flowOptions.field = cube.defaultField();
    return r;
}


/// GROUP-<16 hex>.vdb: the hash of what varies within one input's folder, the parameters
/// (the field, the method and its options) and the frames and scale loaded, so that each
/// variant has a file of its own. The input's identity (path, size, time) is left out: a
/// changed input replaces its variants' files instead of adding more.
std::string variantName(const volume::Cube& c, const std::string& group, const AnalysisRequest& r)
{
    return group + "-" + hex(fnv1a64(resolvedParams(c, group, r) + "|" + window(c))) + ".vdb";
}

std::string cacheFile(const volume::Cube& c, const std::string& inputPath, const std::string& group,
                      const AnalysisRequest& r)
{
    return cacheDir(inputPath) + "/" + variantName(c, group, r);
}

/// A chunked cache file's chunks, from their headers alone (volume::readVdbChunkHeaders: each
/// a regular file, the chunk of its frames and of the index's cube, with the group's grids),
/// each grid keyed `key` as the index is: a chunk killed half-written, replaced or taken from
/// another cache is never a hit. Nothing to check for a one-file cache. Throws Error naming the
/// chunk.
void checkCachedChunks(const std::string& file, const std::string& group, const std::string& key)
{
    for (const auto& chunk : volume::readVdbChunkHeaders(file))
        for (const auto& name : gridsOf(group)) {
            const auto k = volume::findGrid(chunk, name)->getMetadata<openvdb::StringMetadata>("cache_key");
            if (!k || k->value() != key)
                throw ValueError(printable(chunk.info.source) + ": a chunk of another cache (key " +
                                 (k ? printable(k->value()) : std::string("none")) + ", its index " +
                                 printable(fs::path(file).filename().string()) + " has " + key + ")");
        }
}

/// Whether the cache holds this group under the current key; `chunks`: and every chunk of a
/// chunked file is whole and of that key (checkCachedChunks). `notes` receives why an
/// existing file is not a hit when it cannot be read.
bool cacheMatches(const volume::Cube& cube, const std::string& inputPath, const std::string& group,
                  const AnalysisRequest& r, bool chunks = false, std::vector<std::string>* notes = nullptr)
{
    if (inputPath.empty()) return false;
    try {
        const std::string file = cacheFile(cube, inputPath, group, r);
        std::error_code ec;
        if (!fs::exists(file, ec)) return false;
        const std::string key = cacheKey(cube, inputPath, group, r);
        if (readStored(file, group).key != key) return false;
        if (chunks) checkCachedChunks(file, group, key);
        return true;
    } catch (const Error& e) {
        if (notes) notes->push_back(std::string(e.what()) + "; recomputing");
        return false;
    }
}

/// Loads the grids of `group` from `file` into `cube` when its key is `key` (named `names`,
/// else as stored); true on a hit. A file with another key or an unreadable one is a miss,
/// with a note saying why.
bool loadCached(volume::Cube& cube, const std::string& file, const std::string& key, const std::string& group,
                CacheReport& report, const std::vector<std::string>& names = {})
{
    std::error_code ec;
    if (file.empty() || !fs::exists(file, ec)) return false;
    try {
        if (readStored(file, group).key != key) {
            report.notes.push_back(file + ": written with other parameters or input; recomputing");
            return false;
        }
        checkCachedChunks(file, group, key); // a chunked file's chunks: all of this key
        const auto grids = gridsOf(group);
        volume::LoadOptions lo;
        lo.fields = grids;
        const volume::Cube cached = volume::loadCube(file, lo);
        for (std::size_t i = 0; i < grids.size(); ++i) {
            auto g = volume::findGrid(cached, grids[i]);
            if (i < names.size()) g->setName(names[i]);
            volume::setGrid(cube, g);
        }
        touchCacheFile(file); // its last use, for eviction
        return true;
    } catch (const Error& e) {
        report.notes.push_back(std::string(e.what()) + "; recomputing");
        return false;
    }
}

/// Writes the cube's grids `names` (stored as `group`'s grids) to the group's variant file,
/// atomically, and removes the group's plain-named file of an older cubist from that folder
/// (never read: its name says nothing of the variant).
void writeCached(const volume::Cube& cube, const std::string& inputPath, const std::string& group,
                 const AnalysisRequest& r, const std::string& file, const std::string& key,
                 const std::vector<std::string>& names, CacheReport& report)
{
    const auto grids = gridsOf(group);
    try {
        const std::string dir = cacheDir(inputPath, CacheUse::Write);
        const std::string target = dir + "/" + fs::path(file).filename().string(); // named before computing
        volume::Cube out;
        out.info = cube.info;
        for (std::size_t i = 0; i < grids.size(); ++i) {
            auto g = volume::findGrid(cube, i < names.size() ? names[i] : grids[i])->copyGrid();
            g->setName(grids[i]);
            g->insertMeta("cache_key", openvdb::StringMetadata(key));
            g->insertMeta("cache_params", openvdb::StringMetadata(resolvedParams(cube, group, r)));
            volume::setGrid(out, g);
        }
        volume::saveVdb(out, target);
        for (auto& n : cacheFileWritten(inputPath, target)) report.notes.push_back(std::move(n));
        const std::string legacy = dir + "/" + group + ".vdb";
        std::error_code ec;
        if (fs::is_regular_file(fs::symlink_status(legacy, ec)) && fs::remove(legacy, ec))
            report.notes.push_back(legacy + ": an older cubist's cache file (never read by this one); removed");
    } catch (const Error& e) {
        report.uncached.push_back(group);
        report.notes.push_back(group + ": computed but not cached (" + e.what() + ")");
    }
}
} // namespace

AnalysisRequest parseFieldList(const std::string& list)
{
    AnalysisRequest r;
    for (const auto& f : split(list, ',')) {
        if (f == "importance") r.importance = true;
        else if (f == "orientation") r.orientation = true;
        else if (f == "flow") r.flow = true;
        else if (f == "all") r.importance = r.orientation = r.flow = true;
        else
            throw ValueError("analysis::parseFieldList(list) '" + f + "': expected importance, orientation, flow or all");
    }
    return r;
}

namespace {
std::string resolvedParams(const volume::Cube& c, const std::string& group, const AnalysisRequest& r)
{
    const std::string field = group == "flow" ? r.flowOptions.field : r.fields.field;
    const std::string f = field.empty() ? c.defaultField() : field;
    std::array<double, 2> grey{0, 1};
    if (group == "flow" && r.flowOptions.method != FlowMethod::IsoDensity && c.hasField(f)) grey = greyRange(c, f);
    return params(group, r, f, grey);
}
} // namespace

std::string cacheKey(const volume::Cube& c, const std::string& inputPath, const std::string& group,
                     const AnalysisRequest& r)
{
    return hex(fnv1a64(identity(c, inputPath) + "|" + resolvedParams(c, group, r)));
}

AnalysisRequest requestFromParams(const std::string& text)
{
    AnalysisRequest r;
    const auto words = split(text, ' ');
    if (words.empty()) return r;
    r.importance = words[0] == "importance";
    r.orientation = words[0] == "orientation";
    r.flow = words[0] == "flow";
    for (std::size_t i = 1; i < words.size(); ++i) {
        const auto eq = words[i].find('=');
        if (eq == std::string::npos) continue;
        const std::string k = words[i].substr(0, eq), v = words[i].substr(eq + 1);
        try {
            if (k == "field") r.fields.field = r.flowOptions.field = v;
            else if (k == "sigma_d") r.fields.derivativeSigma = std::stod(v);
            else if (k == "sigma_s") r.fields.spatialSigma = std::stod(v);
            else if (k == "sigma_t") r.fields.temporalSigma = std::stod(v);
            else if (k == "method") r.flowOptions.method = parseFlowMethod(v);
            else if (k == "preset") r.flowOptions.disPreset = std::stoi(v);
            else if (k == "confidence") r.flowOptions.confidence = parseFlowConfidence(v);
            else if (k == "change_low") r.flowOptions.changeLow = std::stod(v);
            else if (k == "change_high") r.flowOptions.changeHigh = std::stod(v);
            else if (k == "noise") r.flowOptions.noiseLevel = std::stod(v);
            else if (k == "eps") r.flowOptions.eps = std::stod(v);
        } catch (const std::exception&) {
            // an unreadable parameter gives a request whose key cannot match: "stale"
        }
    }
    return r;
}

CacheReport ensureFields(volume::Cube& cube, const std::string& inputPath, const AnalysisRequest& request,
                         const ProgressFn& progress)
{
    // The field analysed, named before any grid is added: a scalar volume's only field stops
    // being the default once its importance is there.
    const AnalysisRequest r = withField(request, cube);
    CacheReport report;
    const std::vector<std::string> groups = groupsOf(r);
    // Importance and orientation share one sweep when both must be computed.
    bool fusedDone = false;
    for (const auto& group : groups) {
        const std::string key = inputPath.empty() ? "" : cacheKey(cube, inputPath, group, r);
        const std::string file = inputPath.empty() ? "" : cacheFile(cube, inputPath, group, r);
        if (loadCached(cube, file, key, group, report)) {
            report.reused.push_back(group);
            continue;
        }
        if (fusedDone && group == "orientation") {
            // computed with importance below
        } else if (group == "importance" && r.orientation && !cube.hasField(kOrientationField) &&
                   !cacheMatches(cube, inputPath, "orientation", r)) {
            computeImportanceAndOrientation(cube, r.fields, progress);
            fusedDone = true;
        } else {
            compute(cube, group, r, progress);
        }
        report.computed.push_back(group);
        if (!file.empty()) writeCached(cube, inputPath, group, r, file, key, gridsOf(group), report);
    }
    return report;
}

namespace {
/// value_min and value_max of `chunk`'s grid `name` over frames [t0, t1]: every voxel of the
/// frames (every component), as the whole cube's writers record them.
void setChunkRange(volume::Cube& chunk, const std::string& name, int t0, int t1)
{
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    std::vector<float> buf;
    for (int t = t0; t <= t1; ++t) {
        volume::readFrame(chunk, name, t, buf);
        const auto [mn, mx] = std::minmax_element(buf.begin(), buf.end());
        if (mn == buf.end()) continue;
        lo = std::min<double>(lo, *mn);
        hi = std::max<double>(hi, *mx);
    }
    auto g = volume::findGrid(chunk, name);
    g->insertMeta("value_min", openvdb::DoubleMetadata(lo));
    g->insertMeta("value_max", openvdb::DoubleMetadata(hi));
}

int floor8(int v) { return v < 0 ? 0 : v / 8 * 8; }
} // namespace

void loadCachedWindow(volume::Cube& window, const std::string& inputPath, const AnalysisRequest& request, int first, int last)
{
    const std::optional<volume::Cube> head = keyCube(inputPath);
    if (!head) throw ValueError(printable(inputPath) + ": its header does not key a cache (expected a cubist .vdb or a video)");
    if (first < 0 || last < first || last >= head->info.depth)
        throw ValueError(printable(inputPath) + ": frames " + std::to_string(first) + " to " + std::to_string(last) +
                         " (expected frames within 0 to " + std::to_string(head->info.depth - 1) + ")");
    const AnalysisRequest r = withField(request, *head);
    for (const auto& g : groupsOf(r)) {
        if (!cacheMatches(*head, inputPath, g, r))
            throw ValueError(printable(inputPath) + ": its " + g +
                             " fields are not cached under its current key (expected cubist analyze to have made them)");
        const std::string file = cacheFile(*head, inputPath, g, r);
        volume::LoadOptions lo;
        lo.fields = gridsOf(g);
        lo.frames = FrameRange{first, last};
        const volume::Cube cached = volume::loadCube(file, lo);
        for (const auto& name : lo.fields) volume::setGrid(window, volume::findGrid(cached, name));
        touchCacheFile(file); // its last use, for eviction
    }
}

namespace {

/// The leaves of `from`'s grids (takeFrames' result, at `into`'s t) put back into `into`'s
/// grids of the same names, where takeFrames left inactive background tiles: `into` as it was
/// before it lent them (its tiles never left it; `from`'s copies of them are dropped).
/// Moves every leaf of `from` into `to` when both are GridT grids; false otherwise.
template <typename GridT>
bool moveLeaves(const openvdb::GridBase::Ptr& from, const openvdb::GridBase::Ptr& to)
{
    const auto f = openvdb::gridPtrCast<GridT>(from), t = openvdb::gridPtrCast<GridT>(to);
    if (!f || !t) return false;
    std::vector<typename GridT::TreeType::LeafNodeType*> leaves;
    f->tree().stealNodes(leaves);
    for (auto* leaf : leaves) t->tree().addLeaf(leaf);
    return true;
}

void giveBack(volume::Cube& into, volume::Cube&& from)
{
    for (const auto& g : from.grids()->grids) {
        const auto to = volume::findGrid(into, g->getName());
        if (!moveLeaves<openvdb::FloatGrid>(g, to) && !moveLeaves<openvdb::Vec3fGrid>(g, to))
            throw std::logic_error("giveBack: grid '" + g->getName() + "' is not the window's");
    }
    from = volume::Cube();
}

} // namespace

CacheReport ensureFieldsStreamed(const std::string& inputPath, const AnalysisRequest& request, int chunkFrames,
                                 const ProgressFn& progress)
{
    if (chunkFrames != 0 && (chunkFrames < 8 || chunkFrames % 8 != 0 || std::int64_t(chunkFrames) > volume::kMaxVolumeSide))
        throw ValueError("analysis::ensureFieldsStreamed chunkFrames " + std::to_string(chunkFrames) +
                         ": expected a multiple of 8 from 8 to " + std::to_string(volume::kMaxVolumeSide));
    const int inputK = volume::vdbChunkFrames(inputPath); // throws for an unreadable header
    if (inputK <= 0)
        throw ValueError(printable(inputPath) + ": not a chunked .vdb (expected an index written by ingest --chunk-frames)");
    const int K = chunkFrames == 0 ? inputK : chunkFrames;
    const volume::Cube head = volume::readVdbHeader(inputPath);
    const AnalysisRequest r = withField(request, head);
    CacheReport report;
    std::vector<std::string> groups; // those to compute
    for (const auto& g : groupsOf(r)) {
        if (cacheMatches(head, inputPath, g, r, true, &report.notes)) {
            touchCacheFile(cacheFile(head, inputPath, g, r));
            report.reused.push_back(g);
        } else {
            groups.push_back(g);
        }
    }
    if (groups.empty()) return report;
    // Every chunk of the input checked from its header before any window's work: a chunk
    // missing, damaged or of another cube fails now, not hours in.
    (void)volume::readVdbChunkHeaders(inputPath);
    const auto wants = [&](const char* g) { return std::find(groups.begin(), groups.end(), g) != groups.end(); };
    const bool imp = wants("importance"), ori = wants("orientation"), flow = wants("flow");
    const int D = head.info.depth;
    // What a window's frames read: importance and orientation their margins; DIS and Farneback
    // the next frame (the window runs to the next one's first frame); the constant-density flow
    // a frame either side.
    FrameMargin fields;
    if (imp) fields = widest(fields, importanceMargin(r.fields));
    if (ori) fields = widest(fields, orientationMargin(r.fields));
    const bool iso = r.flowOptions.method == FlowMethod::IsoDensity;
    const FrameMargin flowM = iso ? flowMargin(r.flowOptions) : FrameMargin{0, 1};

    struct Out {
        std::string group, file, key;
        std::unique_ptr<volume::ChunkedVdbWriter> writer;
    };
    // Destroyed newest first: each writer removes its uncommitted chunks and then the folders
    // it made, which the first one's (the cache folder itself) must find empty. In the order
    // a window writes its chunks (flow first), so that the first is the one that made them.
    struct Outs : std::vector<Out> {
        ~Outs() { clear(); }
        void clear()
        {
            while (!empty()) pop_back();
        }
    } outs;
    std::string dir;
    try {
        dir = cacheDir(inputPath, CacheUse::Write);
        std::vector<std::string> order = groups;
        std::stable_partition(order.begin(), order.end(), [](const std::string& g) { return g == "flow"; });
        for (const auto& g : order) {
            Out o;
            o.group = g;
            o.file = dir + "/" + variantName(head, g, r);
            o.key = cacheKey(head, inputPath, g, r);
            o.writer = std::make_unique<volume::ChunkedVdbWriter>(o.file, K, volume::VdbWriteOptions{},
                                                                   volume::inputFiles(inputPath));
            outs.push_back(std::move(o));
        }
    } catch (const Error& e) {
        // Nowhere to keep the fields, and a long cube's fields are not held: nothing to do.
        for (const auto& g : groups) report.uncached.push_back(g);
        report.notes.push_back(std::string("streamed fields not computed: the cache cannot be written (") + e.what() + ")");
        return report;
    }
    std::string failed, why; // the group whose cache could not be written, and why
    FlowCarry carry;
    volume::Cube lastFlow; // the flow of the frame after the last window: a one-frame window's
    // Each window's field leaves, once its chunks are written, for the next window's fields:
    // memory faulted in already, not fresh pages (issue 16 item 3). The stock sits beside the
    // next window's colour and flow; that it raises no peak is the work of the moves below
    // (takeFrames: the window loaded, the flow's frames and the chunks without a copy).
    FieldLeafStock stock;
    // Writes group o's chunk `c` of frames a..b (its grids' range, transform and key set here);
    // false, with `failed` and `why` set, when it cannot be kept.
    const auto writeChunk = [&](Out& o, volume::Cube& c, int a, int b) {
        c.info = head.info;
        for (const auto& name : gridsOf(o.group)) {
            setChunkRange(c, name, a, b);
            auto g = volume::findGrid(c, name);
            g->setTransform(volume::cubeTransform(head.info));
            g->insertMeta("cache_key", openvdb::StringMetadata(o.key));
            g->insertMeta("cache_params", openvdb::StringMetadata(resolvedParams(head, o.group, r)));
        }
        try {
            o.writer->add(c);
            return true;
        } catch (const Error& e) {
            failed = o.group;
            why = e.what();
            return false;
        }
    };
    const int windows = (D + K - 1) / K;
    for (int w = 0; w < windows; ++w) {
        const int a = w * K, b = std::min(D, a + K) - 1; // the window's own frames
        // Frames to load: the union of what each group reads, the first rounded down to a
        // multiple of 8 (leaves move whole).
        int lo = a, hi = b;
        if (imp || ori) {
            lo = std::min(lo, a - fields.before);
            hi = std::max(hi, b + fields.after);
        }
        if (flow) {
            lo = std::min(lo, a - flowM.before);
            hi = std::max(hi, b + flowM.after);
        }
        lo = floor8(lo);
        hi = std::min(hi, D - 1);
        // Read at the frames' own t (a box, not a frame range) and moved to t - lo: the frame
        // range's reader would shift a copy of the window (twice its colour at once).
        volume::LoadOptions lopt;
        lopt.window = volume::VoxelBox{{0, 0, lo}, {head.info.width - 1, head.info.height - 1, hi}};
        volume::Cube win;
        {
            volume::Cube read = volume::loadCube(inputPath, lopt);
            win = volume::takeFrames(read, lo, hi, -lo);
            win.info.firstFrame += lo;
            win.info.depth = hi - lo + 1;
            for (const auto& g : read.grids()->grids) // the whole cube's range, as the frame range's reader keeps it
                for (const char* k : {"value_min", "value_max"})
                    if (auto m = g->getMetadata<openvdb::DoubleMetadata>(k)) volume::findGrid(win, g->getName())->insertMeta(k, *m);
        }
        volume::Cube chunks[3]; // by group: importance, orientation, flow
        // The flow first, on its own frames (lent by the window, not copied), and its chunk
        // written before the fields are added to the window (memory: the window's colour and
        // one stage's grids).
        if (flow) {
            const std::string field = r.flowOptions.field.empty() ? win.defaultField() : r.flowOptions.field;
            if (a == b && a == D - 1 && D > 1 && !iso) {
                chunks[2] = std::move(lastFlow); // frame D - 1 repeats the pair before it: computed last window
            } else {
                // DIS and Farneback on frames a..b+1 (a sub-cube starting at a, for the carry);
                // the constant-density flow on the loaded window.
                volume::Cube sub;
                int subFirst = lo;
                if (iso) {
                    sub.info = win.info;
                    volume::setGrid(sub, volume::findGrid(win, field));
                } else {
                    // the window's leaves of frames a..b+1 lent to `sub` (moved, not copied), and
                    // given back below
                    sub = volume::takeFrames(win, a - lo, std::min(hi, b + 1) - lo, -(a - lo));
                    sub.info.firstFrame = win.info.firstFrame + (a - lo);
                    sub.info.depth = std::min(hi, b + 1) - a + 1;
                    subFirst = a;
                    for (const char* k : {"value_min", "value_max"}) // the colour's range: the whole cube's
                        if (auto m = volume::findGrid(win, field)->getMetadata<openvdb::DoubleMetadata>(k))
                            volume::findGrid(sub, field)->insertMeta(k, *m);
                }
                computeFlow(sub, r.flowOptions, {}, carry);
                volume::Cube only, lent;
                only.info = lent.info = sub.info;
                for (const auto& g : sub.grids()->grids) volume::setGrid(g->getName() == kFlowField ? only : lent, g);
                sub = volume::Cube();
                if (!iso) giveBack(win, volume::takeFrames(lent, 0, std::min(hi, b + 1) - a, a - lo));
                lent = volume::Cube();
                if (!iso && b + 1 == D - 1) // the next window is frame D - 1 alone
                    lastFlow = volume::cubeFrames(only, b + 1 - subFirst, b + 1 - subFirst, subFirst);
                chunks[2] = volume::takeFrames(only, a - subFirst, b - subFirst, subFirst);
            }
            // Written now: its memory is free again before the fields take theirs.
            const auto o = std::find_if(outs.begin(), outs.end(), [](const Out& x) { return x.group == "flow"; });
            if (!writeChunk(*o, chunks[2], a, b)) break; // nothing can be kept: no more windows to compute
            chunks[2] = volume::Cube();
        }
        if (imp || ori) {
            if (imp && ori) computeImportanceAndOrientation(win, r.fields, {}, &stock);
            else if (imp) computeImportance(win, r.fields, {}, &stock);
            else computeOrientation(win, r.fields, {}, &stock);
            volume::Cube fieldsOnly;
            fieldsOnly.info = win.info;
            for (const char* n : {kImportanceField, kOrientationField, kCoherenceField})
                if (win.hasField(n)) volume::setGrid(fieldsOnly, volume::findGrid(win, n));
            win = volume::Cube(); // its colour; and fieldsOnly then holds the fields alone
            const volume::Cube part = volume::takeFrames(fieldsOnly, a - lo, b - lo, lo); // the chunks' leaves
            stock.recycle(std::move(fieldsOnly)); // the margins' leaves
            if (imp) volume::setGrid(chunks[0], volume::findGrid(part, kImportanceField));
            if (ori) {
                volume::setGrid(chunks[1], volume::findGrid(part, kOrientationField));
                volume::setGrid(chunks[1], volume::findGrid(part, kCoherenceField));
            }
        }
        for (auto& o : outs) {
            if (o.group == "flow") continue; // written above
            volume::Cube& c = chunks[o.group == "importance" ? 0 : 1];
            if (!writeChunk(o, c, a, b)) break;
            stock.recycle(std::move(c)); // written: its leaves for the next window
        }
        if (!failed.empty()) break; // nothing can be kept (a full disk): no more windows to compute
        win = volume::Cube();
        for (auto& c : chunks) c = volume::Cube();
        releaseFreeMemory(); // this window's pages, before the next window takes its own
        reportProgress(progress, b + 1, D);
    }
    // All groups or none: each index is written as a temporary (the last write that can fail
    // for want of space) before any is renamed into place. A group kept alone would leave the
    // disk full for a run that failed, and the callers fail without every group.
    if (failed.empty()) {
        for (auto& o : outs) {
            try {
                o.writer->prepare(head.info);
            } catch (const Error& e) {
                failed = o.group;
                why = e.what();
                break;
            }
        }
    }
    if (!failed.empty()) {
        outs.clear(); // every group's chunks and index temporaries are removed
        report.notes.push_back(failed + ": not cached (" + why + ")");
        report.uncached.push_back(failed);
        for (const auto& g : groups)
            if (g != failed) report.uncached.push_back(g);
    }
    for (auto& o : outs) {
        try {
            o.writer->commit();
            for (auto& n : cacheFileWritten(inputPath, o.file)) report.notes.push_back(std::move(n));
        } catch (const Error& e) { // a rename refused: that group alone is missing
            report.notes.push_back(o.group + ": not cached (" + e.what() + ")");
            report.uncached.push_back(o.group);
        }
    }
    for (const auto& g : groups) report.computed.push_back(g);
    return report;
}

CacheReport ensureImportanceOf(volume::Cube& cube, const std::string& inputPath, const std::string& field,
                               const std::string& grid, const FieldOptions& options, const ProgressFn& progress)
{
    AnalysisRequest r;
    r.importance = true;
    r.fields = options;
    r.fields.field = field;
    CacheReport report;
    const std::string key = inputPath.empty() ? "" : cacheKey(cube, inputPath, "importance", r);
    const std::string file = inputPath.empty() ? "" : cacheFile(cube, inputPath, "importance", r);
    if (loadCached(cube, file, key, "importance", report, {grid})) {
        report.reused.push_back("importance");
        return report;
    }
    addScalarImportance(cube, field, grid, options, progress);
    report.computed.push_back("importance");
    if (!file.empty()) writeCached(cube, inputPath, "importance", r, file, key, {grid}, report);
    return report;
}

std::optional<volume::Cube> keyCube(const std::string& inputPath)
{
    try {
        switch (volume::detectSource(inputPath)) {
        case volume::SourceKind::Vdb: return volume::readVdbHeader(inputPath);
        case volume::SourceKind::Video: return volume::readVideoHeader(inputPath);
        default: return std::nullopt; // sequences and volumes: the key is the loaded cube's
        }
    } catch (const Error&) {
        return std::nullopt; // loading says what is wrong
    }
}

bool cacheHits(const std::string& inputPath, const AnalysisRequest& r, CacheReport* report)
{
    const std::vector<std::string> groups = groupsOf(r);
    if (inputPath.empty() || groups.empty()) return false;
    std::error_code ec;
    if (!fs::is_directory(cacheDir(inputPath), ec)) return false; // the cheapest miss: no folder
    const auto head = keyCube(inputPath);
    if (!head) return false;
    std::vector<std::string> files;
    try {
        for (const auto& g : groups) // the cheapest miss first: a file that is not there
            if (files.push_back(cacheFile(*head, inputPath, g, r)); !fs::is_regular_file(files.back(), ec)) return false;
        for (std::size_t i = 0; i < groups.size(); ++i)
            if (readStored(files[i], groups[i]).key != cacheKey(*head, inputPath, groups[i], r)) return false;
        for (std::size_t i = 0; i < groups.size(); ++i) // a chunked file's chunks, from their headers
            checkCachedChunks(files[i], groups[i], cacheKey(*head, inputPath, groups[i], r));
    } catch (const Error&) {
        return false; // an unreadable header or a request the cube cannot key: ensureFields says why
    }
    for (const auto& f : files) touchCacheFile(f);
    if (report) report->reused = groups;
    return true;
}

std::string cacheFileOf(const volume::Cube& cube, const std::string& inputPath, const std::string& group,
                        const AnalysisRequest& r)
{
    return cacheFile(cube, inputPath, group, r);
}
std::vector<std::string> cacheGridsOf(const std::string& group) { return gridsOf(group); }

std::vector<CachedGroup> listCache(const std::string& inputPath)
{
    std::vector<CachedGroup> out;
    const std::string dir = cacheDir(inputPath);
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) return out;
    std::vector<std::string> names;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
        names.push_back(it->path().filename().string());
    std::sort(names.begin(), names.end());
    for (const char* group : {"importance", "orientation", "flow"}) {
        const std::string plain = std::string(group) + ".vdb";
        for (const auto& name : names) {
            const bool legacy = name == plain;
            if (!legacy && !(isCacheFileName(name) && name.rfind(std::string(group) + "-", 0) == 0 &&
                             name.size() == plain.size() + 17))
                continue;
            const std::string file = dir + "/" + name;
            if (!fs::is_regular_file(fs::symlink_status(file, ec))) continue;
            CachedGroup g;
            g.group = group;
            g.file = file;
            g.legacy = legacy;
            try {
                Stored s = readStored(file, group);
                g.key = std::move(s.key);
                g.params = std::move(s.params);
                g.grids = std::move(s.grids);
            } catch (const Error& e) {
                g.params = std::string("unreadable: ") + e.what();
            }
            out.push_back(g);
        }
    }
    return out;
}

} // namespace cubist::analysis
