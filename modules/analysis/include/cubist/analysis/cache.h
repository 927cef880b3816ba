#pragma once
// Derived fields cached in the input's cache folder (see locateCache): one file per variant,
// <folder>/<group>-<16 hex>.vdb, the hex digits hashing what varies within the folder (the
// field, the method and every option, the frames and scale loaded), so that variants (DIS and
// iso-density flow, two fields' importance, a frame window and the whole) live side by side.
// Each is keyed inside by the input's identity (path, size, modification time, frames and
// scale loaded) and by every parameter of the computation, never by the folder. A field is
// recomputed only when its key changes; a cache file with another key, or one that cannot be
// read (truncated, corrupt), is recomputed and replaced, never used. The plain names of older
// caches (importance.vdb, orientation.vdb, flow.vdb) are never read: a miss, and writing the
// group's file in that folder removes its plain one (cubist cache list|clear handle them).
#include <cubist/analysis/fields.h>
#include <cubist/analysis/flow.h>
#include <cubist/core/progress.h>
#include <cubist/volume/cube.h>

#include <cstdint>
#include <optional>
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

// ---- Placement -------------------------------------------------------------------------
// An input's cache folder is, in this order:
//  1. under the cache root, when one is set (setCacheRoot, else CUBIST_CACHE_DIR):
//     ROOT/<file name>-<16 hex digits of the hash of the input's absolute, canonical path>;
//  2. beside the input, <input>.cubist-cache, when its folder is writable (decided by trying:
//     creating the folder, or a probe file in it when it exists);
//  3. otherwise under the fallback root, $XDG_CACHE_HOME/cubist (~/.cache/cubist when
//     XDG_CACHE_HOME is unset), named as in 1. The first write there adds a note saying so.
// Keys never depend on the folder: a root moved elsewhere still hits.

/// The cache root: `dir` (made absolute); "" returns to CUBIST_CACHE_DIR, else none.
void setCacheRoot(const std::string& dir);
/// setCacheRoot's folder, else CUBIST_CACHE_DIR, else "" (caches go beside their inputs).
std::string cacheRoot();
/// $XDG_CACHE_HOME/cubist (an absolute XDG_CACHE_HOME only), else $HOME/.cache/cubist; "" when
/// neither is known.
std::string fallbackCacheRoot();
/// The root that a size cap and `cubist cache list|clear` without an input act on:
/// cacheRoot(), else fallbackCacheRoot().
std::string managedCacheRoot();

/// The cap in bytes on cubist's files in the managed root's input folders: setCacheMax's
/// value (0 returns to the default), else CUBIST_CACHE_MAX (parsed by parseCacheSize), else 0
/// (none). Throws ValueError naming CUBIST_CACHE_MAX when it does not parse.
void setCacheMax(std::uint64_t bytes);
std::uint64_t cacheMax();
/// A cap's text, "20G", "512M" (parseMemorySize's forms but a percentage, which is of memory).
/// Throws ValueError naming `what`.
std::uint64_t parseCacheSize(const std::string& text, const std::string& what);

/// "<file name>-<16 hex>": the name of an input's folder under a root.
std::string cacheFolderName(const std::string& inputPath);

enum class CacheUse {
    Read,  ///< only find the folder: nothing is created (info, list, the lookup of a hit)
    Write, ///< about to write: writability is tried (a created probe folder is removed again)
};
struct CacheLocation {
    std::string dir;    ///< the input's cache folder (it may not exist yet)
    std::string root;   ///< the root holding it; "" beside the input (outside any root)
    std::string reason; ///< why there, in words ("--cache-dir or CUBIST_CACHE_DIR", ...)
    bool beside = false;
    bool fallback = false; ///< the fallback root, because the input's folder is not writable
};
CacheLocation locateCache(const std::string& inputPath, CacheUse use = CacheUse::Read);

/// The cache folder of a cube loaded from `inputPath`: locateCache(inputPath, use).dir.
std::string cacheDir(const std::string& inputPath, CacheUse use = CacheUse::Read);

/// A cache hit: records `file`'s last use as now (its access time; the modification time
/// stays the time it was written). Errors (a read-only folder) are ignored.
void touchCacheFile(const std::string& file);

/// Call after a cache file of `inputPath` was written: tags its folder (CACHEDIR.TAG, naming
/// the input), and when the folder is in the managed root and a cap is set, evicts the least
/// recently used other folders of that root until the root is under the cap (never the
/// folder just written). Caches beside inputs are outside any root and never evicted.
/// Returns notes: the first write into the fallback root, and each folder evicted.
std::vector<std::string> cacheFileWritten(const std::string& inputPath, const std::string& file);

// ---- Listing and clearing ---------------------------------------------------------------

/// Whether `name` is a file name cubist writes in a cache folder: GROUP-<16 hex>.vdb (a derived
/// field), KIND-<16 hex>.cbs (solids), CACHEDIR.TAG, the plain importance.vdb, orientation.vdb
/// and flow.vdb of older caches, or a temporary of one. (A chunked field's folder beside its
/// index, GROUP-<16 hex>.vdb.chunks-<8 hex>, is cubist's when it holds only chunk files.)
bool isCacheFileName(const std::string& name);

struct CacheFileInfo {
    std::string path;
    std::uint64_t bytes = 0;
    std::int64_t lastUseNs = 0; ///< the later of access and modification time, ns since 1970
    /// A chunked field's chunk folder (GROUP-KEY.vdb.chunks-TOKEN, beside its index):
    /// `bytes` and `lastUseNs` are its chunk files' (chunk_NNNNNN.vdb) and the temporaries
    /// that killed runs left in it, removed with it; `chunks` counts the chunk files (0: a
    /// killed run's leftover).
    int chunks = 0;
    bool chunkFolder = false;
};
struct CacheFolderInfo {
    std::string dir;
    std::string input;                 ///< from its CACHEDIR.TAG ("" when unknown)
    std::vector<CacheFileInfo> files;  ///< cubist's files (regular files only), by name
    std::vector<std::string> temporaries; ///< cubist's temporaries (of writes in progress, or killed)
    std::vector<std::string> others;   ///< anything else in it (never removed)
    std::uint64_t bytes = 0;           ///< of `files`
    std::int64_t lastUseNs = 0;        ///< the latest of `files` but the tag
    bool cubist = false;               ///< it holds cubist's files: it looks like a cubist cache
    bool link = false;                 ///< `dir` is a symbolic link (not read, never cleared)
};
/// What a folder holds, without following symbolic links (a link is one of `others`).
CacheFolderInfo inspectCacheFolder(const std::string& dir);
/// The existing cache folders of an input: under the cache root when set, beside it, and under
/// the fallback root (each once).
std::vector<CacheFolderInfo> cacheFoldersOf(const std::string& inputPath);
/// The cache folders in a root (sub-folders named NAME-<16 hex> that look like cubist caches,
/// links not followed);
/// `skipped` receives the other entries.
std::vector<CacheFolderInfo> cacheFoldersIn(const std::string& root, std::vector<std::string>* skipped = nullptr);

struct ClearReport {
    int files = 0;
    std::uint64_t bytes = 0;
    std::vector<std::string> kept; ///< what was left in the folder (not cubist's, or in use)
    bool folderRemoved = false;
};
/// Removes cubist's files from one cache folder (temporaries only of processes that are gone)
/// and the folder when that empties it. Never removes anything else, never follows a link.
/// Throws ValueError naming `dir` when it is a link or does not look like a cubist cache.
ClearReport clearCacheFolder(const std::string& dir);

/// Evicts least recently used cache folders of `root` other than `keep` until their total is
/// at most `maxBytes`. Returns a note per folder evicted (and one if `keep` alone is over).
std::vector<std::string> evictCache(const std::string& root, std::uint64_t maxBytes, const std::string& keep = "");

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

/// Streamed analysis of a long cube (issue 15, item 4). `inputPath` is a chunked .vdb
/// (volume::vdbChunkFrames > 0); the groups `r` asks for that are not cached under the whole
/// cube's key are computed window by window, `chunkFrames` frames at a time (a multiple of 8;
/// 0: the input's chunk size). Each window is loaded with the frames its margins need
/// (margins.h; its first frame rounded down to a multiple of 8), the fields are computed on
/// it, cropped to the window's own frames and written as one chunk of the group's cache file,
/// which is chunked (volume::ChunkedVdbWriter): the file name, key and grids of ensureFields
/// on the whole loaded cube, and the same values, active states and ranges (tested), so
/// each is the other's hit. DIS's flow is exact too: each window starts at the last one's
/// final frame and from its flow (FlowCarry). Memory: one window of colour and its fields,
/// whatever the length. Nothing is cached where the cache cannot be written: the report's
/// `uncached` says so (nothing is kept in memory either: the fields are too long to hold).
/// Throws ValueError when `inputPath` is not a chunked .vdb or chunkFrames is not valid.
CacheReport ensureFieldsStreamed(const std::string& inputPath, const AnalysisRequest&, int chunkFrames = 0,
                                 const ProgressFn& = {});

/// Streamed reads (issue 15, item 4): adds to `window`, frames [first, last] of the input as
/// volume::loadCube with those frames gives them, the grids of every group `r` asks for from
/// the input's cache, those frames alone, with the whole cube's stored ranges. Each group must
/// be cached under the whole input's current key (ensureFields or ensureFieldsStreamed made
/// it): otherwise ValueError naming the input and the group. Reads headers and those frames'
/// chunks only.
void loadCachedWindow(volume::Cube& window, const std::string& inputPath, const AnalysisRequest& r, int first, int last);

/// Adds the importance of the float field `field` (scalarImportance with `options`) to `cube`
/// as the grid `grid` (the pipeline's "importance.FIELD"), cached as the importance group of
/// that field and options: the file and key of `cubist analyze --fields importance --field
/// FIELD`, whose grid is stored as "importance" and renamed on loading. The report names the
/// group "importance". Throws as scalarImportance does.
CacheReport ensureImportanceOf(volume::Cube& cube, const std::string& inputPath, const std::string& field,
                               const std::string& grid, const FieldOptions& options = {}, const ProgressFn& = {});

// ---- Hits from headers (issue 15, item 2) ------------------------------------------------

/// The cube that an input's cache keys are computed from, without its voxels: a .vdb's header
/// (volume::readVdbHeader) or a video's (volume::readVideoHeader); nothing for other inputs
/// or an unreadable header. Its keys equal those of the loaded cube (the same path, size,
/// time, size in voxels, first frame, scale, fields and stored ranges) or differ (a container
/// that miscounts its frames, a float field without a stored range): a miss, then decided on
/// the loaded cube, never a stale hit.
std::optional<volume::Cube> keyCube(const std::string& inputPath);

/// Whether every group `r` asks for is cached for `inputPath` under its current key, decided
/// from headers alone (keyCube and the cache files' metadata): no voxel is read. False for an
/// empty request, an input keyCube cannot describe, or any group missing, stale or
/// unreadable: ensureFields on the loaded cube then decides (and says why). On true each file
/// is touched (its last use) and `report`, when given, lists the groups as reused.
bool cacheHits(const std::string& inputPath, const AnalysisRequest& r, CacheReport* report = nullptr);

/// The cache file of a group ("importance", "orientation", "flow") for this cube (or keyCube's)
/// and request, GROUP-<16 hex>.vdb in cacheDir(inputPath); and the grids it holds.
std::string cacheFileOf(const volume::Cube&, const std::string& inputPath, const std::string& group,
                        const AnalysisRequest&);
std::vector<std::string> cacheGridsOf(const std::string& group);

/// Whether the input's cache folder holds a derived field's file (any variant, or an older
/// plain name), or cannot be read to say; for the light `cubist info` (no OpenVDB read).
bool hasCachedFields(const std::string& inputPath);

/// Summaries of the cached fields in a cube's cache folder, each variant's file by group and
/// name: group, key, parameters (for `cubist info`).
struct CachedGroup {
    std::string group, key, params, file;
    std::vector<std::string> grids;
    bool legacy = false; ///< an older cubist's plain name (importance.vdb ...): never read
};
std::vector<CachedGroup> listCache(const std::string& inputPath);

} // namespace cubist::analysis
