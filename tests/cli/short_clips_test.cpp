// Stills and short clips (issue 12, item 4): every style renders a 1-, 2- and 5-frame input,
// and each default that had to shrink to fit says so in a note (the worms' minimum length, the
// shards and mosaic rings).
#include "test_support.h"

#include <algorithm>
#include <filesystem>
#include <gtest/gtest.h>
#include <ostream>

using namespace cubist;
using test::runCubist;
namespace fs = std::filesystem;

namespace {

/// One cutting line through the middle of a 64x48 frame, held for any clip length.
const char* kLines = R"({"lines": [{"keys": [{"frame": 0, "center": [32, 24], "direction": [0.6, 0.8]}]}]})";

struct Case {
    int frames;
    const char* style;
};

void PrintTo(const Case& c, std::ostream* os) { *os << c.style << " on " << c.frames << " frames"; }

class ShortClips : public ::testing::TestWithParam<Case> {};

} // namespace

TEST_P(ShortClips, EveryStyleRendersEveryFrame)
{
    const Case c = GetParam();
    test::TempDir d;
    const std::string input = test::writePngSequence(d / "in", 64, 48, c.frames);
    test::spit(d / "lines.json", kLines);
    const std::string out = d / "out";
    std::vector<std::string> args = {"render", input, "--style", c.style, "--layers", "id", "-o", out};
    if (std::string(c.style) == "shards") args.insert(args.end(), {"--lines", d / "lines.json"});
    const auto r = runCubist(args);
    ASSERT_EQ(r.status, 0) << c.style << " on " << c.frames << " frames: " << r.err;
    const auto files = test::listFiles(out);
    ASSERT_EQ(files.size(), std::size_t(c.frames)) << c.style << ": " << r.err;
    for (const auto& f : files) {
        int w = 0, h = 0;
        const auto id = test::readExrChannel(f, "id", w, h);
        ASSERT_EQ(w, 64);
        ASSERT_EQ(h, 48);
        // something of the style is drawn: solids cover pixels (slice has no solids)
        const auto covered = std::count_if(id.begin(), id.end(), [](float v) { return v > 0; });
        if (std::string(c.style) != "slice") EXPECT_GT(covered, 64 * 48 / 4) << c.style << " " << f;
        const auto R = test::readExrChannel(f, "R", w, h);
        const auto [lo, hi] = std::minmax_element(R.begin(), R.end());
        EXPECT_LT(*lo, *hi) << c.style << " " << f << ": a flat frame";
    }
    const std::string s = c.style;
    // the notes name what shrank, in the CLI's words
    if ((s == "paint" || s == "voronoi") && c.frames == 1)
        EXPECT_NE(r.err.find("min_frames 2 shrank to 1: the clip has 1 frame"), std::string::npos) << r.err;
    if ((s == "shards" || s == "mosaic") && c.frames < 17) {
        const std::string want = s + ".ring 8 shrank to " + std::to_string((c.frames - 1) / 2);
        EXPECT_NE(r.err.find(want), std::string::npos) << r.err;
    }
}

INSTANTIATE_TEST_SUITE_P(StillsAndShortClips, ShortClips,
                         ::testing::Values(Case{1, "paint"}, Case{1, "voronoi"}, Case{1, "shards"}, Case{1, "mosaic"},
                                           Case{1, "tiles"}, Case{1, "slice"}, Case{2, "paint"}, Case{2, "voronoi"},
                                           Case{2, "shards"}, Case{2, "mosaic"}, Case{2, "tiles"}, Case{2, "slice"},
                                           Case{5, "paint"}, Case{5, "shards"}, Case{5, "mosaic"}),
                         [](const ::testing::TestParamInfo<Case>& i) {
                             return std::string(i.param.style) + std::to_string(i.param.frames);
                         });

TEST(ShortClips, SavedParamsHoldTheShrunkRing)
{
    test::TempDir d;
    const std::string input = test::writePngSequence(d / "in", 64, 48, 3);
    const auto r = runCubist({"render", input, "--style", "mosaic", "--save-params", d / "p.json", "-o", d / "out"});
    ASSERT_EQ(r.status, 0) << r.err;
    const std::string saved = test::slurp(d / "p.json");
    EXPECT_NE(saved.find("\"ring\": 1"), std::string::npos) << saved.substr(0, 2000);
}
