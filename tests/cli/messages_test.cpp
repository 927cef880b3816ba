// Issue 11: library errors name the option as the library knows it (LoadOptions::frames,
// SliceOptions::interp, ...), never a command-line flag; the cubist command translates them
// (apps/cubist/cli_words.cpp, applied by main() to every error line) so that its user still
// reads the flag, in the words the CLI printed before.
#include "cli_words.h"

#include <cubist/analysis/cache.h>
#include <cubist/analysis/flow.h>
#include <cubist/core/error.h>
#include <cubist/core/image.h>
#include <cubist/core/memory.h>
#include <cubist/core/text.h>
#include <cubist/growth/grower.h>
#include <cubist/output/writers.h>
#include <cubist/pipeline/scene_builder.h>
#include <cubist/style/styles.h>
#include <cubist/volume/io.h>
#include <cubist/volume/precheck.h>
#include <cubist/volume/slice.h>

#include "test_support.h"

#include <fstream>
#include <functional>
#include <gtest/gtest.h>
#include <map>
#include <regex>

using namespace cubist;
using app::inCliWords;

namespace {

/// Every translation, written out here independently of the table it checks.
const std::map<std::string, std::string> kExpected = {
    {"GrowOptions::separation", "--separation"},
    {"GrowOptions::minSeparation", "--min-separation"},
    {"GrowOptions::step", "--step"},
    {"GrowOptions::minFrames", "the recipe's min_frames"},
    {"GrowOptions::field", "--field"},
    {"GrowOptions::integrator", "--integrator"},
    {"makeWorms spacing", "--spacing"},
    {"KdTreeOptions::depth", "--depth"},
    {"KdTreeOptions::slabHalfWidth", "--slab"},
    {"KdTreeOptions::spacing", "--spacing"},
    {"shardSolids spacing", "--spacing"},
    {"FlowOptions::method", "--flow"},
    {"FlowOptions::confidence", "--flow-confidence"},
    {"FlowOptions::noiseLevel", "--flow-noise"},
    {"FlowOptions::eps", "--eps"},
    {"analysis::parseFieldList(list)", "--fields"},
    {"setMemoryLimit", "--max-memory"},
    {"WriteOptions::exrHalf = false", "--float"},
    {"VdbWriteOptions::half", "--half"},
    {"VdbWriteOptions::half = false", "no --half"},
    {"LoadOptions::frames", "--frames"},
    {"LoadOptions::scale", "--scale"},
    {"LoadOptions::resample", "--resample"},
    {"LoadOptions::plot3dQ", "--q"},
    {"LoadOptions::spacing", "--spacing"},
    {"LoadOptions::raw", "--raw-shape and --raw-type"},
    {"RawLayout::type", "--raw-type"},
    {"RawLayout::shape", "--raw-shape"},
    {"RawLayout::headerBytes", "--raw-header"},
    {"SliceOptions::interp", "--sample"},
    {"the options' field", "--field"},
    {"PlaneSpec::time", "--time"},
    {"ShardParams::lines", "--lines LINES.json, shards.lines"},
    {"SceneRequest::solids", "--solids"},
    {"SceneRequest::solids of kind shards", "--solids from cubist grow --kind shards"},
    {"pipeline::buildWorms", "cubist grow --kind worms"},
    {"pipeline::buildWorms with", "cubist grow"},
    {"WormRecipe::orientation", "--orientation"},
    {"WormRecipe::density", "--density importance"},
    {"pipeline::buildKdTree", "cubist grow --kind kdtree"},
    {"analysis::ensureFieldsStreamed chunkFrames", "--chunk-frames"},
};

/// The message `f` throws (a failure where it throws nothing).
std::string messageOf(const std::function<void()>& f)
{
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    ADD_FAILURE() << "no error thrown";
    return "";
}

/// A library message names `option` and no flag; the CLI's words for it contain `cli`.
void expectNamed(const std::string& message, const std::string& option, const std::string& cli)
{
    EXPECT_NE(message.find(option), std::string::npos) << "'" << option << "' not in: " << message;
    EXPECT_FALSE(std::regex_search(message, std::regex("--[a-z]"))) << "a flag in a library message: " << message;
    const std::string words = inCliWords(message);
    EXPECT_NE(words.find(cli), std::string::npos) << "'" << cli << "' not in: " << words;
}

} // namespace

TEST(CliWords, EveryLibraryNameBecomesItsFlag)
{
    std::map<std::string, std::string> table;
    for (const auto& [name, flag] : app::cliWordTable()) {
        EXPECT_TRUE(table.emplace(name, flag).second) << name << " is in the table twice";
        EXPECT_TRUE(kExpected.count(name)) << name << " -> " << flag << " is not checked here";
    }
    for (const auto& [name, flag] : kExpected) {
        ASSERT_TRUE(table.count(name)) << name << " is missing from the table";
        EXPECT_EQ(table.at(name), flag) << name;
        EXPECT_EQ(inCliWords(name), flag) << name;
        // in a message, with text either side
        EXPECT_EQ(inCliWords("f.vdb: " + name + " 3 is outside (0, 4]"), "f.vdb: " + flag + " 3 is outside (0, 4]");
        EXPECT_EQ(inCliWords("(" + name + ")"), "(" + flag + ")");
    }
}

TEST(CliWords, OnlyWholeNamesLongestFirst)
{
    // inside a longer identifier, or qualified by another scope: not the option
    for (const std::string s : {"GrowOptions::steps 2", "xGrowOptions::step 2", "solids::KdTreeOptions::depth 3",
                                "LoadOptions::frames_total", "setMemoryLimitNow", "RawLayout::typeName"})
        EXPECT_EQ(inCliWords(s), s);
    // where two names start at one place, the longer is the one meant
    EXPECT_EQ(inCliWords("or VdbWriteOptions::half = false for 32-bit float"), "or no --half for 32-bit float");
    EXPECT_EQ(inCliWords("VdbWriteOptions::half cannot store"), "--half cannot store");
    EXPECT_EQ(inCliWords("(pipeline::buildWorms with WormRecipe::density)"), "(cubist grow --density importance)");
    EXPECT_EQ(inCliWords("from pipeline::buildWorms)"), "from cubist grow --kind worms)");
    // every occurrence, and the rest of the line untouched
    EXPECT_EQ(inCliWords("a: LoadOptions::frames 1:2 and LoadOptions::frames 3:4"), "a: --frames 1:2 and --frames 3:4");
    EXPECT_EQ(inCliWords("nothing to translate: shards.lines = 3"), "nothing to translate: shards.lines = 3");
    EXPECT_EQ(inCliWords(""), "");
}

TEST(LibraryMessages, NameTheOptionNotAFlag)
{
    test::TempDir d;
    expectNamed(messageOf([] { analysis::parseFlowMethod("lk"); }), "FlowOptions::method",
                "--flow 'lk': expected dis, farneback or isodensity");
    expectNamed(messageOf([] { analysis::parseFieldList("importance,colour"); }), "analysis::parseFieldList(list)",
                "--fields 'colour': expected importance, orientation, flow or all");
    expectNamed(messageOf([] { analysis::ensureFieldsStreamed("never-read.vdb", analysis::parseFieldList("all"), 12); }),
                "analysis::ensureFieldsStreamed chunkFrames", "--chunk-frames 12: expected a multiple of 8");
    expectNamed(messageOf([] { growth::parseIntegrator("rk3"); }), "GrowOptions::integrator",
                "--integrator 'rk3': expected euler, rk2 or rk4");
    expectNamed(messageOf([] { volume::parseInterp("bicubic"); }), "SliceOptions::interp",
                "--sample 'bicubic': expected nearest, linear or cubic");
    expectNamed(messageOf([] { checkMemory(1e31, "a test cube"); }), "setMemoryLimit",
                "(set --max-memory or CUBIST_MAX_MEMORY to allow it)");
    // the core parsers name what the caller says they parse; by default no flag
    for (const auto& m : {messageOf([] { parseFrameRange("7:3"); }), messageOf([] { parseSize("640"); }),
                          messageOf([] { parseMemorySize("4X"); })})
        EXPECT_FALSE(std::regex_search(m, std::regex("--[a-z]"))) << m;
    EXPECT_EQ(messageOf([] { parseFrameRange("7:3", "--frames"); }), "--frames 7:3: last frame is before the first");

    const std::string square = test::sourcePath("data-samples/moving_square");
    volume::LoadOptions scaled;
    scaled.scale = 5;
    expectNamed(messageOf([&] { volume::loadCube(square, scaled); }), "LoadOptions::scale",
                "moving_square: --scale 5.000000 is outside (0, 4]");
    volume::LoadOptions late;
    late.frames = parseFrameRange("3:99");
    expectNamed(messageOf([&] { volume::loadCube(square, late); }), "LoadOptions::frames",
                "moving_square: --frames 3:99 is out of range; the source has frames 0:15");
    volume::LoadOptions mriScaled;
    mriScaled.scale = 2;
    expectNamed(messageOf([&] { volume::loadCube(test::sourcePath("data-samples/mri_head/HeadMRVolume.mhd"), mriScaled); }),
                "LoadOptions::scale", "HeadMRVolume.mhd: --scale applies to videos and image sequences");

    // raw samples: their layout
    test::spit(d / "s.raw", std::string(64, '\0'));
    expectNamed(messageOf([&] { volume::loadCube(d / "s.raw"); }), "LoadOptions::raw",
                "s.raw: raw input needs --raw-shape and --raw-type");
    volume::RawLayout L;
    L.shape = {4, 4, 4};
    L.type = "uint7";
    expectNamed(messageOf([&] { volume::checkRawLayout(L, 64, "s.raw"); }), "RawLayout::type",
                "s.raw: --raw-type 'uint7' is not one of");
    L.type = "uint8";
    L.shape = {0, 4, 4};
    expectNamed(messageOf([&] { volume::checkRawLayout(L, 64, "s.raw"); }), "RawLayout::shape",
                "s.raw: --raw-shape 0x4x4: each size must be");
    L.shape = {4, 4, 4};
    L.headerBytes = -1;
    expectNamed(messageOf([&] { volume::checkRawLayout(L, 64, "s.raw"); }), "RawLayout::headerBytes",
                "s.raw: --raw-header -1 is negative");
    L.headerBytes = 0;
    expectNamed(messageOf([&] { volume::checkRawLayout(L, 10, "s.raw"); }), "RawLayout::shape",
                "s.raw: holds 10 bytes; --raw-shape 4x4x4 of uint8 needs 64");

    // half EXR beyond its range
    Image img(1, 1, {"R", "G", "B"});
    img.data = {1e6f, 0, 0};
    expectNamed(messageOf([&] { output::writeExr(img, d / "x.exr", true); }), "WriteOptions::exrHalf = false",
                "(expected --float for 32-bit EXR)");

    // where a style's solids and lines come from
    style::StyleParams shards;
    ASSERT_TRUE(style::styleKindOf("shards", shards.style));
    pipeline::SceneRequest req;
    req.input = square;
    expectNamed(messageOf([&] { pipeline::buildScene(shards, req); }), "SceneRequest::solids of kind shards",
                "shards style: no cutting lines (give --lines LINES.json, shards.lines, or --solids from cubist grow "
                "--kind shards)");
    style::StyleParams voronoi;
    ASSERT_TRUE(style::styleKindOf("voronoi", voronoi.style));
    const std::vector<solids::Solid> none;
    style::Scene scene;
    scene.width = scene.height = 16;
    scene.depth = 4;
    scene.solids = &none;
    expectNamed(messageOf([&] { style::makeStyle(voronoi, scene); }), "pipeline::buildWorms",
                "voronoi style: zero solids (expected worm solids from cubist grow --kind worms)");
}

// The command line shows the flags, in the words it printed before the library changed.
TEST(LibraryMessages, TheCommandLineSaysTheFlag)
{
    test::TempDir d;
    const std::string square = test::sourcePath("data-samples/moving_square");
    test::expectErrorLine(test::runCubist({"ingest", square, "--scale", "5", "-o", d / "c.vdb"}),
                          {"moving_square: --scale 5.000000 is outside (0, 4]"});
    test::expectErrorLine(test::runCubist({"ingest", square, "--frames", "3:99", "-o", d / "c.vdb"}),
                          {"moving_square: --frames 3:99 is out of range"});
    test::expectErrorLine(test::runCubist({"analyze", square, "--flow", "lk"}), {"--flow 'lk': expected dis, farneback or isodensity"});
    test::expectErrorLine(test::runCubist({"analyze", square, "--fields", "colour"}),
                          {"--fields 'colour': expected importance, orientation, flow or all"});
    test::expectErrorLine(test::runCubist({"slice", square, "--time", "1", "--sample", "bicubic", "-o", d / "s.png"}),
                          {"--sample 'bicubic': expected nearest, linear or cubic"});
    test::expectErrorLine(test::runCubist({"--max-memory", "1M", "ingest", square, "--scale", "4", "-o", d / "m.vdb"}),
                          {"(set --max-memory or CUBIST_MAX_MEMORY to allow it)"});
    test::spit(d / "s.raw", std::string(64, '\0'));
    test::expectErrorLine(test::runCubist({"ingest", d / "s.raw", "-o", d / "r.vdb"}),
                          {"s.raw: raw input needs --raw-shape and --raw-type"});
    test::expectErrorLine(test::runCubist({"ingest", d / "s.raw", "--raw-shape", "4x4x4", "--raw-type", "uint7", "-o", d / "r.vdb"}),
                          {"s.raw: --raw-type 'uint7' is not one of"});
    test::expectErrorLine(test::runCubist({"render", "--style", "shards", square, "-o", d / "out"}),
                          {"shards style: no cutting lines (give --lines LINES.json, shards.lines, or --solids from "
                           "cubist grow --kind shards)"});
    EXPECT_TRUE(test::listFiles(d.path()) == std::vector<std::string>{d / "s.raw"});
}
