// Where caches go (a root, beside the input, or the XDG fallback), what they hold, and how
// they are cleared and evicted (issue 15, item 3). See cache.h.
#include <cubist/analysis/cache.h>
#include <cubist/core/atomic_file.h>
#include <cubist/core/error.h>
#include <cubist/core/hash.h>
#include <cubist/core/memory.h>
#include <cubist/core/text.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <pwd.h>
#include <sys/stat.h>
#include <unistd.h>

namespace fs = std::filesystem;

namespace cubist::analysis {
namespace {

std::mutex gMutex;
std::string gRoot;
bool gRootSet = false;
std::uint64_t gMax = 0;
bool gMaxSet = false;
std::map<std::string, std::string> gFallbackWhy; // canonical input -> why its folder is not writable
std::atomic<unsigned> gProbe{0};

constexpr const char* kTag = "CACHEDIR.TAG";
constexpr const char* kSignature = "Signature: 8a477f597d28d172789f06886806bc55";
constexpr const char* kFolderWords = "created by cubist: the cached fields and solids of one input";
constexpr const char* kRootWords = "created by cubist: a cache root, one folder per input";

std::string hex16(std::uint64_t v)
{
    char b[17];
    std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
    return b;
}

std::string canonicalInput(const std::string& input)
{
    std::error_code ec;
    fs::path p = fs::weakly_canonical(fs::absolute(input, ec), ec);
    if (ec) p = fs::absolute(input, ec);
    p = p.lexically_normal();
    std::string s = p.string();
    while (s.size() > 1 && s.back() == '/') s.pop_back();
    return s;
}

std::string sameFolderKey(const std::string& dir)
{
    std::error_code ec;
    fs::path p = fs::weakly_canonical(fs::absolute(dir, ec), ec);
    std::string s = p.lexically_normal().string();
    while (s.size() > 1 && s.back() == '/') s.pop_back();
    return s;
}

bool sameFolder(const std::string& a, const std::string& b)
{
    return !a.empty() && !b.empty() && sameFolderKey(a) == sameFolderKey(b);
}

std::string besideDir(const std::string& inputPath)
{
    const fs::path p(inputPath);
    return (p.parent_path() / (p.filename().string() + ".cubist-cache")).string();
}

bool isDir(const std::string& p)
{
    std::error_code ec;
    return fs::is_directory(p, ec);
}

bool unwritable(int e) { return e == EACCES || e == EPERM || e == EROFS; }

/// 0 when a cache folder can be made (or written) at `dir`, else the errno of the try.
int tryWritable(const std::string& dir)
{
    if (::mkdir(dir.c_str(), 0777) == 0) {
        ::rmdir(dir.c_str()); // a probe: AtomicFile creates it again, and removes it on failure
        return 0;
    }
    const int e = errno;
    if (e != EEXIST) return e;
    struct stat st {};
    if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) return 0; // the write says why
    const std::string probe = dir + "/.probe.cubist-tmp-" + std::to_string(::getpid()) + "-p" +
                              std::to_string(gProbe++);
    const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd < 0) return errno;
    ::close(fd);
    ::unlink(probe.c_str());
    return 0;
}

std::int64_t lastUseOf(const struct stat& st)
{
    const std::int64_t a = std::int64_t(st.st_atim.tv_sec) * 1000000000 + st.st_atim.tv_nsec;
    const std::int64_t m = std::int64_t(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
    return std::max(a, m);
}

bool allOf(const std::string& s, std::size_t from, std::size_t to, bool (*ok)(char))
{
    if (from >= to || to > s.size()) return false;
    for (std::size_t i = from; i < to; ++i)
        if (!ok(s[i])) return false;
    return true;
}
bool isLowerHex(char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'); }
bool isDigit(char c) { return c >= '0' && c <= '9'; }
bool isWordChar(char c) { return (c >= 'a' && c <= 'z') || isDigit(c) || c == '_'; }

/// KIND-<16 hex> (KIND lower-case letters, digits, _: a derived field's variant, GROUP-KEY.vdb,
/// or solids, KIND-KEY.cbs), or the plain importance, orientation, flow of older caches.
bool isCacheStem(const std::string& stem)
{
    if (stem == "importance" || stem == "orientation" || stem == "flow") return true;
    const auto dash = stem.rfind('-');
    return dash != std::string::npos && dash > 0 && stem.size() - dash - 1 == 16 && stem[0] >= 'a' &&
           stem[0] <= 'z' && allOf(stem, 0, dash, isWordChar) && allOf(stem, dash + 1, stem.size(), isLowerHex);
}

bool isFinalName(const std::string& name)
{
    for (const char* ext : {".vdb", ".cbs"}) {
        const std::size_t n = std::strlen(ext);
        if (name.size() > n && name.compare(name.size() - n, n, ext) == 0)
            return isCacheStem(name.substr(0, name.size() - n));
    }
    return false;
}

/// ".STEM.cubist-tmp-PID-N[.EXT]" of a cache file, the tag or a probe: its PID, else 0.
long temporaryPid(const std::string& name)
{
    const std::string marker = ".cubist-tmp-";
    const auto at = name.find(marker);
    if (name.size() < 2 || name[0] != '.' || at == std::string::npos) return 0;
    const std::string stem = name.substr(1, at - 1);
    if (!(stem == "CACHEDIR" || stem == "probe" || isCacheStem(stem))) return 0;
    std::size_t i = at + marker.size(), j = i;
    while (j < name.size() && isDigit(name[j])) ++j;
    if (j == i || j - i > 9 || j >= name.size() || name[j] != '-') return 0;
    const std::string rest = name.substr(j + 1);
    const auto dot = rest.find('.');
    const std::string counter = rest.substr(0, dot), ext = dot == std::string::npos ? "" : rest.substr(dot);
    if (counter.empty() || !(allOf(counter, 0, counter.size(), isDigit) ||
                             (counter[0] == 'p' && allOf(counter, 1, counter.size(), isDigit))))
        return 0;
    if (!(ext.empty() || ext == ".vdb" || ext == ".cbs" || ext == ".TAG")) return 0;
    return std::stol(name.substr(i, j - i));
}

bool processGone(long pid)
{
    return pid > 0 && pid != long(::getpid()) && ::kill(pid_t(pid), 0) != 0 && errno == ESRCH;
}

/// GROUP-<16 hex>.vdb.chunks-<8 hex>: the chunk folder of a chunked field (ChunkedVdbWriter).
bool isChunkDirName(const std::string& name)
{
    const std::string marker = ".vdb.chunks-";
    const auto at = name.rfind(marker);
    return at != std::string::npos && name.size() == at + marker.size() + 8 &&
           allOf(name, at + marker.size(), name.size(), isLowerHex) && isFinalName(name.substr(0, at + 4));
}

/// chunk_<6 digits>.vdb
bool isChunkName(const std::string& name)
{
    return name.size() == 16 && name.rfind("chunk_", 0) == 0 && allOf(name, 6, 12, isDigit) &&
           name.compare(12, 4, ".vdb") == 0;
}

/// ".chunk_<6 digits>.cubist-tmp-PID-..." (AtomicFileSet's temporary of a chunk): its PID, else 0.
long chunkTemporaryPid(const std::string& name)
{
    const std::string marker = ".cubist-tmp-";
    if (name.size() < 13 + marker.size() || name[0] != '.' || !isChunkName(name.substr(1, 12) + ".vdb") ||
        name.compare(13, marker.size(), marker) != 0)
        return 0;
    std::size_t i = 13 + marker.size(), j = i;
    while (j < name.size() && isDigit(name[j])) ++j;
    if (j == i || j - i > 9 || j >= name.size() || name[j] != '-') return 0;
    return std::stol(name.substr(i, j - i));
}

/// What a chunk folder holds: 1 when only chunk files and temporaries of processes that are
/// gone (`f` then sums the files), 0 when a temporary's process still runs (a write in
/// progress), -1 when anything else is there (not cubist's, never removed).
int inspectChunkDir(const std::string& dir, CacheFileInfo& f)
{
    f = {dir, 0, 0, 0, true};
    std::error_code ec;
    int state = 1;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string path = it->path().string(), name = it->path().filename().string();
        struct stat s {};
        if (::lstat(path.c_str(), &s) != 0) continue;
        if (!S_ISREG(s.st_mode)) return -1;
        if (isChunkName(name)) {
            f.bytes += std::uint64_t(s.st_size);
            f.lastUseNs = std::max(f.lastUseNs, lastUseOf(s));
            ++f.chunks;
        } else if (const long pid = chunkTemporaryPid(name); pid > 0) {
            if (!processGone(pid)) state = 0;
            f.bytes += std::uint64_t(s.st_size); // a killed run's: its bytes and time count
            f.lastUseNs = std::max(f.lastUseNs, lastUseOf(s));
        } else {
            return -1;
        }
    }
    return ec ? -1 : state;
}

/// The first bytes of a regular file (not through a link).
std::string head(const std::string& path, std::size_t n)
{
    // O_NOATIME where allowed (the owner): reading a tag is not a use of the cache
    int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NOATIME);
    if (fd < 0 && errno == EPERM) fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
    if (fd < 0) return "";
    std::string s(n, '\0');
    const ssize_t got = ::read(fd, s.data(), n);
    ::close(fd);
    s.resize(got > 0 ? std::size_t(got) : 0);
    return s;
}

bool isTag(const std::string& path, const char* words)
{
    const std::string h = head(path, 4096);
    return h.rfind(kSignature, 0) == 0 && h.find(words) != std::string::npos;
}

std::string tagInput(const std::string& tagPath)
{
    const std::string h = head(tagPath, 8192);
    const std::string key = "\ninput: ";
    const auto at = h.find(key);
    if (at == std::string::npos) return "";
    const auto end = h.find('\n', at + key.size());
    return h.substr(at + key.size(), end == std::string::npos ? std::string::npos : end - at - key.size());
}

/// Writes a tag into `dir` unless one is there. Returns whether this call wrote it.
bool writeTag(const std::string& dir, const std::string& text)
{
    std::error_code ec;
    const std::string path = dir + "/" + kTag;
    if (fs::exists(fs::symlink_status(path, ec))) return false;
    try {
        AtomicFile f(path);
        f.writeBytes(text.data(), text.size());
        f.commit();
        return true;
    } catch (const Error&) {
        return false; // a full disk: the cache file itself is there, the tag is a convenience
    }
}

std::string folderTag(const std::string& input)
{
    return std::string(kSignature) + "\n# This file is a cache directory tag " + kFolderWords +
           " (cubist cache list|clear).\n# For information about cache directory tags see https://bford.info/cachedir/\ninput: " +
           input + "\n";
}

std::string rootTag()
{
    return std::string(kSignature) + "\n# This file is a cache directory tag " + kRootWords +
           " (cubist cache list|clear).\n# For information about cache directory tags see https://bford.info/cachedir/\n";
}

std::string when(std::int64_t ns)
{
    const std::time_t t = std::time_t(ns / 1000000000);
    std::tm tm {};
    localtime_r(&t, &tm);
    char b[32];
    std::strftime(b, sizeof b, "%Y-%m-%d %H:%M:%S", &tm);
    return b;
}

/// Removes cubist's files of an inspected folder (the tag last) and the folder if emptied.
ClearReport clearInspected(const CacheFolderInfo& info)
{
    ClearReport r;
    std::vector<CacheFileInfo> files = info.files;
    // the tag last: a folder interrupted half-way still says what it is
    std::stable_partition(files.begin(), files.end(),
                          [](const CacheFileInfo& f) { return fs::path(f.path).filename() != kTag; });
    for (const auto& f : files) {
        if (f.chunkFolder) { // a chunk folder: its chunk files and dead temporaries, then itself
            CacheFileInfo now;
            if (inspectChunkDir(f.path, now) != 1) {
                r.kept.push_back(f.path + " (changed since it was listed)");
                continue;
            }
            std::error_code ec;
            for (fs::directory_iterator it(f.path, ec), end; !ec && it != end; it.increment(ec)) {
                struct stat st {};
                const std::string p = it->path().string();
                if (::lstat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::unlink(p.c_str()) == 0) {
                    ++r.files;
                    r.bytes += std::uint64_t(st.st_size);
                }
            }
            if (::rmdir(f.path.c_str()) != 0) r.kept.push_back(f.path + " (" + std::strerror(errno) + ")");
            continue;
        }
        struct stat st {};
        if (::lstat(f.path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) continue; // gone, or replaced by a link
        if (::unlink(f.path.c_str()) == 0) {
            ++r.files;
            r.bytes += std::uint64_t(st.st_size);
        } else {
            r.kept.push_back(f.path + " (" + std::strerror(errno) + ")");
        }
    }
    for (const auto& t : info.temporaries) {
        struct stat st {};
        if (::lstat(t.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) continue;
        if (processGone(temporaryPid(fs::path(t).filename().string())) && ::unlink(t.c_str()) == 0) {
            ++r.files;
            r.bytes += std::uint64_t(st.st_size);
        } else {
            r.kept.push_back(t + " (a write in progress)");
        }
    }
    for (const auto& o : info.others) r.kept.push_back(o + " (not written by cubist)");
    r.folderRemoved = ::rmdir(info.dir.c_str()) == 0; // only when empty
    return r;
}

} // namespace

// ---- Settings ---------------------------------------------------------------------------

void setCacheRoot(const std::string& dir)
{
    std::lock_guard<std::mutex> lock(gMutex);
    gRootSet = !dir.empty();
    std::error_code ec;
    gRoot = dir.empty() ? "" : fs::absolute(dir, ec).lexically_normal().string();
    while (gRoot.size() > 1 && gRoot.back() == '/') gRoot.pop_back();
}

std::string cacheRoot()
{
    {
        std::lock_guard<std::mutex> lock(gMutex);
        if (gRootSet) return gRoot;
    }
    const char* env = std::getenv("CUBIST_CACHE_DIR");
    if (!env || !*env) return "";
    std::error_code ec;
    std::string s = fs::absolute(env, ec).lexically_normal().string();
    while (s.size() > 1 && s.back() == '/') s.pop_back();
    return s;
}

std::string fallbackCacheRoot()
{
    const char* xdg = std::getenv("XDG_CACHE_HOME");
    if (xdg && xdg[0] == '/') return (fs::path(xdg) / "cubist").lexically_normal().string();
    const char* home = std::getenv("HOME");
    std::string h = home && *home ? home : "";
    if (h.empty())
        if (const passwd* pw = ::getpwuid(::getuid()); pw && pw->pw_dir) h = pw->pw_dir;
    if (h.empty()) return "";
    return (fs::path(h) / ".cache" / "cubist").lexically_normal().string();
}

std::string managedCacheRoot()
{
    const std::string r = cacheRoot();
    return r.empty() ? fallbackCacheRoot() : r;
}

std::uint64_t parseCacheSize(const std::string& text, const std::string& what)
{
    if (!text.empty() && text.back() == '%')
        throw ValueError(what + " " + printable(text) + ": a percentage is of memory, not of a disk (expected a size such as 20G or 512M)");
    return parseMemorySize(text, what);
}

void setCacheMax(std::uint64_t bytes)
{
    std::lock_guard<std::mutex> lock(gMutex);
    gMax = bytes;
    gMaxSet = bytes > 0;
}

std::uint64_t cacheMax()
{
    {
        std::lock_guard<std::mutex> lock(gMutex);
        if (gMaxSet) return gMax;
    }
    const char* env = std::getenv("CUBIST_CACHE_MAX");
    if (!env || !*env) return 0;
    return parseCacheSize(env, "CUBIST_CACHE_MAX");
}

// ---- Placement --------------------------------------------------------------------------

std::string cacheFolderName(const std::string& inputPath)
{
    const std::string canon = canonicalInput(inputPath);
    std::string name = fs::path(canon).filename().string();
    if (name.empty() || name == "." || name == "..") name = "input";
    for (char& c : name)
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '_';
    if (name.size() > 100) { // room for the hash within NAME_MAX; no UTF-8 sequence cut
        std::size_t n = 100;
        while (n > 0 && (static_cast<unsigned char>(name[n]) & 0xC0) == 0x80) --n;
        name.resize(n);
    }
    return name + "-" + hex16(fnv1a64(canon));
}

CacheLocation locateCache(const std::string& inputPath, CacheUse use)
{
    CacheLocation L;
    const std::string root = cacheRoot();
    if (!root.empty()) {
        L.root = root;
        L.dir = root + "/" + cacheFolderName(inputPath);
        L.reason = "the cache root (--cache-dir or CUBIST_CACHE_DIR)";
        return L;
    }
    const std::string beside = besideDir(inputPath);
    const std::string fb = fallbackCacheRoot();
    auto atBeside = [&] {
        L.dir = beside;
        L.beside = true;
        L.reason = "beside the input";
        return L;
    };
    if (fb.empty()) return atBeside();
    const std::string fbDir = fb + "/" + cacheFolderName(inputPath);
    auto atFallback = [&](const std::string& why) {
        L.dir = fbDir;
        L.root = fb;
        L.fallback = true;
        L.reason = why + ": the fallback root ($XDG_CACHE_HOME/cubist, else ~/.cache/cubist)";
        return L;
    };
    const fs::path parent = fs::path(beside).parent_path();
    const std::string where = isDir(beside) ? beside : parent.empty() ? "." : parent.string();
    if (use == CacheUse::Read) {
        if (!isDir(fbDir)) return atBeside();
        if (isDir(beside) && !unwritable(tryWritable(beside))) return atBeside();
        return atFallback(where + " is not writable");
    }
    const int e = tryWritable(beside);
    if (!unwritable(e)) return atBeside();
    const std::string why = where + " is not writable (" + std::strerror(e) + ")";
    {
        std::lock_guard<std::mutex> lock(gMutex);
        gFallbackWhy[canonicalInput(inputPath)] = why;
    }
    return atFallback(why);
}

std::string cacheDir(const std::string& inputPath, CacheUse use) { return locateCache(inputPath, use).dir; }

void touchCacheFile(const std::string& file)
{
    const struct timespec times[2] = {{0, UTIME_NOW}, {0, UTIME_OMIT}}; // last use now; written stays
    ::utimensat(AT_FDCWD, file.c_str(), times, AT_SYMLINK_NOFOLLOW);
}

std::vector<std::string> cacheFileWritten(const std::string& inputPath, const std::string& file)
{
    std::vector<std::string> notes;
    const std::string dir = fs::path(file).parent_path().string();
    const std::string canon = canonicalInput(inputPath);
    const bool first = writeTag(dir, folderTag(canon));
    const std::string root = fs::path(dir).parent_path().string();
    const std::string managed = managedCacheRoot();
    if (!sameFolder(root, managed)) return notes; // beside the input: outside any root
    writeTag(managed, rootTag());
    if (first && cacheRoot().empty()) {
        std::string why;
        {
            std::lock_guard<std::mutex> lock(gMutex);
            const auto it = gFallbackWhy.find(canon);
            why = it == gFallbackWhy.end() ? "the input's folder is not writable" : it->second;
        }
        notes.push_back(why + "; caching in " + dir + " (set --cache-dir or CUBIST_CACHE_DIR to choose the folder)");
    }
    std::uint64_t cap = 0;
    try {
        cap = cacheMax();
    } catch (const Error& e) { // the CLI checks it first; a library caller learns it here
        notes.push_back(std::string(e.what()) + "; no cap applied");
    }
    if (cap > 0) {
        const auto evicted = evictCache(managed, cap, dir);
        notes.insert(notes.end(), evicted.begin(), evicted.end());
    }
    return notes;
}

// ---- Listing, clearing, eviction --------------------------------------------------------

bool isCacheFileName(const std::string& name)
{
    return name == kTag || isFinalName(name) || temporaryPid(name) > 0;
}

bool hasCachedFields(const std::string& inputPath)
{
    const std::string dir = cacheDir(inputPath);
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) return false;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string name = it->path().filename().string();
        if (name.size() < 4 || name.compare(name.size() - 4, 4, ".vdb") != 0 || !isFinalName(name)) continue;
        for (const char* group : {"importance", "orientation", "flow"}) {
            const std::string g = group;
            if (name == g + ".vdb" || (name.rfind(g + "-", 0) == 0 && name.size() == g.size() + 21)) return true;
        }
    }
    return bool(ec);
}

CacheFolderInfo inspectCacheFolder(const std::string& dir)
{
    CacheFolderInfo info;
    info.dir = dir;
    std::error_code ec;
    const auto st = fs::symlink_status(dir, ec);
    if (fs::is_symlink(st)) {
        info.link = true;
        return info;
    }
    if (!fs::is_directory(st)) return info;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string path = it->path().string(), name = it->path().filename().string();
        struct stat s {};
        if (::lstat(path.c_str(), &s) != 0) continue;
        const bool regular = S_ISREG(s.st_mode);
        if (regular && (isFinalName(name) || (name == kTag && isTag(path, kFolderWords)))) {
            info.files.push_back({path, std::uint64_t(s.st_size), lastUseOf(s)});
            info.bytes += std::uint64_t(s.st_size);
            if (name == kTag) info.input = tagInput(path);
            else info.lastUseNs = std::max(info.lastUseNs, lastUseOf(s)); // the tag's reads are no use
            info.cubist = true;
        } else if (regular && temporaryPid(name) > 0) {
            info.temporaries.push_back(path);
        } else if (S_ISDIR(s.st_mode) && isChunkDirName(name)) {
            CacheFileInfo f;
            const int state = inspectChunkDir(path, f);
            if (state == 1) {
                info.files.push_back(f);
                info.bytes += f.bytes;
                info.lastUseNs = std::max(info.lastUseNs, f.lastUseNs);
                info.cubist = true;
            } else if (state == 0) {
                info.temporaries.push_back(path); // kept: a write in progress
            } else {
                info.others.push_back(path);
            }
        } else {
            info.others.push_back(path);
        }
    }
    auto byName = [](const CacheFileInfo& a, const CacheFileInfo& b) { return a.path < b.path; };
    std::sort(info.files.begin(), info.files.end(), byName);
    std::sort(info.temporaries.begin(), info.temporaries.end());
    std::sort(info.others.begin(), info.others.end());
    return info;
}

std::vector<CacheFolderInfo> cacheFoldersOf(const std::string& inputPath)
{
    std::vector<std::string> dirs;
    const std::string name = cacheFolderName(inputPath);
    if (const std::string r = cacheRoot(); !r.empty()) dirs.push_back(r + "/" + name);
    dirs.push_back(besideDir(inputPath));
    if (const std::string f = fallbackCacheRoot(); !f.empty()) dirs.push_back(f + "/" + name);
    std::vector<CacheFolderInfo> out;
    for (std::size_t i = 0; i < dirs.size(); ++i) {
        std::error_code ec;
        const auto st = fs::symlink_status(dirs[i], ec);
        if (!fs::is_directory(st) && !fs::is_symlink(st)) continue;
        bool seen = false;
        for (std::size_t j = 0; j < i; ++j) seen = seen || sameFolder(dirs[i], dirs[j]);
        if (!seen) out.push_back(inspectCacheFolder(dirs[i]));
    }
    return out;
}

std::vector<CacheFolderInfo> cacheFoldersIn(const std::string& root, std::vector<std::string>* skipped)
{
    std::vector<CacheFolderInfo> out;
    std::error_code ec;
    for (fs::directory_iterator it(root, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string path = it->path().string(), name = it->path().filename().string();
        const auto st = fs::symlink_status(path, ec);
        const auto dash = name.rfind('-');
        const bool named = dash != std::string::npos && dash > 0 && name.size() - dash - 1 == 16 &&
                           allOf(name, dash + 1, name.size(), isLowerHex); // NAME-<16 hex>, as cubist names them
        if (fs::is_directory(st) && !named) {
            if (skipped) skipped->push_back(path + " (not named as cubist names an input's folder)");
        } else if (fs::is_directory(st)) {
            CacheFolderInfo info = inspectCacheFolder(path);
            if (info.cubist) out.push_back(std::move(info));
            else if (skipped) skipped->push_back(path + " (not a cubist cache folder)");
        } else if (fs::is_regular_file(st) && name == kTag && isTag(path, kRootWords)) {
            // the root's own tag
        } else if (skipped) {
            skipped->push_back(path + (fs::is_symlink(st) ? " (a symbolic link, not followed)" : " (not written by cubist)"));
        }
    }
    std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.dir < b.dir; });
    return out;
}

ClearReport clearCacheFolder(const std::string& dir)
{
    const CacheFolderInfo info = inspectCacheFolder(dir);
    if (info.link)
        throw ValueError(printable(dir) + ": a symbolic link, not followed (expected a cubist cache folder); nothing removed");
    std::error_code ec;
    if (!fs::is_directory(fs::symlink_status(dir, ec)))
        throw ValueError(printable(dir) + ": not a folder (expected a cubist cache folder)");
    if (!info.cubist)
        throw ValueError(printable(dir) + ": not a cubist cache folder (it holds none of the files cubist writes: " +
                         kTag + ", GROUP-KEY.vdb, KIND-KEY.cbs, importance.vdb, orientation.vdb, flow.vdb); nothing removed");
    return clearInspected(info);
}

std::vector<std::string> evictCache(const std::string& root, std::uint64_t maxBytes, const std::string& keep)
{
    std::vector<std::string> notes;
    auto folders = cacheFoldersIn(root);
    std::uint64_t total = 0;
    for (const auto& f : folders) total += f.bytes;
    if (total <= maxBytes) return notes;
    std::stable_sort(folders.begin(), folders.end(),
                     [](const auto& a, const auto& b) { return a.lastUseNs < b.lastUseNs; });
    const std::string cap = formatBytes(double(maxBytes));
    for (const auto& f : folders) {
        if (total <= maxBytes) break;
        if (!keep.empty() && sameFolder(f.dir, keep)) continue;
        const ClearReport r = clearInspected(f);
        total -= std::min(total, r.bytes);
        notes.push_back("evicted " + f.dir + " (" + formatBytes(double(r.bytes)) + ", last used " + when(f.lastUseNs) +
                        ") to keep " + root + " under its cap of " + cap);
    }
    if (total > maxBytes)
        notes.push_back(root + " holds " + formatBytes(double(total)) + ", over its cap of " + cap +
                        ": the folder just written (" + keep + ") is kept");
    return notes;
}

} // namespace cubist::analysis
