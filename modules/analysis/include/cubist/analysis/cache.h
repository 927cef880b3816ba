#pragma once
// Derived fields cached beside their cube: <cube>.cubist-cache/<name>.vdb, each keyed by the
// input's identity (path, size, modification time, frames and scale loaded) and by every
// parameter of the computation. A field is recomputed only when its key changes; a cache file
// with another key, or one that cannot be read (truncated, corrupt), is recomputed and
// replaced, never used.
#include <cubist/analysis/fields.h>
#include <cubist/analysis/flow.h>
#include <cubist/core/progress.h>
#include <cubist/volume/cube.h>

#include <string>
#include <vector>

namespace cubist::analysis {

/// What a style (or `cubist analyze`) needs.
struct AnalysisRequest {
    bool importance = false;
    bool orientation = false; ///< also gives "coherence"
    bool flow = false;
    FieldOptions fields;
    FlowOptions flowOptions;
};

/// Parses "importance,orientation,flow" (any subset; "all"). Throws ValueError.
AnalysisRequest parseFieldList(const std::string&);

struct CacheReport {
    std::vector<std::string> reused, computed; ///< field groups ("importance", ...)
    /// Groups of `computed` whose cache file could not be written (a full disk, a read-only
    /// folder): the result is in the cube, but the next run computes it again.
    std::vector<std::string> uncached;
    std::vector<std::string> notes; ///< why a cache file was not used, or not written
    bool cached(const std::string& group) const
    {
        for (const auto& g : uncached)
            if (g == group) return false;
        return true;
    }
};

/// The cache folder of a cube loaded from `inputPath`.
std::string cacheDir(const std::string& inputPath);

/// The key of one field group for this cube and request (hex string).
std::string cacheKey(const volume::Cube&, const std::string& inputPath, const std::string& group,
                     const AnalysisRequest&);

/// The request that a cache file's "cache_params" text describes (for checking freshness).
AnalysisRequest requestFromParams(const std::string& params);

/// Adds the requested fields to `cube`, loading each from the cache when its key matches and
/// computing (and caching, atomically) otherwise. `inputPath` is where the cube came from;
/// empty disables the cache. Only what is requested is computed or loaded.
CacheReport ensureFields(volume::Cube& cube, const std::string& inputPath, const AnalysisRequest&,
                         const ProgressFn& = {});

/// Summaries of the cached groups beside a cube: name, key, parameters, and whether the
/// key matches the given request (for `cubist info`).
struct CachedGroup {
    std::string group, key, params, file;
    std::vector<std::string> grids;
};
std::vector<CachedGroup> listCache(const std::string& inputPath);

} // namespace cubist::analysis
