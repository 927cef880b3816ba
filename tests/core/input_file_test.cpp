// Inputs an attacker controls: FIFOs, devices and folders refused without blocking, size caps
// checked before memory is taken, and outputs checked against every input by identity.
#include <cubist/core/error.h>
#include <cubist/core/input_file.h>

#include "test_support.h"

#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>
#include <sys/stat.h>

using namespace cubist;
namespace fs = std::filesystem;

namespace {
std::string messageOf(const std::function<void()>& f)
{
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}
} // namespace

TEST(InputFile, ReadsARegularFileWhole)
{
    test::TempDir d;
    { std::ofstream(d / "a.json") << "{\"x\": 1}"; }
    EXPECT_EQ(readInputFile(d / "a.json", 100, "style"), "{\"x\": 1}");
}

TEST(InputFile, RefusesAFifoWithoutBlocking)
{
    test::TempDir d;
    ASSERT_EQ(::mkfifo((d / "fifo").c_str(), 0600), 0);
    const std::string m = messageOf([&] { readInputFile(d / "fifo", 100, "style"); });
    EXPECT_NE(m.find("a FIFO"), std::string::npos) << m;
    EXPECT_NE(m.find(d / "fifo"), std::string::npos) << m;
    EXPECT_NE(messageOf([&] { requireRegularFile(d / "fifo", "video"); }).find("a FIFO"), std::string::npos);
}

TEST(InputFile, RefusesDevicesAndFolders)
{
    test::TempDir d;
    EXPECT_NE(messageOf([&] { readInputFile("/dev/zero", 100, "style"); }).find("character device"), std::string::npos);
    EXPECT_NE(messageOf([&] { readInputFile(d.path(), 100, "style"); }).find("a folder"), std::string::npos);
    EXPECT_NE(messageOf([&] { readInputFile(d / "missing", 100, "style"); }).find("cannot open style file"),
              std::string::npos);
}

TEST(InputFile, SizeCapIsCheckedBeforeReading)
{
    test::TempDir d;
    { std::ofstream(d / "big") << std::string(101, 'x'); }
    const std::string m = messageOf([&] { readInputFile(d / "big", 100, "lines"); });
    EXPECT_NE(m.find("101 bytes"), std::string::npos) << m;
    EXPECT_NE(m.find("at most 100"), std::string::npos) << m;
    EXPECT_EQ(readInputFile(d / "big", 101, "lines").size(), 101u); // the cap is inclusive
}

TEST(InputSet, CatchesEverySpellingOfAnInput)
{
    test::TempDir d;
    fs::create_directories(d / "seq");
    for (int i = 0; i < 3; ++i) std::ofstream(d / ("seq/f" + std::to_string(i) + ".png")) << "x";
    fs::create_symlink(d / "seq/f1.png", d / "link.png");
    fs::create_hard_link(d / "seq/f2.png", d / "hard.png");
    InputSet in;
    in.add(d / "seq"); // a folder brings its files
    EXPECT_THROW(in.check(d / "seq/f0.png"), ValueError);
    EXPECT_THROW(in.check(d / "seq/../seq/./f1.png"), ValueError);
    EXPECT_THROW(in.check(d / "link.png"), ValueError);  // through a symbolic link
    EXPECT_THROW(in.check(d / "hard.png"), ValueError);  // a hard link is the same inode
    EXPECT_NO_THROW(in.check(d / "seq/f3.png"));         // a new file beside them is fine
    EXPECT_NO_THROW(in.check(d / "other.png"));
    // A path that does not exist yet but names an input that will (by spelling).
    InputSet later;
    later.add(d / "new/x.exr");
    EXPECT_THROW(later.check(d / "new/./x.exr"), ValueError);
    const std::string m = messageOf([&] { in.check(d / "link.png"); });
    EXPECT_NE(m.find("would overwrite the input"), std::string::npos) << m;
}
