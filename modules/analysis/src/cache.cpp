#include <cubist/analysis/cache.h>
#include <cubist/core/error.h>
#include <cubist/core/hash.h>
#include <cubist/core/text.h>
#include <cubist/volume/io.h>
#include <cubist/volume/vdb.h>

#include <cstdio>
#include <filesystem>
#include <sstream>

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
    const auto& i = c.info;
    s << " dims=" << i.width << "x" << i.height << "x" << i.depth << " first=" << i.firstFrame
      << " scale=" << i.scale;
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

std::string cacheFile(const std::string& inputPath, const std::string& group)
{
    return cacheDir(inputPath) + "/" + group + ".vdb";
}

/// Whether the cache holds this group under the current key.
bool cacheMatches(const volume::Cube& cube, const std::string& inputPath, const std::string& group,
                  const AnalysisRequest& r)
{
    if (inputPath.empty()) return false;
    const std::string file = cacheFile(inputPath, group);
    std::error_code ec;
    if (!fs::exists(file, ec)) return false;
    try {
        return readStored(file, group).key == cacheKey(cube, inputPath, group, r);
    } catch (const Error&) {
        return false;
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
    AnalysisRequest r = request;
    if (r.fields.field.empty() && cube.fieldNames().size() == 1) r.fields.field = cube.defaultField();
    if (r.flowOptions.field.empty() && cube.fieldNames().size() == 1) r.flowOptions.field = cube.defaultField();
    CacheReport report;
    std::vector<std::string> groups;
    if (r.importance) groups.push_back("importance");
    if (r.orientation) groups.push_back("orientation");
    if (r.flow) groups.push_back("flow");
    // Importance and orientation share one sweep when both must be computed.
    bool fusedDone = false;
    for (const auto& group : groups) {
        const auto grids = gridsOf(group);
        const std::string key = inputPath.empty() ? "" : cacheKey(cube, inputPath, group, r);
        const std::string file = inputPath.empty() ? "" : cacheFile(inputPath, group);
        if (!file.empty() && fs::exists(file)) {
            try {
                if (readStored(file, group).key != key) {
                    report.notes.push_back(file + ": written with other parameters or input; recomputing");
                } else {
                    volume::LoadOptions lo;
                    lo.fields = grids;
                    const volume::Cube cached = volume::loadCube(file, lo);
                    for (const auto& name : grids) volume::setGrid(cube, volume::findGrid(cached, name));
                    touchCacheFile(file); // its last use, for eviction
                    report.reused.push_back(group);
                    continue;
                }
            } catch (const Error& e) {
                report.notes.push_back(std::string(e.what()) + "; recomputing");
            }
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
        if (file.empty()) continue;
        const std::string target = cacheDir(inputPath, CacheUse::Write) + "/" + group + ".vdb";
        volume::Cube out;
        out.info = cube.info;
        for (const auto& name : grids) {
            auto g = volume::findGrid(cube, name)->copyGrid();
            g->insertMeta("cache_key", openvdb::StringMetadata(key));
            g->insertMeta("cache_params", openvdb::StringMetadata(resolvedParams(cube, group, r)));
            volume::setGrid(out, g);
        }
        try {
            volume::saveVdb(out, target);
            for (auto& n : cacheFileWritten(inputPath, target)) report.notes.push_back(std::move(n));
        } catch (const Error& e) {
            report.uncached.push_back(group);
            report.notes.push_back(group + ": computed but not cached (" + e.what() + ")");
        }
    }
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
    std::vector<std::string> groups;
    if (r.importance) groups.push_back("importance");
    if (r.orientation) groups.push_back("orientation");
    if (r.flow) groups.push_back("flow");
    if (inputPath.empty() || groups.empty()) return false;
    std::error_code ec;
    for (const auto& g : groups) // the cheapest miss first: a file that is not there
        if (!fs::is_regular_file(cacheFile(inputPath, g), ec)) return false;
    const auto head = keyCube(inputPath);
    if (!head) return false;
    try {
        for (const auto& g : groups)
            if (readStored(cacheFile(inputPath, g), g).key != cacheKey(*head, inputPath, g, r)) return false;
    } catch (const Error&) {
        return false; // an unreadable header or a request the cube cannot key: ensureFields says why
    }
    for (const auto& g : groups) touchCacheFile(cacheFile(inputPath, g));
    if (report) report->reused = groups;
    return true;
}

std::string cacheFileOf(const std::string& inputPath, const std::string& group) { return cacheFile(inputPath, group); }
std::vector<std::string> cacheGridsOf(const std::string& group) { return gridsOf(group); }

std::vector<CachedGroup> listCache(const std::string& inputPath)
{
    std::vector<CachedGroup> out;
    const std::string dir = cacheDir(inputPath);
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) return out;
    for (const char* group : {"importance", "orientation", "flow"}) {
        const std::string file = cacheFile(inputPath, group);
        if (!fs::exists(file, ec)) continue;
        CachedGroup g;
        g.group = group;
        g.file = file;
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
    return out;
}

} // namespace cubist::analysis
