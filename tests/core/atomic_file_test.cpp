#include <cubist/core/atomic_file.h>
#include <cubist/core/error.h>

#include "test_support.h"

#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>

using namespace cubist;
namespace fs = std::filesystem;

TEST(AtomicFile, CommitMovesIntoPlace)
{
    test::TempDir d;
    AtomicFile f(d / "out.bin");
    EXPECT_EQ(fs::path(f.tempPath()).extension(), ".bin");
    f.writeBytes("abc", 3);
    EXPECT_FALSE(fs::exists(d / "out.bin"));
    f.commit();
    EXPECT_TRUE(fs::exists(d / "out.bin"));
    EXPECT_EQ(test::listFiles(d.path()).size(), 1u);
}

TEST(AtomicFile, UncommittedLeavesNothingAndKeepsOldTarget)
{
    test::TempDir d;
    { std::ofstream(d / "keep.txt") << "old"; }
    {
        AtomicFile f(d / "new/deeper/out.bin");
        f.writeBytes("abc", 3);
        AtomicFile g(d / "keep.txt");
        g.writeBytes("new", 3);
    }
    EXPECT_FALSE(fs::exists(d / "new")); // the folders it created are gone too
    std::ifstream in(d / "keep.txt");
    std::string s;
    in >> s;
    EXPECT_EQ(s, "old");
    EXPECT_EQ(test::listFiles(d.path()).size(), 1u);
}

TEST(AtomicFile, UnwritablePathIsAnIoErrorNamingIt)
{
    test::TempDir d;
    { std::ofstream(d / "file") << "x"; }
    try {
        AtomicFile f(d / "file/out.exr"); // parent is a regular file
        FAIL();
    } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find("file/out.exr"), std::string::npos) << e.what();
    }
    EXPECT_THROW(AtomicFile(d.path()), IoError); // a folder is not a file
}

TEST(AtomicFileSet, AllOrNothing)
{
    test::TempDir d;
    {
        AtomicFileSet set;
        for (int i = 0; i < 3; ++i) set.add(d / ("f" + std::to_string(i))).writeBytes("x", 1);
    }
    EXPECT_TRUE(test::listFiles(d.path()).empty());
    AtomicFileSet set;
    for (int i = 0; i < 3; ++i) set.add(d / ("f" + std::to_string(i))).writeBytes("x", 1);
    set.commit();
    EXPECT_EQ(test::listFiles(d.path()).size(), 3u);
    AtomicFileSet missing;
    missing.add(d / "g0").writeBytes("x", 1);
    missing.add(d / "g1"); // never written
    EXPECT_THROW(missing.commit(), IoError);
    EXPECT_FALSE(fs::exists(d / "g0")); // nothing committed when one file is missing
}

TEST(EnsureNotAnInput, RefusesToOverwriteInputs)
{
    test::TempDir d;
    { std::ofstream(d / "in.mp4") << "x"; }
    fs::create_symlink(d / "in.mp4", d / "link.mp4");
    EXPECT_THROW(ensureNotAnInput(d / "in.mp4", {d / "in.mp4"}), ValueError);
    EXPECT_THROW(ensureNotAnInput(d / "link.mp4", {d / "in.mp4"}), ValueError);
    EXPECT_THROW(ensureNotAnInput(d.path() + "/./in.mp4", {d / "in.mp4"}), ValueError);
    EXPECT_NO_THROW(ensureNotAnInput(d / "out.vdb", {d / "in.mp4"}));
}
