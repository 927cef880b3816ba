// Cache placement (issue 15, item 3): a cache root (setCacheRoot, CUBIST_CACHE_DIR), the
// XDG fallback when the input's folder is not writable, folder names that never collide,
// clearing only cubist's files, and the size cap's least-recently-used eviction.
#include <cubist/analysis/cache.h>
#include <cubist/core/error.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/io.h>
#include <cubist/volume/vdb.h>

#include "color_fixtures.h"
#include "test_support.h"

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <gtest/gtest.h>
#include <optional>
#include <sys/mount.h>
#include <sys/stat.h>
#include <unistd.h>

using namespace cubist;
using namespace cubist::analysis;
namespace fs = std::filesystem;

namespace {

/// The one cache file of `group` in `dir`, GROUP-<16 hex>.vdb (the default request's variant);
/// a path that does not exist when there is none, "<several>" when there are more.
std::string fieldFile(const std::string& dir, const std::string& group)
{
    std::string found;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
        const std::string name = e.path().filename().string();
        if (name.rfind(group + "-", 0) == 0 && name.size() == group.size() + 21 && isCacheFileName(name))
            found = found.empty() ? e.path().string() : "<several>";
    }
    return found.empty() ? dir + "/" + group + "-(none).vdb" : found;
}

/// Sets (or unsets) an environment variable for one test, restoring it after.
class EnvGuard {
public:
    EnvGuard(const char* name, const char* value) : mName(name)
    {
        if (const char* old = std::getenv(name)) mOld = old;
        if (value) setenv(name, value, 1);
        else unsetenv(name);
    }
    ~EnvGuard()
    {
        if (mOld) setenv(mName.c_str(), mOld->c_str(), 1);
        else unsetenv(mName.c_str());
    }

private:
    std::string mName;
    std::optional<std::string> mOld;
};

/// Every test starts and ends with the default settings and no variable of ours set.
class CachePlacement : public ::testing::Test {
protected:
    void SetUp() override { reset(); }
    void TearDown() override { reset(); }
    static void reset()
    {
        setCacheRoot("");
        setCacheMax(0);
    }
    EnvGuard mDir{"CUBIST_CACHE_DIR", nullptr}, mMax{"CUBIST_CACHE_MAX", nullptr};
    test::TempDir mTmp;

    /// A small clip saved at `path`; `k` varies its content.
    static std::string clip(const std::string& path, int k = 0)
    {
        fs::create_directories(fs::path(path).parent_path());
        auto c = test::greyVideo(24, 16, 6, [k](double x, double y, double t) { return x >= 8 + t + k ? 0.8 : 0.2 + 0.01 * y; });
        volume::saveVdb(c, path);
        return path;
    }
    static AnalysisRequest importance()
    {
        AnalysisRequest r;
        r.importance = true;
        return r;
    }
    static CacheReport analyse(const std::string& input)
    {
        auto c = volume::loadCube(input);
        return ensureFields(c, input, importance());
    }
    static std::string hexTail(const std::string& name) { return name.substr(name.rfind('-') + 1); }
};

void setTimes(const std::string& dir, std::int64_t secondsAgo)
{
    const std::time_t t = std::time(nullptr) - secondsAgo;
    const struct timespec ts[2] = {{t, 0}, {t, 0}};
    for (const auto& e : fs::directory_iterator(dir))
        ASSERT_EQ(::utimensat(AT_FDCWD, e.path().c_str(), ts, 0), 0) << e.path();
}

} // namespace

TEST_F(CachePlacement, TheRootFromTheSetterAndFromTheEnvironment)
{
    const std::string input = clip(mTmp / "in/clip.vdb");
    setCacheRoot(mTmp / "root");
    const auto where = locateCache(input);
    EXPECT_EQ(where.root, mTmp / "root");
    EXPECT_FALSE(where.beside);
    const std::string name = fs::path(where.dir).filename().string();
    ASSERT_EQ(name.rfind("clip.vdb-", 0), 0u) << name;
    EXPECT_EQ(hexTail(name).size(), 16u) << name;
    EXPECT_EQ(hexTail(name).find_first_not_of("0123456789abcdef"), std::string::npos) << name;
    EXPECT_EQ(where.dir, mTmp / ("root/" + name));

    auto rep = analyse(input);
    EXPECT_EQ(rep.computed, std::vector<std::string>{"importance"});
    EXPECT_TRUE(rep.notes.empty()) << rep.notes.front();
    EXPECT_TRUE(fs::is_regular_file(fieldFile(where.dir, "importance")));
    EXPECT_TRUE(fs::is_regular_file(where.dir + "/CACHEDIR.TAG"));
    EXPECT_TRUE(fs::is_regular_file(mTmp / "root/CACHEDIR.TAG"));
    EXPECT_FALSE(fs::exists(input + ".cubist-cache")) << "nothing beside the input";
    EXPECT_EQ(analyse(input).reused, std::vector<std::string>{"importance"});
    // a relative root is made absolute, so that a later change of folder does not move it
    const auto cwd = fs::current_path();
    fs::current_path(mTmp.path());
    setCacheRoot("rel");
    fs::current_path(cwd);
    EXPECT_EQ(cacheRoot(), mTmp / "rel");

    // the environment, when nothing is set
    setCacheRoot("");
    EXPECT_TRUE(locateCache(input).beside);
    EnvGuard env("CUBIST_CACHE_DIR", (mTmp / "envroot").c_str());
    EXPECT_EQ(cacheRoot(), mTmp / "envroot");
    EXPECT_EQ(cacheDir(input), mTmp / ("envroot/" + name));
    rep = analyse(input);
    EXPECT_EQ(rep.computed, std::vector<std::string>{"importance"});
    EXPECT_TRUE(fs::is_regular_file(fieldFile(mTmp / ("envroot/" + name), "importance")));
    EXPECT_FALSE(fs::exists(input + ".cubist-cache"));
    // the setter wins over the environment
    setCacheRoot(mTmp / "root");
    EXPECT_EQ(analyse(input).reused, std::vector<std::string>{"importance"});
    EXPECT_EQ(cacheDir(input), mTmp / ("root/" + name));
}

TEST_F(CachePlacement, InputsOfOneNameInTwoFoldersDoNotCollide)
{
    const std::string a = clip(mTmp / "a/clip.vdb", 0), b = clip(mTmp / "b/clip.vdb", 5);
    setCacheRoot(mTmp / "root");
    ASSERT_NE(cacheDir(a), cacheDir(b));
    EXPECT_EQ(fs::path(cacheDir(a)).parent_path(), fs::path(cacheDir(b)).parent_path());
    // another spelling of one input is the same folder
    EXPECT_EQ(cacheDir(mTmp / "a/../a/./clip.vdb"), cacheDir(a));
    EXPECT_EQ(analyse(a).computed.size(), 1u);
    EXPECT_EQ(analyse(b).computed.size(), 1u);
    auto ca = volume::loadCube(a), cb = volume::loadCube(b);
    EXPECT_EQ(ensureFields(ca, a, importance()).reused, std::vector<std::string>{"importance"});
    EXPECT_EQ(ensureFields(cb, b, importance()).reused, std::vector<std::string>{"importance"});
    std::vector<float> fa, fb;
    volume::readFrame(ca, kImportanceField, 2, fa);
    volume::readFrame(cb, kImportanceField, 2, fb);
    EXPECT_NE(fa, fb) << "each input got its own field back";
    EXPECT_EQ(cacheFoldersIn(mTmp / "root").size(), 2u);
}

TEST_F(CachePlacement, AMovedRootStillHits)
{
    const std::string input = clip(mTmp / "in/clip.vdb");
    setCacheRoot(mTmp / "r1");
    ASSERT_EQ(analyse(input).computed.size(), 1u);
    fs::rename(mTmp / "r1", mTmp / "elsewhere");
    setCacheRoot(mTmp / "elsewhere");
    const auto rep = analyse(input);
    EXPECT_EQ(rep.reused, std::vector<std::string>{"importance"});
    EXPECT_TRUE(rep.computed.empty());
}

TEST_F(CachePlacement, FallsBackToTheXdgFolderWhenTheInputsFolderIsReadOnly)
{
    const std::string ro = mTmp / "ro";
    fs::create_directories(ro);
    bool mounted = false;
    if (::geteuid() == 0) {
        // root writes through any mode bits: only a read-only file system refuses it
        if (::mount("tmpfs", ro.c_str(), "tmpfs", MS_NOSUID | MS_NODEV, "size=4m") != 0)
            GTEST_SKIP() << "cannot mount a tmpfs at " << ro << " (" << std::strerror(errno)
                         << "): the read-only fallback test needs to mount one when run as root";
        mounted = true;
    }
    struct Unmount {
        std::string at;
        bool on;
        ~Unmount()
        {
            if (on) ::umount2(at.c_str(), MNT_DETACH);
            else fs::permissions(at, fs::perms::owner_all);
        }
    } unmount{ro, mounted};
    const std::string input = clip(ro + "/clip.vdb");
    if (mounted) ASSERT_EQ(::mount("tmpfs", ro.c_str(), "tmpfs", MS_REMOUNT | MS_RDONLY | MS_NOSUID | MS_NODEV, "size=4m"), 0) << std::strerror(errno);
    else fs::permissions(ro, fs::perms(0555));
    ASSERT_NE(::mkdir((ro + "/probe").c_str(), 0777), 0) << "the folder is still writable";

    EnvGuard xdg("XDG_CACHE_HOME", (mTmp / "xdg").c_str());
    EXPECT_EQ(fallbackCacheRoot(), mTmp / "xdg/cubist");
    auto rep = analyse(input);
    EXPECT_EQ(rep.computed, std::vector<std::string>{"importance"});
    EXPECT_TRUE(rep.cached("importance"));
    const auto where = locateCache(input);
    EXPECT_TRUE(where.fallback);
    EXPECT_EQ(fs::path(where.dir).parent_path(), fs::path(mTmp / "xdg/cubist"));
    EXPECT_TRUE(fs::is_regular_file(fieldFile(where.dir, "importance")));
    ASSERT_EQ(rep.notes.size(), 1u) << "one note, the first time";
    EXPECT_NE(rep.notes[0].find("not writable"), std::string::npos) << rep.notes[0];
    EXPECT_NE(rep.notes[0].find(mounted ? "Read-only file system" : "Permission denied"), std::string::npos) << rep.notes[0];
    EXPECT_NE(rep.notes[0].find(where.dir), std::string::npos) << rep.notes[0];
    // later runs hit it, and say nothing more
    rep = analyse(input);
    EXPECT_EQ(rep.reused, std::vector<std::string>{"importance"});
    EXPECT_TRUE(rep.notes.empty()) << rep.notes.front();
    // a new group in the same folder is no first time either
    auto c = volume::loadCube(input);
    AnalysisRequest flow;
    flow.flow = true;
    rep = ensureFields(c, input, flow);
    EXPECT_EQ(rep.computed, std::vector<std::string>{"flow"});
    EXPECT_TRUE(rep.notes.empty()) << rep.notes.front();
    EXPECT_TRUE(fs::is_regular_file(fieldFile(where.dir, "flow")));
}

TEST_F(CachePlacement, TheFallbackRootFollowsXdgThenHome)
{
    {
        EnvGuard xdg("XDG_CACHE_HOME", "/some/where");
        EXPECT_EQ(fallbackCacheRoot(), "/some/where/cubist");
        EXPECT_EQ(managedCacheRoot(), "/some/where/cubist");
        setCacheRoot(mTmp / "root");
        EXPECT_EQ(managedCacheRoot(), mTmp / "root");
        setCacheRoot("");
    }
    EnvGuard home("HOME", mTmp.path().c_str());
    {
        EnvGuard xdg("XDG_CACHE_HOME", nullptr);
        EXPECT_EQ(fallbackCacheRoot(), mTmp / ".cache/cubist");
    }
    EnvGuard relative("XDG_CACHE_HOME", "relative/path"); // the XDG spec: relative paths are ignored
    EXPECT_EQ(fallbackCacheRoot(), mTmp / ".cache/cubist");
}

TEST_F(CachePlacement, WritableFoldersKeepTheCacheBesideTheInput)
{
    EnvGuard xdg("XDG_CACHE_HOME", (mTmp / "xdg").c_str());
    const std::string input = clip(mTmp / "in/clip.vdb");
    const auto read = locateCache(input);
    EXPECT_TRUE(read.beside);
    EXPECT_EQ(read.dir, input + ".cubist-cache");
    const auto write = locateCache(input, CacheUse::Write);
    EXPECT_TRUE(write.beside);
    EXPECT_FALSE(fs::exists(write.dir)) << "the probe folder is not left behind";
    const auto rep = analyse(input);
    EXPECT_TRUE(rep.notes.empty());
    EXPECT_TRUE(fs::is_regular_file(fieldFile(input + ".cubist-cache", "importance")));
    EXPECT_FALSE(fs::exists(mTmp / "xdg"));
    for (const auto& e : fs::directory_iterator(input + ".cubist-cache"))
        EXPECT_EQ(e.path().filename().string().find("cubist-tmp"), std::string::npos) << "probe left: " << e.path();
}

TEST_F(CachePlacement, ClearRemovesOnlyCubistsFiles)
{
    const std::string input = clip(mTmp / "in/clip.vdb");
    auto c = volume::loadCube(input);
    AnalysisRequest r;
    r.importance = r.orientation = true;
    ensureFields(c, input, r);
    const std::string dir = cacheDir(input);
    test::spit(mTmp / "precious.vdb", "mine");
    test::spit(dir + "/notes.txt", "mine too");
    fs::create_symlink(mTmp / "precious.vdb", dir + "/flow.vdb"); // named like a cache file, but a link
    fs::create_directory(dir + "/sub");
    test::spit(dir + "/sub/importance.vdb", "not at the top: not cubist's");
    test::spit(dir + "/.importance.cubist-tmp-999999999-0.vdb", "a killed write's temporary"); // no such process
    const auto info = inspectCacheFolder(dir);
    EXPECT_TRUE(info.cubist);
    EXPECT_EQ(info.files.size(), 3u); // CACHEDIR.TAG, importance-KEY.vdb, orientation-KEY.vdb
    EXPECT_EQ(info.others.size(), 3u); // notes.txt, the link, sub
    EXPECT_EQ(info.input, fs::weakly_canonical(input).string());
    std::uint64_t sum = 0;
    for (const auto& f : info.files) sum += f.bytes;
    EXPECT_EQ(info.bytes, sum);
    EXPECT_GT(info.bytes, fs::file_size(fieldFile(dir, "importance")));

    const auto rep = clearCacheFolder(dir);
    EXPECT_EQ(rep.files, 4); // and the temporary
    EXPECT_FALSE(rep.folderRemoved);
    EXPECT_EQ(rep.kept.size(), 3u);
    EXPECT_FALSE(fs::exists(fieldFile(dir, "importance")));
    EXPECT_FALSE(fs::exists(fieldFile(dir, "orientation")));
    EXPECT_FALSE(fs::exists(dir + "/CACHEDIR.TAG"));
    EXPECT_EQ(test::slurp(dir + "/notes.txt"), "mine too");
    EXPECT_TRUE(fs::is_symlink(dir + "/flow.vdb"));
    EXPECT_EQ(test::slurp(mTmp / "precious.vdb"), "mine") << "a link's target is never touched";
    EXPECT_EQ(test::slurp(dir + "/sub/importance.vdb"), "not at the top: not cubist's");
    EXPECT_TRUE(fs::exists(input)) << "the input itself";

    // what is left is not a cubist cache: refused, nothing removed
    try {
        clearCacheFolder(dir);
        ADD_FAILURE() << "a folder without cubist's files was cleared";
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("not a cubist cache folder"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find(dir), std::string::npos) << e.what();
    }
    EXPECT_EQ(test::slurp(dir + "/notes.txt"), "mine too");
    // a link to a cache folder is not followed
    ensureFields(c, input, r);
    fs::create_directory_symlink(dir, mTmp / "link.cubist-cache");
    EXPECT_THROW(clearCacheFolder(mTmp / "link.cubist-cache"), ValueError);
    EXPECT_TRUE(fs::exists(fieldFile(dir, "importance")));
    // an emptied folder goes too
    fs::remove(dir + "/notes.txt");
    fs::remove(dir + "/flow.vdb");
    fs::remove_all(dir + "/sub");
    EXPECT_TRUE(clearCacheFolder(dir).folderRemoved);
    EXPECT_FALSE(fs::exists(dir));
}

TEST_F(CachePlacement, AKilledRunsChunkFolderIsListedWithItsBytesAndCleared)
{
    // A streamed analyze killed (-9) before its first chunk was committed leaves a chunk folder
    // holding only its dead temporary: cubist's, listed with that temporary's bytes and time,
    // and removed by clear.
    const std::string input = clip(mTmp / "in/clip.vdb");
    auto c = volume::loadCube(input);
    AnalysisRequest r;
    r.importance = true;
    ensureFields(c, input, r);
    const std::string dir = cacheDir(input);
    const std::string chunks = dir + "/orientation-0123456789abcdef.vdb.chunks-0a1b2c3d";
    fs::create_directory(chunks);
    test::spit(chunks + "/.chunk_000000.cubist-tmp-999999999-0.vdb", std::string(5000, 'x')); // no such process
    const auto info = inspectCacheFolder(dir);
    const CacheFileInfo* left = nullptr;
    for (const auto& f : info.files)
        if (f.path == chunks) left = &f;
    ASSERT_NE(left, nullptr) << "the leftover chunk folder is listed as cubist's";
    EXPECT_TRUE(left->chunkFolder);
    EXPECT_EQ(left->chunks, 0);
    EXPECT_EQ(left->bytes, 5000u);
    EXPECT_GT(left->lastUseNs, std::int64_t(1000000000) * 1000000000) << "its temporary's time, not 1970";
    const auto rep = clearCacheFolder(dir);
    EXPECT_FALSE(fs::exists(chunks)) << "cleared with the folder's other files";
    EXPECT_TRUE(rep.folderRemoved);
}

TEST_F(CachePlacement, CacheFileNames)
{
    for (const char* yes : {"importance.vdb", "orientation.vdb", "flow.vdb", "CACHEDIR.TAG", "worms-0123456789abcdef.cbs",
                            "kdtree-fedcba9876543210.cbs", "importance-0123456789abcdef.vdb",
                            ".importance.cubist-tmp-12-0.vdb", ".worms-0123456789abcdef.cubist-tmp-7-3.cbs"})
        EXPECT_TRUE(isCacheFileName(yes)) << yes;
    for (const char* no : {"clip.vdb", "importance.vdb.bak", "worms-0123.cbs", "worms-0123456789ABCDEF.cbs", "-0123456789abcdef.cbs",
                           "notes.txt", ".clip.cubist-tmp-12-0.vdb", "Importance.vdb", "flow.exr"})
        EXPECT_FALSE(isCacheFileName(no)) << no;
}

TEST_F(CachePlacement, TheCapEvictsTheLeastRecentlyUsedFolders)
{
    setCacheRoot(mTmp / "root");
    std::vector<std::string> in;
    for (const char* n : {"a", "b", "c", "d"}) in.push_back(clip(mTmp / (std::string(n) + ".vdb")));
    ASSERT_TRUE(analyse(in[0]).notes.empty());
    const std::uint64_t size = inspectCacheFolder(cacheDir(in[0])).bytes;
    ASSERT_GT(size, 1000u);
    // room for two folders, not three (the tags name inputs of one length: equal sizes)
    setCacheMax(size * 5 / 2);
    EXPECT_EQ(cacheMax(), size * 5 / 2);
    ASSERT_TRUE(analyse(in[1]).notes.empty()) << "two folders fit";
    setTimes(cacheDir(in[0]), 1000); // a written first,
    setTimes(cacheDir(in[1]), 500);  // b later,
    const auto before = inspectCacheFolder(cacheDir(in[0])).lastUseNs;
    EXPECT_EQ(analyse(in[0]).reused.size(), 1u); // then a hit on a: a is the most recent
    const auto after = inspectCacheFolder(cacheDir(in[0])).lastUseNs;
    EXPECT_GT(after, before + std::int64_t(900) * 1000000000) << "a hit records its use";
    EXPECT_GT(after, inspectCacheFolder(cacheDir(in[1])).lastUseNs);

    auto rep = analyse(in[2]);
    ASSERT_EQ(rep.notes.size(), 1u);
    EXPECT_NE(rep.notes[0].find("evicted " + cacheDir(in[1])), std::string::npos) << rep.notes[0];
    EXPECT_FALSE(fs::exists(cacheDir(in[1]))) << "b, the least recently used, went";
    EXPECT_TRUE(fs::exists(fieldFile(cacheDir(in[0]), "importance"))) << "a was used more recently";
    EXPECT_TRUE(fs::exists(fieldFile(cacheDir(in[2]), "importance")));
    std::uint64_t total = 0;
    for (const auto& f : cacheFoldersIn(mTmp / "root")) total += f.bytes;
    EXPECT_LE(total, cacheMax());
    // b was evicted, not broken: computed again
    EXPECT_EQ(analyse(in[1]).computed.size(), 1u);

    // a cap under one folder: everything else goes, never the folder just written
    setCacheMax(size / 2);
    rep = analyse(in[3]);
    EXPECT_TRUE(fs::exists(fieldFile(cacheDir(in[3]), "importance")));
    EXPECT_EQ(cacheFoldersIn(mTmp / "root").size(), 1u);
    ASSERT_FALSE(rep.notes.empty());
    EXPECT_NE(rep.notes.back().find("over its cap"), std::string::npos) << rep.notes.back();
    EXPECT_TRUE(fs::exists(mTmp / "a.vdb")) << "inputs are never touched";
}

TEST_F(CachePlacement, CachesBesideInputsAreNeverEvicted)
{
    EnvGuard xdg("XDG_CACHE_HOME", (mTmp / "xdg").c_str());
    setCacheMax(1); // one byte
    const std::string a = clip(mTmp / "a.vdb"), b = clip(mTmp / "b.vdb");
    EXPECT_TRUE(analyse(a).notes.empty());
    EXPECT_TRUE(analyse(b).notes.empty());
    EXPECT_TRUE(fs::exists(fieldFile(a + ".cubist-cache", "importance")));
    EXPECT_TRUE(fs::exists(fieldFile(b + ".cubist-cache", "importance")));
    // a cache root holding a beside-style folder: not one of its input folders, never evicted
    setCacheRoot(mTmp.path());
    EXPECT_EQ(analyse(a).computed.size(), 1u);
    EXPECT_TRUE(fs::exists(fieldFile(a + ".cubist-cache", "importance")));
    EXPECT_TRUE(fs::exists(fieldFile(b + ".cubist-cache", "importance")));
}

TEST_F(CachePlacement, CapSizes)
{
    EXPECT_EQ(parseCacheSize("20G", "--cache-max"), 20ull << 30);
    EXPECT_EQ(parseCacheSize("512M", "--cache-max"), 512ull << 20);
    for (const char* bad : {"50%", "lots", "0", "-1G", "5X"}) {
        try {
            parseCacheSize(bad, "--cache-max");
            ADD_FAILURE() << bad << " was accepted";
        } catch (const ValueError& e) {
            EXPECT_NE(std::string(e.what()).find("--cache-max"), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
        }
    }
    {
        EnvGuard env("CUBIST_CACHE_MAX", "2G");
        EXPECT_EQ(cacheMax(), 2ull << 30);
        setCacheMax(1ull << 30);
        EXPECT_EQ(cacheMax(), 1ull << 30); // the setter wins
        setCacheMax(0);
        EXPECT_EQ(cacheMax(), 2ull << 30);
    }
    EnvGuard env("CUBIST_CACHE_MAX", "50%");
    EXPECT_THROW(cacheMax(), ValueError);
}
