// Temporaries of killed runs: the stale ones (their PID gone) are removed, live ones and other
// files never. The interrupt path itself is tested through the CLI (tests/cli/fault_test.cpp).
#include <cubist/core/atomic_file.h>
#include <cubist/core/cleanup.h>

#include "test_support.h"

#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

using namespace cubist;
namespace fs = std::filesystem;

namespace {
/// A PID that is certainly gone: a child that has exited and been reaped.
pid_t deadPid()
{
    const pid_t p = fork();
    if (p == 0) _exit(0);
    int st = 0;
    waitpid(p, &st, 0);
    return p;
}
} // namespace

TEST(Cleanup, RemovesOnlyStaleTemporaries)
{
    test::TempDir d;
    const pid_t dead = deadPid();
    const std::string stale = d / (".paint.0001.cubist-tmp-" + std::to_string(dead) + "-3.exr");
    const std::string live = d / (".paint.0002.cubist-tmp-" + std::to_string(getppid()) + "-0.exr");
    const std::string mine = d / (".x.cubist-tmp-" + std::to_string(getpid()) + "-0.exr");
    const std::string user = d / "paint.0001.exr";
    const std::string lookalike = d / ".notes.cubist-tmp-abc.txt";
    for (const auto& p : {stale, live, mine, user, lookalike}) std::ofstream(p) << "x";
    EXPECT_EQ(removeStaleTemporaries(d.path()), 1);
    EXPECT_FALSE(fs::exists(stale));
    for (const auto& p : {live, mine, user, lookalike}) EXPECT_TRUE(fs::exists(p)) << p;
}

TEST(Cleanup, TheFirstOutputIntoAFolderSweepsIt)
{
    test::TempDir d;
    const std::string stale = d / (".c.cubist-tmp-" + std::to_string(deadPid()) + "-0.vdb");
    std::ofstream(stale) << "partial";
    {
        AtomicFile f(d / "c.vdb");
        f.writeBytes("abc", 3);
        f.commit();
    }
    EXPECT_FALSE(fs::exists(stale));
    EXPECT_TRUE(fs::exists(d / "c.vdb"));
}

TEST(Cleanup, CreateTemporaryFolderMakesAndRegistersAtOnce)
{
    test::TempDir d;
    std::error_code ec;
    const std::string a = d / "a";
    EXPECT_TRUE(createTemporaryFolder(a, ec));
    EXPECT_FALSE(ec);
    EXPECT_TRUE(std::filesystem::is_directory(a));
    unregisterTemporary(a);
    EXPECT_FALSE(createTemporaryFolder(a, ec)) << "it exists: not made, not ours";
    EXPECT_FALSE(ec) << ec.message();
    EXPECT_FALSE(createTemporaryFolder(d / "missing/b", ec));
    EXPECT_EQ(ec, std::errc::no_such_file_or_directory);
    test::spit(d / "file", "x");
    EXPECT_FALSE(createTemporaryFolder(d / "file", ec));
    EXPECT_EQ(ec, std::errc::file_exists) << "a file in the way is an error, as create_directory says";
    EXPECT_FALSE(std::filesystem::is_directory(d / "missing"));
}
