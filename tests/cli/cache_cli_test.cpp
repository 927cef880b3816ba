// Cache placement through the command line (issue 15, item 3): --cache-dir and
// CUBIST_CACHE_DIR, the XDG fallback beside a read-only input, `cubist cache list|clear`, and
// --cache-max's least-recently-used eviction.
#include "test_support.h"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fcntl.h>
#include <filesystem>
#include <gtest/gtest.h>
#include <optional>
#include <sys/mount.h>
#include <sys/stat.h>
#include <unistd.h>

using namespace cubist;
using test::runCubist;
namespace fs = std::filesystem;

namespace {
const std::string kSquare = test::sourcePath("data-samples/moving_square");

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

/// The one folder under `root` whose name starts with `name` + "-" (16 hex digits follow).
std::string folderOf(const std::string& root, const std::string& name)
{
    std::string found;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(root, ec)) {
        const std::string n = e.path().filename().string();
        if (e.is_directory() && n.rfind(name + "-", 0) == 0 && n.size() == name.size() + 17) {
            EXPECT_TRUE(found.empty()) << "two folders for " << name << " in " << root;
            found = e.path().string();
        }
    }
    return found;
}

/// The one cache file of a derived field's `group` in `dir`, GROUP-<16 hex>.vdb (the file of one
/// variant: the default field and parameters); a path that does not exist when there is none.
std::string fieldFile(const std::string& dir, const std::string& group)
{
    std::string found;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
        const std::string n = e.path().filename().string();
        if (n.rfind(group + "-", 0) == 0 && n.size() == group.size() + 21 && e.path().extension() == ".vdb" &&
            n.find_first_not_of("0123456789abcdef", group.size() + 1) == group.size() + 17) {
            EXPECT_TRUE(found.empty()) << "two " << group << " files in " << dir;
            found = e.path().string();
        }
    }
    return found.empty() ? dir + "/" + group + "-(none).vdb" : found;
}

std::uint64_t cubistBytes(const std::string& dir)
{
    std::uint64_t n = 0;
    for (const auto& e : fs::directory_iterator(dir))
        if (e.is_regular_file() && e.path().filename().string()[0] != '.') n += e.file_size();
    return n;
}

void setTimes(const std::string& dir, std::int64_t secondsAgo)
{
    const std::time_t t = std::time(nullptr) - secondsAgo;
    const struct timespec ts[2] = {{t, 0}, {t, 0}};
    for (const auto& e : fs::directory_iterator(dir))
        ASSERT_EQ(::utimensat(AT_FDCWD, e.path().c_str(), ts, 0), 0) << e.path();
}

/// "1.2 MiB" as cubist prints sizes (formatBytes).
std::string sizeText(std::uint64_t b)
{
    char buf[64];
    if (b >= (1ull << 20)) std::snprintf(buf, sizeof buf, "%.1f MiB", double(b) / double(1ull << 20));
    else if (b >= 1024) std::snprintf(buf, sizeof buf, "%.1f KiB", double(b) / 1024);
    else std::snprintf(buf, sizeof buf, "%.0f B", double(b));
    return buf;
}

class CacheCli : public ::testing::Test {
protected:
    void SetUp() override
    {
        ASSERT_EQ(runCubist({"ingest", kSquare, "-o", d / "sq.vdb"}).status, 0);
    }
    test::TempDir d;
    // none of ours from the environment that runs the suite
    EnvGuard mDir{"CUBIST_CACHE_DIR", nullptr}, mMax{"CUBIST_CACHE_MAX", nullptr};
    EnvGuard mXdg{"XDG_CACHE_HOME", nullptr};
};
} // namespace

TEST_F(CacheCli, CacheDirPlacesEveryCacheUnderTheRoot)
{
    const std::string root = d / "root";
    auto r = runCubist({"--cache-dir", root, "analyze", d / "sq.vdb", "--fields", "importance"});
    ASSERT_EQ(r.status, 0) << r.err;
    const std::string dir = folderOf(root, "sq.vdb");
    ASSERT_FALSE(dir.empty()) << test::listFiles(root).size();
    EXPECT_NE(r.out.find("importance: computed, cached in " + dir), std::string::npos) << r.out;
    EXPECT_TRUE(fs::is_regular_file(fieldFile(dir, "importance")));
    EXPECT_FALSE(fs::exists(d / "sq.vdb.cubist-cache")) << "nothing beside the input";
    EXPECT_TRUE(r.err.empty()) << r.err;
    // the option after the subcommand too; a hit
    r = runCubist({"analyze", d / "sq.vdb", "--fields", "importance", "--cache-dir", root});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("importance: reused from " + dir), std::string::npos) << r.out;
    // render's solids go there too, and info reads them there
    r = runCubist({"--cache-dir", root, "render", "--style", "voronoi", d / "sq.vdb", "-o", d / "v", "--frames", "3:3"});
    ASSERT_EQ(r.status, 0) << r.err;
    bool worms = false;
    for (const auto& f : test::listFiles(dir)) worms = worms || fs::path(f).filename().string().rfind("worms-", 0) == 0;
    EXPECT_TRUE(worms) << "no worms-KEY.cbs in " << dir;
    EXPECT_FALSE(fs::exists(d / "sq.vdb.cubist-cache"));
    r = runCubist({"--cache-dir", root, "info", d / "sq.vdb"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("derived (cached in " + dir + ")"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("solids (cached in " + dir + ")"), std::string::npos) << r.out;
    // -o may not overwrite a cache file there either
    test::expectErrorLine(runCubist({"--cache-dir", root, "analyze", d / "sq.vdb", "--fields", "importance", "-o", fieldFile(dir, "importance")}),
                          {"would overwrite the input"});
}

TEST_F(CacheCli, TheEnvironmentVariableSetsTheRoot)
{
    const std::string root = d / "envroot";
    EnvGuard env("CUBIST_CACHE_DIR", root.c_str());
    auto r = runCubist({"analyze", d / "sq.vdb", "--fields", "flow"});
    ASSERT_EQ(r.status, 0) << r.err;
    const std::string dir = folderOf(root, "sq.vdb");
    ASSERT_FALSE(dir.empty());
    EXPECT_TRUE(fs::is_regular_file(fieldFile(dir, "flow")));
    EXPECT_FALSE(fs::exists(d / "sq.vdb.cubist-cache"));
    // --cache-dir wins over it
    r = runCubist({"--cache-dir", d / "other", "analyze", d / "sq.vdb", "--fields", "flow"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("flow: computed"), std::string::npos) << r.out;
    EXPECT_FALSE(folderOf(d / "other", "sq.vdb").empty());
}

TEST_F(CacheCli, TwoInputsOfOneNameKeepTheirOwnCaches)
{
    fs::create_directories(d / "a");
    fs::create_directories(d / "b");
    ASSERT_EQ(runCubist({"ingest", kSquare, "-o", d / "a/clip.vdb"}).status, 0);
    ASSERT_EQ(runCubist({"ingest", kSquare, "--frames", "0:9", "-o", d / "b/clip.vdb"}).status, 0);
    const std::string root = d / "root";
    for (const char* f : {"a/clip.vdb", "b/clip.vdb"}) {
        const auto r = runCubist({"--cache-dir", root, "analyze", d / f, "--fields", "importance"});
        ASSERT_EQ(r.status, 0) << r.err;
        EXPECT_NE(r.out.find("computed"), std::string::npos) << f << ": " << r.out;
    }
    std::vector<std::string> dirs;
    for (const auto& e : fs::directory_iterator(root))
        if (e.is_directory()) dirs.push_back(e.path().filename().string());
    ASSERT_EQ(dirs.size(), 2u);
    EXPECT_NE(dirs[0], dirs[1]);
    for (const auto& n : dirs) EXPECT_EQ(n.rfind("clip.vdb-", 0), 0u) << n;
    for (const char* f : {"a/clip.vdb", "b/clip.vdb"}) {
        const auto r = runCubist({"--cache-dir", root, "analyze", d / f, "--fields", "importance"});
        EXPECT_NE(r.out.find("reused"), std::string::npos) << f << ": " << r.out;
        EXPECT_TRUE(r.err.empty()) << f << ": " << r.err;
    }
}

TEST_F(CacheCli, AReadOnlyFolderFallsBackToTheXdgCache)
{
    const std::string ro = d / "ro";
    fs::create_directories(ro);
    bool mounted = false;
    if (::geteuid() == 0) {
        // root passes every mode bit: only a read-only file system refuses it
        if (::mount("tmpfs", ro.c_str(), "tmpfs", MS_NOSUID | MS_NODEV, "size=2m") != 0)
            GTEST_SKIP() << "cannot mount a tmpfs at " << ro << " (" << std::strerror(errno)
                         << "): run as root, the fallback test mounts a read-only one";
        mounted = true;
    }
    struct Undo {
        std::string at;
        bool mounted;
        ~Undo()
        {
            if (mounted) ::umount2(at.c_str(), MNT_DETACH);
            else fs::permissions(at, fs::perms::owner_all);
        }
    } undo{ro, mounted};
    ASSERT_EQ(runCubist({"ingest", kSquare, "-o", ro + "/sq.vdb"}).status, 0);
    if (mounted)
        ASSERT_EQ(::mount("tmpfs", ro.c_str(), "tmpfs", MS_REMOUNT | MS_RDONLY | MS_NOSUID | MS_NODEV, "size=2m"), 0) << std::strerror(errno);
    else
        fs::permissions(ro, fs::perms(0555));
    EnvGuard xdg("XDG_CACHE_HOME", (d / "xdg").c_str());

    auto r = runCubist({"analyze", ro + "/sq.vdb", "--fields", "importance"});
    ASSERT_EQ(r.status, 0) << r.err;
    const std::string dir = folderOf(d / "xdg/cubist", "sq.vdb");
    ASSERT_FALSE(dir.empty()) << r.out << r.err;
    EXPECT_NE(r.out.find("importance: computed, cached in " + dir), std::string::npos) << r.out;
    EXPECT_TRUE(fs::is_regular_file(fieldFile(dir, "importance")));
    // a note on stderr, the first time: why, and where
    EXPECT_EQ(r.err.rfind("cubist: note: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find("not writable"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(mounted ? "Read-only file system" : "Permission denied"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(dir), std::string::npos) << r.err;
    // later: a hit, in silence; render's solids land there too
    r = runCubist({"analyze", ro + "/sq.vdb", "--fields", "importance"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("importance: reused from " + dir), std::string::npos) << r.out;
    EXPECT_TRUE(r.err.empty()) << r.err;
    r = runCubist({"render", "--style", "tiles", ro + "/sq.vdb", "-o", d / "t", "--frames", "0:0"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(r.err.find("not cached"), std::string::npos) << r.err;
    bool kd = false;
    for (const auto& f : test::listFiles(dir)) kd = kd || fs::path(f).filename().string().rfind("kdtree-", 0) == 0;
    EXPECT_TRUE(kd) << "no kdtree-KEY.cbs in " << dir;
    // `cache list INPUT` finds it
    r = runCubist({"cache", "list", ro + "/sq.vdb"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find(dir), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("not writable"), std::string::npos) << r.out;
}

TEST_F(CacheCli, ListShowsEachFileWithItsSizeAndTheTotal)
{
    const std::string root = d / "root";
    ASSERT_EQ(runCubist({"--cache-dir", root, "analyze", d / "sq.vdb", "--fields", "importance,flow"}).status, 0);
    const std::string dir = folderOf(root, "sq.vdb");
    ASSERT_FALSE(dir.empty());
    for (const std::vector<std::string>& args : {std::vector<std::string>{"--cache-dir", root, "cache", "list", d / "sq.vdb"},
                                                 std::vector<std::string>{"--cache-dir", root, "cache", "list"}}) {
        const auto r = runCubist(args);
        ASSERT_EQ(r.status, 0) << r.err;
        EXPECT_TRUE(r.err.empty()) << r.err;
        EXPECT_NE(r.out.find(dir), std::string::npos) << r.out;
        for (const char* g : {"importance", "flow"}) {
            const std::string f = fs::path(fieldFile(dir, g)).filename().string();
            const auto at = r.out.find(f + " ");
            ASSERT_NE(at, std::string::npos) << f << " not listed:\n" << r.out;
            const std::string line = r.out.substr(at, r.out.find('\n', at) - at);
            EXPECT_NE(line.find(sizeText(fs::file_size(dir + "/" + f))), std::string::npos) << line;
            EXPECT_NE(line.find("last use 20"), std::string::npos) << line;
        }
        EXPECT_NE(r.out.find("total " + sizeText(cubistBytes(dir))), std::string::npos) << r.out;
    }
    // the root listing names each folder's input
    const auto r = runCubist({"--cache-dir", root, "cache", "list"});
    EXPECT_NE(r.out.find("(input " + fs::weakly_canonical(d / "sq.vdb").string() + ")"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("in 1 folder"), std::string::npos) << r.out;
    // nothing cached: said so, not an error
    const auto none = runCubist({"--cache-dir", d / "empty", "cache", "list", d / "sq.vdb"});
    EXPECT_EQ(none.status, 0) << none.err;
    EXPECT_NE(none.out.find("no cache of"), std::string::npos) << none.out;
}

// The light executable parses `cache` twice: first in a probe that decides whether it runs the
// command itself. The probe once dropped the callbacks that own the strings its options write, and
// parsing then wrote INPUT into freed memory (CI's intermittent segfault of `cache clear`). A
// short relative INPUT fits in the string itself, so AddressSanitizer sees that write (a long one
// is written by libstdc++, which it does not instrument).
TEST_F(CacheCli, ShortRelativeInputsAreParsedIntoLiveStrings)
{
    ASSERT_EQ(runCubist({"analyze", d / "sq.vdb", "--fields", "importance"}).status, 0);
    const std::string file = fieldFile(d / "sq.vdb.cubist-cache", "importance"), name = fs::path(file).filename().string();
    ASSERT_TRUE(fs::is_regular_file(file));
    const fs::path was = fs::current_path();
    fs::current_path(d.path());
    const auto list = runCubist({"cache", "list", "sq.vdb"});
    const auto clear = runCubist({"cache", "clear", "sq.vdb"});
    const auto again = runCubist({"cache", "list", "sq.vdb"});
    fs::current_path(was);
    ASSERT_EQ(list.status, 0) << list.err;
    EXPECT_NE(list.out.find(name), std::string::npos) << list.out;
    ASSERT_EQ(clear.status, 0) << clear.err;
    EXPECT_NE(clear.out.find("removed 2 files"), std::string::npos) << clear.out; // importance, the tag
    EXPECT_FALSE(fs::exists(file));
    ASSERT_EQ(again.status, 0) << again.err;
    EXPECT_EQ(again.out.find(name), std::string::npos) << again.out;
}

TEST_F(CacheCli, ClearRemovesOnlyCubistsFilesAndRefusesOtherFolders)
{
    // beside the input (the default), with a file of the user's and a link out of the folder
    ASSERT_EQ(runCubist({"analyze", d / "sq.vdb", "--fields", "importance,orientation"}).status, 0);
    const std::string dir = d / "sq.vdb.cubist-cache";
    const std::string importance = fieldFile(dir, "importance"), orientation = fieldFile(dir, "orientation");
    ASSERT_TRUE(fs::is_regular_file(importance));
    ASSERT_TRUE(fs::is_regular_file(orientation));
    test::spit(d / "precious.vdb", "keep me");
    test::spit(dir + "/my-notes.txt", "mine");
    fs::create_symlink(d / "precious.vdb", dir + "/flow.vdb");
    auto r = runCubist({"cache", "clear", d / "sq.vdb"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("removed 3 files"), std::string::npos) << r.out; // importance, orientation, the tag
    EXPECT_NE(r.err.find("kept"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(importance));
    EXPECT_FALSE(fs::exists(orientation));
    EXPECT_EQ(test::slurp(dir + "/my-notes.txt"), "mine");
    EXPECT_TRUE(fs::is_symlink(dir + "/flow.vdb"));
    EXPECT_EQ(test::slurp(d / "precious.vdb"), "keep me");
    EXPECT_TRUE(fs::is_regular_file(d / "sq.vdb"));
    // what is left holds none of cubist's files: refused, nothing removed
    r = runCubist({"cache", "clear", d / "sq.vdb"});
    test::expectErrorLine(r, {dir, "not a cubist cache folder", "nothing removed"});
    EXPECT_EQ(test::slurp(dir + "/my-notes.txt"), "mine");

    // a root that is somebody's folder: refused, nothing removed
    fs::create_directories(d / "mine/sub");
    test::spit(d / "mine/importance.vdb", "a file of the user's, named like a cache file");
    test::spit(d / "mine/sub/flow.vdb", "and another");
    r = runCubist({"--cache-dir", d / "mine", "cache", "clear"});
    test::expectErrorLine(r, {d / "mine", "not a cubist cache root", "nothing removed"});
    EXPECT_EQ(test::listFiles(d / "mine").size(), 2u);

    // a real root: its input folders are emptied and removed, anything else stays
    const std::string root = d / "root";
    ASSERT_EQ(runCubist({"--cache-dir", root, "analyze", d / "sq.vdb", "--fields", "importance"}).status, 0);
    ASSERT_EQ(runCubist({"ingest", kSquare, "-o", d / "sq2.vdb"}).status, 0);
    ASSERT_EQ(runCubist({"--cache-dir", root, "analyze", d / "sq2.vdb", "--fields", "importance"}).status, 0);
    test::spit(root + "/README.txt", "the user's");
    fs::create_directory_symlink(d / "mine", root + "/linked-0123456789abcdef");
    r = runCubist({"--cache-dir", root, "cache", "clear"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(folderOf(root, "sq.vdb").empty());
    EXPECT_TRUE(folderOf(root, "sq2.vdb").empty());
    EXPECT_EQ(test::slurp(root + "/README.txt"), "the user's");
    EXPECT_EQ(test::listFiles(d / "mine").size(), 2u) << "a link is not followed";
    EXPECT_NE(r.err.find("not followed"), std::string::npos) << r.err;
    // an empty or missing root: nothing to do
    r = runCubist({"--cache-dir", d / "missing", "cache", "clear"});
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("nothing cached"), std::string::npos) << r.out;
}

TEST_F(CacheCli, TheCapEvictsTheLeastRecentlyUsedInputFolder)
{
    const std::string root = d / "root";
    std::vector<std::string> in;
    auto make = [&](const std::string& name) {
        fs::copy_file(d / "sq.vdb", d / name);
        in.push_back(d / name);
    };
    make("a.vdb");
    auto r = runCubist({"--cache-dir", root, "--cache-max", "1M", "analyze", in[0], "--fields", "all"});
    ASSERT_EQ(r.status, 0) << r.err;
    const std::uint64_t one = cubistBytes(folderOf(root, "a.vdb"));
    const std::uint64_t cap = 1ull << 20;
    const std::size_t fit = std::size_t(cap / one); // folders that fit under the cap
    ASSERT_GE(fit, 2u) << "one input's folder is " << one << " bytes: too large for this test";
    for (std::size_t i = 1; i < fit; ++i) {
        make("f" + std::to_string(i) + ".vdb");
        r = runCubist({"--cache-dir", root, "--cache-max", "1M", "analyze", in[i], "--fields", "all"});
        ASSERT_EQ(r.status, 0) << r.err;
        EXPECT_TRUE(r.err.empty()) << "nothing evicted while they fit: " << r.err;
    }
    // the oldest use is a's; then b's (in[1]); a hit on a makes b the least recently used
    for (std::size_t i = 0; i < fit; ++i) setTimes(folderOf(root, fs::path(in[i]).filename().string()), 1000 - std::int64_t(i));
    r = runCubist({"--cache-dir", root, "--cache-max", "1M", "analyze", in[0], "--fields", "all"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(r.out.find("computed"), std::string::npos) << r.out;
    const std::string b = folderOf(root, fs::path(in[1]).filename().string());
    make("z.vdb");
    r = runCubist({"analyze", in.back(), "--fields", "all", "--cache-max", "1M", "--cache-dir", root});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.err.find("evicted " + b), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(b)) << "the least recently used folder stays";
    EXPECT_FALSE(folderOf(root, "a.vdb").empty()) << "a, used recently, was evicted";
    EXPECT_FALSE(folderOf(root, "z.vdb").empty()) << "the folder just written was evicted";
    std::uint64_t total = 0;
    for (const auto& e : fs::directory_iterator(root))
        if (e.is_directory()) total += cubistBytes(e.path());
    EXPECT_LE(total, cap);
    // the same through CUBIST_CACHE_MAX; and bad caps are one line each, before any work
    {
        EnvGuard max("CUBIST_CACHE_MAX", "1M");
        make("y.vdb");
        r = runCubist({"--cache-dir", root, "analyze", in.back(), "--fields", "all"});
        ASSERT_EQ(r.status, 0) << r.err;
        EXPECT_NE(r.err.find("evicted"), std::string::npos) << r.err;
    }
    {
        EnvGuard max("CUBIST_CACHE_MAX", "lots");
        test::expectErrorLine(runCubist({"--cache-dir", root, "analyze", in[0], "--fields", "all"}), {"CUBIST_CACHE_MAX", "lots"});
    }
    test::expectErrorLine(runCubist({"--cache-max", "50%", "analyze", in[0]}), {"--cache-max", "50%", "percentage"});
    test::expectErrorLine(runCubist({"--cache-dir", in[0], "analyze", in[0]}), {"--cache-dir", in[0], "not a folder"});
}

TEST_F(CacheCli, AMovedRootStillHits)
{
    ASSERT_EQ(runCubist({"--cache-dir", d / "r1", "analyze", d / "sq.vdb", "--fields", "importance"}).status, 0);
    ASSERT_EQ(runCubist({"--cache-dir", d / "r1", "render", "--style", "voronoi", d / "sq.vdb", "-o", d / "v1", "--frames", "3:3"}).status, 0);
    fs::rename(d / "r1", d / "r2");
    const std::string dir = folderOf(d / "r2", "sq.vdb");
    ASSERT_FALSE(dir.empty());
    std::string worms;
    for (const auto& f : test::listFiles(dir))
        if (fs::path(f).filename().string().rfind("worms-", 0) == 0) worms = f;
    ASSERT_FALSE(worms.empty());
    const auto stamp = fs::last_write_time(worms);
    auto r = runCubist({"--cache-dir", d / "r2", "analyze", d / "sq.vdb", "--fields", "importance"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("importance: reused from " + dir), std::string::npos) << r.out;
    r = runCubist({"--cache-dir", d / "r2", "render", "--style", "voronoi", d / "sq.vdb", "-o", d / "v2", "--frames", "3:3"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(fs::last_write_time(worms), stamp) << "the worms were read, not remade";
    EXPECT_EQ(test::slurp(d / "v1/voronoi.0004.exr"), test::slurp(d / "v2/voronoi.0004.exr"));
    EXPECT_FALSE(fs::exists(d / "r1"));
}

// ---- Variants side by side (issue 14's leftovers): GROUP-<16 hex>.vdb per field and method ----

namespace {
/// The names of the derived fields' files in `dir` (GROUP-<16 hex>.vdb and any plain name).
std::vector<std::string> fieldFiles(const std::string& dir)
{
    std::vector<std::string> out;
    for (const auto& f : test::listFiles(dir))
        if (fs::path(f).extension() == ".vdb") out.push_back(fs::path(f).filename().string());
    std::sort(out.begin(), out.end());
    return out;
}

/// A small scientific volume (the blunt fin on 40x30x8 image points: Density, Temperature ...).
std::string smallVolume(const test::TempDir& d)
{
    const std::string v = d / "fin.vdb";
    const auto r = runCubist({"ingest", test::sourcePath("data-samples/bluntfin/bluntfinxyz.bin"), "--resample", "40x30x8", "-o", v});
    EXPECT_EQ(r.status, 0) << r.err;
    return v;
}

void setWriteTime(const std::string& file, std::int64_t secondsAgo)
{
    const std::time_t t = std::time(nullptr) - secondsAgo;
    const struct timespec ts[2] = {{t, 0}, {t, 0}};
    ASSERT_EQ(::utimensat(AT_FDCWD, file.c_str(), ts, 0), 0) << file;
}
} // namespace

TEST_F(CacheCli, AlternatingTwoFlowsOfAVolumeHitsEachOnTheSecondRound)
{
    const std::string v = smallVolume(d);
    const std::vector<std::string> dis = {"analyze", v, "--fields", "flow", "--field", "Density"};
    std::vector<std::string> iso = dis;
    iso.insert(iso.end(), {"--flow", "isodensity"});
    const std::vector<std::string>* both[] = {&dis, &iso};
    for (int round = 0; round < 2; ++round)
        for (const auto* args : both) {
            const auto r = runCubist(*args);
            ASSERT_EQ(r.status, 0) << r.err;
            EXPECT_NE(r.out.find(round == 0 ? "flow: computed" : "flow: reused"), std::string::npos)
                << "round " << round << ", " << (args == &dis ? "DIS" : "isodensity") << ":\n" << r.out;
            EXPECT_EQ(r.err.find("recomputing"), std::string::npos) << r.err;
        }
    const auto files = fieldFiles(v + ".cubist-cache");
    ASSERT_EQ(files.size(), 2u);
    EXPECT_EQ(files[0].rfind("flow-", 0), 0u) << files[0];
    EXPECT_EQ(files[1].rfind("flow-", 0), 0u) << files[1];
    // info lists both, each current
    const auto info = runCubist({"info", v});
    ASSERT_EQ(info.status, 0) << info.err;
    EXPECT_NE(info.out.find("method=dis"), std::string::npos) << info.out;
    EXPECT_NE(info.out.find("method=isodensity"), std::string::npos) << info.out;
    EXPECT_EQ(info.out.find("stale"), std::string::npos) << info.out;
}

TEST_F(CacheCli, AVolumesFieldImportanceIsReusedByTheNextRender)
{
    const std::string v = smallVolume(d);
    const std::string dir = v + ".cubist-cache";
    auto recipe = [&](int separation) {
        const std::string f = d / ("recipe" + std::to_string(separation) + ".json");
        test::spit(f, R"({"field": "isodensity:Density", "colour": "Temperature", "separation": )" + std::to_string(separation) + "}");
        return f;
    };
    auto r = runCubist({"render", v, "--style", "paint", "--recipe", recipe(6), "-o", d / "p6"});
    ASSERT_EQ(r.status, 0) << r.err;
    // paint's density seeds by the colour field's importance ("importance.Temperature"): cached
    const std::string imp = fieldFile(dir, "importance");
    ASSERT_TRUE(fs::is_regular_file(imp)) << "no importance-KEY.vdb in " << dir;
    const std::string flow = fieldFile(dir, "flow");
    ASSERT_TRUE(fs::is_regular_file(flow));
    setWriteTime(imp, 1000);
    setWriteTime(flow, 1000);
    const auto impStamp = fs::last_write_time(imp), flowStamp = fs::last_write_time(flow);
    // other worms (another separation): grown again from the cached flow and importance
    r = runCubist({"render", v, "--style", "paint", "--recipe", recipe(7), "-o", d / "p7"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(r.err.empty()) << r.err;
    EXPECT_EQ(fs::last_write_time(imp), impStamp) << "the importance was computed again";
    EXPECT_EQ(fs::last_write_time(flow), flowStamp) << "the flow was computed again";
    std::size_t worms = 0;
    for (const auto& f : test::listFiles(dir)) worms += fs::path(f).filename().string().rfind("worms-", 0) == 0;
    EXPECT_EQ(worms, 2u) << "two recipes, two solids files";
    EXPECT_EQ(fieldFiles(dir).size(), 2u); // the importance and the flow, once each
    // the same file as analyze's importance of that field
    r = runCubist({"analyze", v, "--fields", "importance", "--field", "Temperature"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("importance: reused"), std::string::npos) << r.out;
    // and the render from the cached importance is the render that computed it
    fs::remove(imp);
    for (const auto& f : test::listFiles(dir))
        if (fs::path(f).filename().string().rfind("worms-", 0) == 0) fs::remove(f);
    r = runCubist({"render", v, "--style", "paint", "--recipe", recipe(7), "-o", d / "p7b"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(test::slurp(d / "p7/paint.0005.exr"), test::slurp(d / "p7b/paint.0005.exr"));
}

TEST_F(CacheCli, AnOlderCubistsPlainFileIsNotReadAndIsClearedAsCubists)
{
    ASSERT_EQ(runCubist({"analyze", d / "sq.vdb", "--fields", "importance"}).status, 0);
    const std::string dir = d / "sq.vdb.cubist-cache";
    const std::string file = fieldFile(dir, "importance");
    // the previous binary's name for the same field, key and all
    fs::rename(file, dir + "/importance.vdb");
    auto r = runCubist({"info", d / "sq.vdb"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("not read: an older cubist's plain name"), std::string::npos) << r.out;
    r = runCubist({"cache", "list", d / "sq.vdb"});
    EXPECT_NE(r.out.find("importance.vdb"), std::string::npos) << r.out;
    r = runCubist({"analyze", d / "sq.vdb", "--fields", "importance"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("importance: computed"), std::string::npos) << r.out;
    EXPECT_NE(r.err.find("older cubist"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir + "/importance.vdb"));
    EXPECT_TRUE(fs::is_regular_file(file));
    // a plain name left there (another group's) goes with `cache clear`
    fs::copy_file(file, dir + "/flow.vdb");
    r = runCubist({"cache", "clear", d / "sq.vdb"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("removed 3 files"), std::string::npos) << r.out; // the variant, the plain one, the tag
    EXPECT_FALSE(fs::exists(dir));
}
