// The light half of `cubist` (issue 16 item 4, apps/cubist/main.cpp): `cubist info` of a .vdb
// header (or a .cbs) and `cubist cache` are run by the executable itself, which loads none of
// VTK, OpenCV, OpenGL and OpenEXR, nor libcubist_commands.so; every other command line loads
// that library, and a broken one is a one-line error. The dynamic loader itself says what it
// opens (LD_DEBUG=files to LD_DEBUG_OUTPUT: stderr stays the command's).
#include "test_support.h"

#include <filesystem>
#include <gtest/gtest.h>
#include <sys/wait.h>

namespace fs = std::filesystem;
using namespace cubist;
using test::runCubist;

namespace {

std::string quote(const std::string& s)
{
    std::string q = "'";
    for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
}

struct Traced {
    test::RunResult run;
    std::string loaded; ///< the loader's LD_DEBUG=files lines, every process's
};

/// Runs `exe args` with the dynamic loader's file log on.
Traced traced(const std::string& exe, const std::vector<std::string>& args)
{
    test::TempDir d;
    std::string cmd = "env CUBIST_PROGRESS=0 LD_DEBUG=files LD_DEBUG_OUTPUT=" + quote(d / "ld") + " " + quote(exe);
    for (const auto& a : args) cmd += " " + quote(a);
    cmd += " >" + quote(d / "out") + " 2>" + quote(d / "err") + " </dev/null";
    const int raw = std::system(cmd.c_str());
    Traced t;
    t.run.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : 128 + WTERMSIG(raw);
    t.run.out = test::slurp(d / "out");
    t.run.err = test::slurp(d / "err");
    for (const auto& f : test::listFiles(d.path()))
        if (fs::path(f).filename().string().rfind("ld.", 0) == 0) t.loaded += test::slurp(f);
    return t;
}

/// The heavy libraries a light run must not open (file names as the loader logs them).
const char* const kHeavy[] = {"libvtk", "libopencv", "libOpenEXR", "libOpenGL", "libEGL", "libGLX", "libX11",
                              "libcubist_commands"};

std::string cube(const test::TempDir& d)
{
    const std::string vdb = d / "square.vdb";
    const auto r = runCubist({"ingest", test::sourcePath("data-samples/moving_square"), "-o", vdb});
    EXPECT_EQ(r.status, 0) << r.err;
    return vdb;
}

} // namespace

TEST(Cli, LightInfoOpensNoHeavyLibrary)
{
    test::TempDir d;
    const std::string vdb = cube(d);
    const auto t = traced(CUBIST_EXE, {"info", vdb});
    ASSERT_EQ(t.run.status, 0) << t.run.err;
    EXPECT_NE(t.run.out.find("fields\n"), std::string::npos) << t.run.out;
    EXPECT_EQ(t.run.err, "");
    // The trace is the loader's (it opened OpenVDB), so what it does not name was not opened.
    ASSERT_NE(t.loaded.find("libopenvdb"), std::string::npos) << t.loaded.substr(0, 2000);
    for (const char* lib : kHeavy) EXPECT_EQ(t.loaded.find(lib), std::string::npos) << lib << " opened by info";
    // `cubist cache` is the light half's too.
    const auto c = traced(CUBIST_EXE, {"cache", "list", vdb});
    ASSERT_EQ(c.run.status, 0) << c.run.err;
    ASSERT_NE(c.loaded.find("libopenvdb"), std::string::npos);
    for (const char* lib : kHeavy) EXPECT_EQ(c.loaded.find(lib), std::string::npos) << lib << " opened by cache list";

    // The light half's errors are the same one line (its code is the heavy half's).
    const auto missing = traced(CUBIST_EXE, {"info", d / "none.vdb"});
    test::expectErrorLine(missing.run, {"none.vdb", "no such file"});
    EXPECT_EQ(missing.loaded.find("libcubist_commands"), std::string::npos);
    test::spit(d / "bad.vdb", "not a vdb");
    const auto bad = traced(CUBIST_EXE, {"info", d / "bad.vdb"});
    test::expectErrorLine(bad.run, {"bad.vdb"});
    EXPECT_EQ(bad.loaded.find("libcubist_commands"), std::string::npos);
}

TEST(Cli, HeavyCommandsLoadTheCommandsLibrary)
{
    test::TempDir d;
    const std::string vdb = cube(d);
    // Another subcommand, and --help, are the heavy half's.
    auto t = traced(CUBIST_EXE, {"slice", vdb, "--time", "2", "-o", d / "t.png"});
    ASSERT_EQ(t.run.status, 0) << t.run.err;
    EXPECT_TRUE(fs::exists(d / "t.png"));
    EXPECT_NE(t.loaded.find("libcubist_commands"), std::string::npos);
    EXPECT_NE(t.loaded.find("libvtk"), std::string::npos);
    t = traced(CUBIST_EXE, {"info", "--help"});
    EXPECT_EQ(t.run.status, 0) << t.run.err;
    EXPECT_NE(t.run.out.find("--resample"), std::string::npos) << t.run.out;
    EXPECT_NE(t.loaded.find("libcubist_commands"), std::string::npos);
    // info of a cube whose cache holds derived fields: their keys are the heavy half's.
    const auto a = runCubist({"analyze", vdb, "--fields", "importance"});
    ASSERT_EQ(a.status, 0) << a.err;
    t = traced(CUBIST_EXE, {"info", vdb});
    ASSERT_EQ(t.run.status, 0) << t.run.err;
    EXPECT_NE(t.run.out.find("derived (cached in"), std::string::npos) << t.run.out;
    EXPECT_NE(t.run.out.find("[current]"), std::string::npos) << t.run.out;
    EXPECT_NE(t.loaded.find("libcubist_commands"), std::string::npos);
}

TEST(Cli, BrokenCommandsLibraryIsOneLine)
{
    // A copy of the executable beside a library that is not one: heavy commands fail with the
    // one error line (no crash, no loader message); the light info still works.
    test::TempDir d;
    const std::string vdb = cube(d);
    const std::string exe = d / "cubist";
    fs::copy_file(CUBIST_EXE, exe);
    test::spit(d / "libcubist_commands.so", "not a shared library\n");
    const auto heavy = traced(exe, {"slice", vdb, "--time", "2", "-o", d / "t.png"});
    test::expectErrorLine(heavy.run, {d / "libcubist_commands.so", "cannot load cubist's commands"});
    EXPECT_FALSE(fs::exists(d / "t.png"));
    const auto help = traced(exe, {"--help"});
    test::expectErrorLine(help.run, {"libcubist_commands.so"});
    const auto light = traced(exe, {"info", vdb});
    EXPECT_EQ(light.run.status, 0) << light.run.err;
    EXPECT_NE(light.run.out.find("fields\n"), std::string::npos) << light.run.out;
}
