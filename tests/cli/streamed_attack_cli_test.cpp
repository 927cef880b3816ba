// The streamed paths of issue 15, item 4, as an attacker meets them: a chunked cube and its
// chunked field caches interrupted mid-window (SIGINT, SIGTERM, kill -9), indexes and chunks
// that lie (counts that do not sum, 2^31, another cube's chunk, FIFOs and folders), and full
// disks under a streamed analyze and grow. Each ends in one error line, no partial output, and
// caches that a rerun makes equal to an uninterrupted run's, never a damaged chunk taken as a hit.
#include <cubist/volume/io.h>
#include <cubist/volume/vdb.h>

#include "test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <spawn.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

extern char** environ;

using namespace cubist;
using test::expectErrorLine;
using test::runCubist;
using test::runCubistFor;
namespace fs = std::filesystem;

namespace {

const std::string kSquare = test::sourcePath("data-samples/moving_square"); // 64x48x16
const std::string kClip = test::sourcePath("data-samples/box_320x240_150f.mp4");

/// Every file under `dir`, relative to it, with each chunk folder's random token (the 8 hex
/// digits after ".chunks-") replaced by "T": what two runs that made the same caches share.
std::vector<std::string> shapeOf(const std::string& dir)
{
    std::vector<std::string> out;
    for (const auto& f : test::listFiles(dir)) {
        std::string n = fs::relative(f, dir).string();
        const auto at = n.find(".chunks-");
        if (at != std::string::npos) n.replace(at + 8, 8, "T");
        out.push_back(n);
    }
    return out;
}

/// The bytes of every chunk file under `dir` by shapeOf's name (the chunks, not the indexes,
/// whose only difference is the token they name), but the 36 characters of the UUID that
/// OpenVDB writes into each file's header (bytes 21 to 56), new at every write.
std::map<std::string, std::string> chunkBytes(const std::string& dir)
{
    std::map<std::string, std::string> out;
    const auto names = shapeOf(dir);
    const auto files = test::listFiles(dir);
    for (std::size_t i = 0; i < files.size(); ++i)
        if (names[i].find(".chunks-T/chunk_") != std::string::npos) {
            std::string b = test::slurp(files[i]);
            if (b.size() > 57) b.replace(21, 36, 36, 'U');
            out[names[i]] = b;
        }
    return out;
}

/// Rewrites a .vdb with its file metadata edited (grids as they are).
void editVdb(const std::string& path, const std::function<void(openvdb::MetaMap&)>& edit)
{
    volume::initOpenVdb();
    openvdb::io::File in(path);
    in.open(false);
    auto meta = in.getMetadata();
    auto grids = in.getGrids();
    in.close();
    edit(*meta);
    openvdb::io::File(path).write(*grids, *meta);
}
void setInt(openvdb::MetaMap& m, const std::string& key, int v)
{
    m.removeMeta(key);
    m.insertMeta(key, openvdb::Int32Metadata(v));
}

/// The chunk folder beside an index (the one it names).
std::string chunkDirOf(const std::string& index)
{
    for (const auto& e : fs::directory_iterator(fs::path(index).parent_path()))
        if (e.path().filename().string().rfind(fs::path(index).filename().string() + ".chunks-", 0) == 0)
            return e.path().string();
    return "";
}

/// The cache folder's file of a group (GROUP-<16 hex>.vdb) under a --cache-dir root.
std::string cacheIndexOf(const std::string& root, const std::string& group)
{
    for (const auto& f : test::listFiles(root)) {
        const std::string n = fs::path(f).filename().string();
        if (n.rfind(group + "-", 0) == 0 && n.size() == group.size() + 21 && n.substr(n.size() - 4) == ".vdb") return f;
    }
    return "";
}

/// Starts `cubist ARGS` (stdout and stderr to files); returns its pid.
pid_t startCubist(const std::vector<std::string>& args, const std::string& out, const std::string& err)
{
    std::vector<std::string> all{CUBIST_EXE};
    all.insert(all.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : all) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&fa, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    pid_t pid = -1;
    if (posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ) != 0) pid = -1;
    posix_spawn_file_actions_destroy(&fa);
    return pid;
}

/// Whether a file under `dir` has a path (relative to it) holding `parts`, in order.
bool anyNamed(const std::string& dir, const std::vector<std::string>& parts)
{
    std::error_code ec;
    for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string p = fs::relative(it->path(), dir, ec).string();
        std::size_t at = 0;
        bool all = true;
        for (const auto& part : parts) {
            at = p.find(part, at);
            if (at == std::string::npos) {
                all = false;
                break;
            }
        }
        if (all) return true;
    }
    return false;
}

/// Runs `cubist ARGS` and sends `sig` once a file whose path holds `when` appears under
/// `watch` (a window's chunk being written), `delayMs` later; returns the exit status (or -1
/// if it ended first).
int interruptWhen(const std::vector<std::string>& args, const std::string& watch, const std::vector<std::string>& when, int sig,
                  const std::string& errFile, int delayMs = 0)
{
    const pid_t pid = startCubist(args, errFile + ".out", errFile);
    if (pid <= 0) return -2;
    bool sent = false;
    for (int i = 0; i < 30000 && !sent; ++i) { // 30 s at most
        int st = 0;
        if (::waitpid(pid, &st, WNOHANG) == pid) return -1; // finished before the window began
        if (anyNamed(watch, when)) {
            std::this_thread::sleep_for(std::chrono::milliseconds(delayMs));
            ::kill(pid, sig);
            sent = true;
        } else {
            std::this_thread::sleep_for(std::chrono::milliseconds(1));
        }
    }
    int st = 0;
    ::waitpid(pid, &st, 0);
    if (!sent) return -3;
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

} // namespace

// ---- interrupted mid-window ----

TEST(StreamedAttack, AnInterruptedStreamedAnalyzeLeavesNothingAndARerunMakesTheSameCaches)
{
    // 160x120x32 in 8-frame chunks: four windows, a fraction of a second each.
    test::TempDir d;
    ASSERT_EQ(runCubist({"ingest", kClip, "--frames", "0:31", "--scale", "0.5", "-o", d / "box.vdb", "--chunk-frames", "8"}).status, 0);
    const auto ref = runCubist({"analyze", d / "box.vdb", "--fields", "all", "--cache-dir", d / "ref"});
    ASSERT_EQ(ref.status, 0) << ref.err;
    const std::vector<std::string> args{"analyze", d / "box.vdb", "--fields", "all", "--cache-dir", d / "run"};
    // SIGINT and SIGTERM in the third window's work (10 ms after the second window's last
    // chunk, its flow's, began): the handler removes every chunk written so far (temporaries)
    // and the folders made for them. (Not while chunks are being written: the main thread goes
    // on during the cleanup, and an AtomicFile made then creates its folders again before it
    // registers them, which leaves them behind, empty: a race in core's AtomicFile, reported.)
    for (const auto& [sig, name] : std::vector<std::pair<int, std::string>>{{SIGINT, "SIGINT"}, {SIGTERM, "SIGTERM"}}) {
        SCOPED_TRACE(name);
        const int st = interruptWhen(args, d / "run", {"/flow-", "/.chunk_000008.cubist-tmp-"}, sig, d / "err.txt", 10);
        ASSERT_EQ(st, 128 + sig) << test::slurp(d / "err.txt");
        EXPECT_NE(test::slurp(d / "err.txt").find("interrupted by " + name), std::string::npos) << test::slurp(d / "err.txt");
        EXPECT_EQ(test::listFiles(d / "run"), std::vector<std::string>{}) << "left behind";
        EXPECT_FALSE(fs::exists(d / "run")) << "the cache folders made for the run stay";
    }
    // kill -9 in the third window: the chunks written so far stay as temporaries of a process
    // that is gone, which the rerun removes; its caches are the uninterrupted run's.
    ASSERT_EQ(interruptWhen(args, d / "run", {".chunk_000016.cubist-tmp-"}, SIGKILL, d / "err.txt"), 128 + SIGKILL);
    EXPECT_TRUE(anyNamed(d / "run", {".cubist-tmp-"})) << "kill -9 leaves its temporaries (this test needs them)";
    const auto rerun = runCubist(args);
    ASSERT_EQ(rerun.status, 0) << rerun.err;
    for (const std::string g : {"importance", "orientation", "flow"})
        EXPECT_NE(rerun.out.find(g + ": computed, cached in"), std::string::npos) << rerun.out;
    EXPECT_EQ(shapeOf(d / "run"), shapeOf(d / "ref")) << "stale temporaries or folders stay";
    EXPECT_TRUE(chunkBytes(d / "run") == chunkBytes(d / "ref")) << "the rerun's chunks differ from the uninterrupted run's";
    EXPECT_EQ(chunkBytes(d / "run").size(), 12u);
    // An interrupt while a stale cache is in place (the input is newer) leaves it as it was.
    const auto before = test::listFiles(d / "run");
    std::map<std::string, std::string> bytes;
    for (const auto& f : before) bytes[f] = test::slurp(f);
    fs::last_write_time(d / "box.vdb", fs::last_write_time(d / "box.vdb") + std::chrono::seconds(5));
    ASSERT_EQ(interruptWhen(args, d / "run", {"/flow-", "/.chunk_000008.cubist-tmp-"}, SIGINT, d / "err.txt", 10), 128 + SIGINT)
        << test::slurp(d / "err.txt");
    EXPECT_EQ(test::listFiles(d / "run"), before);
    for (const auto& f : before) EXPECT_TRUE(test::slurp(f) == bytes[f]) << f << " changed";
    // A streamed grow interrupted while it writes its worms (its fields in `ref`, current for
    // the input as it was): no solids file, no temporaries.
    fs::last_write_time(d / "box.vdb", fs::last_write_time(d / "box.vdb") - std::chrono::seconds(5));
    fs::create_directory(d / "g");
    ASSERT_EQ(interruptWhen({"grow", d / "box.vdb", "-o", d / "g/w.cbs", "--cache-dir", d / "ref"}, d / "g",
                            {".cubist-tmp-"}, SIGTERM, d / "err.txt"),
              128 + SIGTERM)
        << test::slurp(d / "err.txt");
    EXPECT_EQ(test::listFiles(d / "g"), std::vector<std::string>{});
}

// ---- a cube's index and chunks that lie ----

TEST(StreamedAttack, ALyingChunkedIndexOrChunkIsOneLineNeverWrongFrames)
{
    test::TempDir d;
    ASSERT_EQ(runCubist({"ingest", kSquare, "-o", d / "c.vdb", "--chunk-frames", "8"}).status, 0);
    ASSERT_EQ(runCubist({"ingest", kSquare, "-o", d / "short.vdb", "--chunk-frames", "8", "--frames", "0:11"}).status, 0);
    const std::string index = test::slurp(d / "c.vdb"), dir = chunkDirOf(d / "c.vdb");
    const std::string chunk8 = test::slurp(dir + "/chunk_000008.vdb");
    ASSERT_FALSE(dir.empty());
    const auto restore = [&] {
        test::spit(d / "c.vdb", index);
        fs::remove_all(dir + "/chunk_000008.vdb");
        test::spit(dir + "/chunk_000008.vdb", chunk8);
    };
    // A slice in the chunk that lies, and (where the lie is in what the chunks hold) a streamed
    // analyze, which reads every chunk through the same reader after its first window's work.
    const auto expectRefused = [&](const std::vector<std::string>& mentions, const std::string& time = "9",
                                   bool analyze = true) {
        expectErrorLine(runCubistFor(30, {"slice", d / "c.vdb", "--time", time, "-o", d / "s.png"}), mentions);
        if (analyze)
            expectErrorLine(runCubistFor(30, {"analyze", d / "c.vdb", "--fields", "importance", "--cache-dir", d / "cache"}),
                            mentions);
        EXPECT_FALSE(fs::exists(d / "s.png"));
        EXPECT_FALSE(fs::exists(d / "cache")) << "folders made for the caches stay";
        fs::remove(d / "s.png");
        fs::remove_all(d / "cache");
    };
    struct Lie {
        std::string what;
        std::function<void(openvdb::MetaMap&)> edit;
        std::vector<std::string> mentions;
        std::string time = "9"; // the frame sliced: in the chunk that lies
        bool analyze = false;   // also a streamed analyze
    };
    const std::vector<Lie> lies{
        // counts that do not sum: one 16-frame chunk where the files hold 8 frames each
        {"16-frame chunks", [](openvdb::MetaMap& m) { setInt(m, "cubist_chunk_frames", 16); setInt(m, "cubist_chunk_count", 1); },
         {"chunk_000000.vdb", "8 frames", "16"}, "9", true},
        {"2^31 - 1 chunks", [](openvdb::MetaMap& m) { setInt(m, "cubist_chunk_count", 2147483647); }, {"c.vdb", "2147483647"}},
        {"chunk frames of 2^31 - 8", [](openvdb::MetaMap& m) { setInt(m, "cubist_chunk_frames", 2147483640); },
         {"c.vdb", "2147483640"}},
        {"chunk frames of -2^31", [](openvdb::MetaMap& m) { setInt(m, "cubist_chunk_frames", -2147483647 - 1); },
         {"c.vdb", "-2147483648"}},
        {"a frame count of 2^31 - 1", [](openvdb::MetaMap& m) { setInt(m, "frame_count", 2147483647); },
         {"c.vdb", "2147483647"}},
        // a shorter cube than its chunks: the second says it is of 16 frames
        {"12 frames", [](openvdb::MetaMap& m) { setInt(m, "frame_count", 12); },
         {"chunk_000008.vdb", "16 frames", "12 frames"}, "9", true},
        // a chunk missing: the index says 24 frames in three chunks
        {"a missing chunk", [](openvdb::MetaMap& m) { setInt(m, "frame_count", 24); setInt(m, "cubist_chunk_count", 3); },
         {"chunk_000016.vdb", "missing"}, "17", true},
        {"a folder outside", [](openvdb::MetaMap& m) { m.removeMeta("cubist_chunk_dir"); m.insertMeta("cubist_chunk_dir", openvdb::StringMetadata("../x.chunks-1")); },
         {"c.vdb", "../x.chunks-1"}},
    };
    for (const auto& lie : lies) {
        SCOPED_TRACE(lie.what);
        editVdb(d / "c.vdb", lie.edit);
        expectRefused(lie.mentions, lie.time, lie.analyze);
        restore();
    }
    // Chunks that are not what the index names: another cube's chunk of the same frames (a
    // 12-frame cube of the same source), the chunk of other frames, a FIFO, a folder, a device.
    const std::string shortDir = chunkDirOf(d / "short.vdb");
    fs::copy_file(shortDir + "/chunk_000008.vdb", dir + "/chunk_000008.vdb", fs::copy_options::overwrite_existing);
    expectRefused({"chunk_000008.vdb", "cube of 12 frames", "16 frames, this chunk its frames 8 to 15"});
    restore();
    fs::copy_file(dir + "/chunk_000000.vdb", dir + "/chunk_000008.vdb", fs::copy_options::overwrite_existing);
    expectRefused({"chunk_000008.vdb", "frame 0", "frame 8"}, "9", false);
    restore();
    fs::remove(dir + "/chunk_000008.vdb");
    ASSERT_EQ(::mkfifo((dir + "/chunk_000008.vdb").c_str(), 0600), 0);
    expectRefused({"chunk_000008.vdb", "FIFO"});
    // and a paint render of the whole cube, which streams its worms: no frames, no caches
    expectErrorLine(runCubistFor(60, {"render", d / "c.vdb", "--style", "paint", "--cache-dir", d / "cache", "-o", d / "out"}),
                    {"chunk_000008.vdb", "FIFO"});
    EXPECT_FALSE(fs::exists(d / "out"));
    EXPECT_FALSE(fs::exists(d / "cache"));
    restore();
    fs::remove(dir + "/chunk_000008.vdb");
    fs::create_directory(dir + "/chunk_000008.vdb");
    expectRefused({"chunk_000008.vdb", "folder"}, "9", false);
    restore();
    fs::remove(dir + "/chunk_000008.vdb");
    fs::create_symlink("/dev/zero", dir + "/chunk_000008.vdb");
    expectRefused({"chunk_000008.vdb", "not a regular file"}, "9", false);
    restore();
    // restored, it reads
    const auto ok = runCubist({"slice", d / "c.vdb", "--time", "9", "-o", d / "s.png"});
    EXPECT_EQ(ok.status, 0) << ok.err;
    // Sizes before memory: a cube of 1.6 MiB in chunks of 0.3 MiB, loaded whole under a 1 MiB
    // budget, is refused before its chunks are read (each chunk alone fits); one chunk's frame is not.
    const std::string seq = test::writePngSequence(d / "seq", 64, 48, 40);
    ASSERT_EQ(runCubist({"ingest", seq, "-o", d / "c40.vdb", "--chunk-frames", "8"}).status, 0);
    expectErrorLine(runCubistFor(30, {"--max-memory", "1M", "ingest", d / "c40.vdb", "-o", d / "x.vdb"}),
                    {"c40.vdb", "64x48x40", "memory limit"});
    EXPECT_FALSE(fs::exists(d / "x.vdb"));
    const auto one = runCubist({"--max-memory", "1M", "slice", d / "c40.vdb", "--time", "33", "-o", d / "s33.png"});
    EXPECT_EQ(one.status, 0) << one.err;
}

// ---- a field cache's index and chunks that lie ----

TEST(StreamedAttack, ADamagedChunkOfAFieldCacheIsAMissRecomputedNeverAHit)
{
    test::TempDir d;
    ASSERT_EQ(runCubist({"ingest", kSquare, "-o", d / "c.vdb", "--chunk-frames", "8"}).status, 0);
    const std::vector<std::string> analyze{"analyze", d / "c.vdb", "--fields", "importance,orientation", "--cache-dir",
                                           d / "cache"};
    ASSERT_EQ(runCubist(analyze).status, 0);
    const auto ref = chunkBytes(d / "cache");
    ASSERT_EQ(ref.size(), 4u);
    const std::string imp = cacheIndexOf(d / "cache", "importance"), ori = cacheIndexOf(d / "cache", "orientation");
    ASSERT_FALSE(imp.empty());
    ASSERT_FALSE(ori.empty());
    struct Damage {
        std::string what;
        std::function<void(const std::string& chunk)> apply;
    };
    const std::vector<Damage> damages{
        {"removed", [](const std::string& c) { fs::remove(c); }},
        {"truncated", [](const std::string& c) { test::spit(c, test::slurp(c).substr(0, 700)); }},
        {"a FIFO", [](const std::string& c) { fs::remove(c); ASSERT_EQ(::mkfifo(c.c_str(), 0600), 0); }},
        {"a folder", [](const std::string& c) { fs::remove(c); fs::create_directory(c); }},
        {"its index counting 2^31 - 1 chunks", [](const std::string&) {}},
        {"the chunk of frame 0", [](const std::string& c) {
             fs::copy_file(fs::path(c).parent_path() / "chunk_000000.vdb", c, fs::copy_options::overwrite_existing); }},
        // the same frames of the other group's file: other grids, another key
        {"orientation's chunk", [&](const std::string& c) {
             fs::copy_file(chunkDirOf(ori) + "/chunk_000008.vdb", c, fs::copy_options::overwrite_existing); }},
    };
    for (const auto& dmg : damages) {
        SCOPED_TRACE(dmg.what);
        dmg.apply(chunkDirOf(imp) + "/chunk_000008.vdb");
        if (dmg.what == "its index counting 2^31 - 1 chunks")
            editVdb(imp, [](openvdb::MetaMap& m) { setInt(m, "cubist_chunk_count", 2147483647); });
        const auto r = runCubistFor(60, analyze);
        ASSERT_EQ(r.status, 0) << r.err;
        EXPECT_NE(r.out.find("importance: computed, cached in"), std::string::npos) << r.out;
        EXPECT_NE(r.out.find("orientation: reused"), std::string::npos) << r.out;
        EXPECT_NE(r.err.find(dmg.what.rfind("its index", 0) == 0 ? "2147483647" : "chunk_000008.vdb"), std::string::npos)
            << "the note says why: " << r.err;
        EXPECT_TRUE(chunkBytes(d / "cache") == ref) << "the recomputed chunks differ";
        EXPECT_EQ(shapeOf(d / "cache").size(), 8u) << "the damaged chunk's folder stays"; // 2 tags, 2 indexes, 4 chunks
    }
    // The index replaced by a FIFO: a miss recomputed, and the chunk folder that it named, which
    // no index names now, removed with the new index in place.
    fs::remove(imp);
    ASSERT_EQ(::mkfifo(imp.c_str(), 0600), 0);
    const auto fifo = runCubistFor(60, analyze);
    ASSERT_EQ(fifo.status, 0) << fifo.err;
    EXPECT_NE(fifo.err.find("FIFO"), std::string::npos) << fifo.err;
    EXPECT_TRUE(chunkBytes(d / "cache") == ref) << "the recomputed chunks differ, or the old ones stay";
    EXPECT_EQ(shapeOf(d / "cache").size(), 8u);
    // A grow that streams the same fields (importance density along the orientation) finds a
    // damaged chunk too, and recomputes it.
    fs::remove(chunkDirOf(imp) + "/chunk_000008.vdb");
    fs::create_directory(chunkDirOf(imp) + "/chunk_000008.vdb");
    const auto grow = runCubistFor(60, {"grow", d / "c.vdb", "-o", d / "w.cbs", "--orientation", "--density", "importance",
                                        "--separation", "6", "--cache-dir", d / "cache"});
    EXPECT_EQ(grow.status, 0) << grow.err;
    EXPECT_TRUE(fs::is_regular_file(chunkDirOf(imp) + "/chunk_000008.vdb"));
}

// ---- full disks under a streamed analyze and grow ----

namespace {
/// A 2 MB tmpfs (mounted here: the suite runs as root), as tests/cli/full_disk_test.cpp's.
class StreamedFullDisk : public ::testing::Test {
protected:
    void SetUp() override
    {
        mDisk = mTmp / "small";
        fs::create_directory(mDisk);
        if (::mount("tmpfs", mDisk.c_str(), "tmpfs", MS_NOSUID | MS_NODEV, "size=2m") != 0)
            GTEST_SKIP() << "cannot mount a tmpfs at " << mDisk << " (" << std::strerror(errno)
                         << "): the full-disk tests need root";
        mMounted = true;
        const auto r = runCubist({"ingest", kSquare, "-o", mTmp / "c.vdb", "--chunk-frames", "8"});
        ASSERT_EQ(r.status, 0) << r.err;
    }
    void TearDown() override
    {
        if (mMounted) ::umount2(mDisk.c_str(), MNT_DETACH);
    }
    std::string disk(const std::string& name) const { return mDisk + "/" + name; }
    std::uint64_t freeBytes() const
    {
        struct statvfs s {};
        return ::statvfs(mDisk.c_str(), &s) == 0 ? std::uint64_t(s.f_bavail) * s.f_frsize : 0;
    }
    /// Fills the small disk until `leave` bytes are free.
    void fill(std::size_t leave)
    {
        const std::size_t have = freeBytes();
        ASSERT_GT(have, leave);
        std::ofstream out(disk("filler"), std::ios::binary);
        const std::string block(have - leave, 'x');
        out.write(block.data(), std::streamsize(block.size()));
        out.close();
        ASSERT_TRUE(out.good()) << "could not fill the small disk";
    }
    std::map<std::string, std::string> snapshot() const
    {
        std::map<std::string, std::string> s;
        for (const auto& f : test::listFiles(mDisk)) s[f] = test::slurp(f);
        return s;
    }
    void expectUntouched(const std::map<std::string, std::string>& before) const
    {
        std::vector<std::string> want;
        for (const auto& [path, bytes] : before) {
            want.push_back(path);
            EXPECT_TRUE(test::slurp(path) == bytes) << path << " was changed";
        }
        EXPECT_EQ(test::listFiles(mDisk), want) << "temporaries or partial files were left";
        for (const auto& e : fs::directory_iterator(mDisk)) EXPECT_TRUE(e.is_regular_file()) << e.path() << " left behind";
    }
    test::TempDir mTmp;
    std::string mDisk;
    bool mMounted = false;
};
} // namespace

TEST_F(StreamedFullDisk, AStreamedAnalyzeThatFillsTheDiskMidwayKeepsNothing)
{
    // Room for the first window's chunks (about 200 KB for the three groups), not the second's.
    fill(300 * 1024);
    const auto before = snapshot();
    const auto r = runCubist({"analyze", mTmp / "c.vdb", "--fields", "all", "--cache-dir", disk("cache")});
    expectErrorLine(r, {"c.vdb", "could not be cached", "No space left on device", "nothing was kept"});
    EXPECT_EQ(r.out, "");
    expectUntouched(before);
}

TEST_F(StreamedFullDisk, AStreamedGrowIntoAFullDiskWritesNoWorms)
{
    // The fields cached elsewhere; the worms' file on the full disk.
    ASSERT_EQ(runCubist({"grow", mTmp / "c.vdb", "-o", mTmp / "w.cbs", "--separation", "3", "--cache-dir", mTmp / "cache"}).status, 0);
    ASSERT_GT(test::slurp(mTmp / "w.cbs").size(), 4096u);
    fill(2 * 1024);
    const auto before = snapshot();
    const auto r = runCubist({"grow", mTmp / "c.vdb", "-o", disk("w.cbs"), "--separation", "3", "--cache-dir", mTmp / "cache"});
    expectErrorLine(r, {disk("w.cbs")});
    expectUntouched(before);
    // and the fields streamed into a full disk: one line, no worms
    const auto f = runCubist({"grow", mTmp / "c.vdb", "-o", mTmp / "w2.cbs", "--separation", "3", "--cache-dir", disk("cache")});
    expectErrorLine(f, {"c.vdb", "No space left on device"});
    EXPECT_FALSE(fs::exists(mTmp / "w2.cbs"));
    expectUntouched(before);
}
