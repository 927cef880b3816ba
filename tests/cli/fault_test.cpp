// Interrupts: SIGINT, SIGTERM and SIGHUP during a render or an ingest stop it cleanly (exit
// 128 + N, one line on stderr, no temporaries, no folder it created); after a kill -9, the
// next run into the same folder removes the temporaries the dead run left.
#include "test_support.h"

#include <chrono>
#include <csignal>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>
#include <sstream>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

using namespace cubist;
using cubist::test::slurp;
using test::runCubist;
namespace fs = std::filesystem;

namespace {
const std::string kClip = test::sourcePath("data-samples/box_320x240_150f.mp4");
const std::string kSquare = test::sourcePath("data-samples/moving_square");

struct Child {
    pid_t pid = -1;
    std::string errPath;
};

Child spawn(const std::vector<std::string>& args, const std::string& errPath)
{
    Child c;
    c.errPath = errPath;
    c.pid = fork();
    if (c.pid == 0) {
        const int err = ::open(errPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int null = ::open("/dev/null", O_RDWR);
        dup2(null, 0);
        dup2(null, 1);
        dup2(err, 2);
        setenv("CUBIST_PROGRESS", "0", 1);
        std::vector<char*> argv;
        argv.push_back(const_cast<char*>(CUBIST_EXE));
        for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
        argv.push_back(nullptr);
        execv(CUBIST_EXE, argv.data());
        _exit(127);
    }
    return c;
}

int waitExit(pid_t pid)
{
    int st = 0;
    waitpid(pid, &st, 0);
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

std::vector<std::string> temporaries(const std::string& dir)
{
    std::vector<std::string> out;
    std::error_code ec;
    if (!fs::exists(dir, ec)) return out;
    for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
         it.increment(ec))
        if (it->path().filename().string().find(".cubist-tmp-") != std::string::npos)
            out.push_back(it->path().string());
    return out;
}

/// Waits (up to 120 s, a hang guard) until the child has a temporary under `dir`.
bool waitForTemporary(const Child& c, const std::string& dir)
{
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (std::chrono::steady_clock::now() < until) {
        if (!temporaries(dir).empty()) return true;
        int st = 0;
        if (waitpid(c.pid, &st, WNOHANG) == c.pid) return false; // it ended first
        std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
    return false;
}

void interruptRender(int sig, const std::string& name)
{
    test::TempDir d;
    const std::string out = d / "deep/out"; // folders the run creates
    Child c = spawn({"render", kClip, "--style", "tiles", "--png", "-o", out}, d / "err");
    ASSERT_TRUE(waitForTemporary(c, d.path())) << "no temporary appeared: " << slurp(d / "err");
    ASSERT_EQ(kill(c.pid, sig), 0);
    EXPECT_EQ(waitExit(c.pid), 128 + sig);
    EXPECT_TRUE(temporaries(d.path()).empty());
    EXPECT_FALSE(fs::exists(d / "deep")) << "the folders the run created are left";
    const std::string err = slurp(d / "err");
    EXPECT_EQ(err, "cubist: error: interrupted by " + name + " (temporary files removed)\n");
}
} // namespace

TEST(Faults, SigintDuringRenderRemovesTemporariesAndExits130) { interruptRender(SIGINT, "SIGINT"); }
TEST(Faults, SigtermDuringRenderRemovesTemporariesAndExits143) { interruptRender(SIGTERM, "SIGTERM"); }

TEST(Faults, SigintDuringIngestLeavesNoPartialCube)
{
    test::TempDir d;
    { std::ofstream(d / "c.vdb") << "the user's old file"; }
    Child c = spawn({"ingest", kClip, "-o", d / "c.vdb"}, d / "err");
    ASSERT_TRUE(waitForTemporary(c, d.path())) << slurp(d / "err");
    ASSERT_EQ(kill(c.pid, SIGINT), 0);
    EXPECT_EQ(waitExit(c.pid), 130);
    EXPECT_TRUE(temporaries(d.path()).empty());
    EXPECT_EQ(slurp(d / "c.vdb"), "the user's old file"); // never replaced by a partial one
}

TEST(Faults, AfterKillNineTheNextRunRemovesStaleTemporaries)
{
    test::TempDir d;
    Child c = spawn({"render", kClip, "--style", "tiles", "-o", d / "out"}, d / "err");
    ASSERT_TRUE(waitForTemporary(c, d.path())) << slurp(d / "err");
    ASSERT_EQ(kill(c.pid, SIGKILL), 0);
    EXPECT_EQ(waitExit(c.pid), 128 + SIGKILL);
    const auto left = temporaries(d.path());
    ASSERT_FALSE(left.empty()); // what a kill -9 cannot help leaving
    // A later run into the same folder sweeps them (their PID is gone), and only them.
    { std::ofstream(d / "out/notes.txt") << "mine"; }
    const auto r = runCubist({"render", kSquare, "--style", "tiles", "-o", d / "out", "--frames", "0:1"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(temporaries(d.path()).empty());
    EXPECT_TRUE(fs::exists(d / "out/notes.txt"));
}
