#include <cubist/analysis/cache.h>
#include <cubist/core/error.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/io.h>
#include <cubist/volume/vdb.h>

#include "color_fixtures.h"
#include "test_support.h"

#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>

using namespace cubist;
using namespace cubist::analysis;
namespace fs = std::filesystem;

namespace {
struct Fixture {
    test::TempDir dir;
    std::string path = dir / "clip.vdb";
    Fixture()
    {
        auto c = test::greyVideo(24, 16, 6, [](double x, double y, double t) { return x >= 8 + t ? 0.8 : 0.2 + 0.01 * y; });
        volume::saveVdb(c, path);
    }
    volume::Cube load() const { return volume::loadCube(path); }
};
} // namespace

TEST(Cache, ReusesOnlyWhatMatchesAndComputesOnlyWhatIsAsked)
{
    Fixture f;
    AnalysisRequest r;
    r.importance = true;
    auto c1 = f.load();
    auto rep = ensureFields(c1, f.path, r);
    EXPECT_EQ(rep.computed, std::vector<std::string>{"importance"});
    EXPECT_FALSE(c1.hasField(kOrientationField)); // not asked, not computed
    EXPECT_FALSE(c1.hasField(kFlowField));
    EXPECT_TRUE(fs::exists(cacheDir(f.path) + "/importance.vdb"));

    auto c2 = f.load();
    rep = ensureFields(c2, f.path, r);
    EXPECT_EQ(rep.reused, std::vector<std::string>{"importance"});
    EXPECT_TRUE(rep.computed.empty());
    std::vector<float> a, b;
    volume::readFrame(c1, kImportanceField, 3, a);
    volume::readFrame(c2, kImportanceField, 3, b);
    EXPECT_EQ(a, b);

    // Another parameter: recomputed, with a note saying why.
    r.fields.spatialSigma = 3.5;
    auto c3 = f.load();
    rep = ensureFields(c3, f.path, r);
    EXPECT_EQ(rep.computed, std::vector<std::string>{"importance"});
    ASSERT_EQ(rep.notes.size(), 1u);
    EXPECT_NE(rep.notes[0].find("other parameters"), std::string::npos);
    volume::readFrame(c3, kImportanceField, 3, b);
    EXPECT_NE(a, b);
}

TEST(Cache, ChangedInputIsNeverServedStale)
{
    Fixture f;
    AnalysisRequest r;
    r.orientation = true;
    auto c = f.load();
    ensureFields(c, f.path, r);
    // Rewrite the input with other content: its size/mtime change, the key with them.
    auto other = test::greyVideo(24, 16, 6, [](double x, double, double) { return 0.01 * x * x; });
    fs::remove(f.path);
    volume::saveVdb(other, f.path);
    fs::last_write_time(f.path, fs::last_write_time(f.path) + std::chrono::seconds(5));
    auto c2 = f.load();
    const auto rep = ensureFields(c2, f.path, r);
    EXPECT_EQ(rep.computed, std::vector<std::string>{"orientation"});
}

TEST(Cache, TruncatedCacheIsRecomputed)
{
    Fixture f;
    AnalysisRequest r;
    r.flow = true;
    auto c = f.load();
    ensureFields(c, f.path, r);
    const std::string file = cacheDir(f.path) + "/flow.vdb";
    fs::resize_file(file, fs::file_size(file) / 2);
    auto c2 = f.load();
    const auto rep = ensureFields(c2, f.path, r);
    EXPECT_EQ(rep.computed, std::vector<std::string>{"flow"});
    ASSERT_FALSE(rep.notes.empty());
    EXPECT_NE(rep.notes[0].find("flow.vdb"), std::string::npos) << rep.notes[0];
    EXPECT_TRUE(c2.hasField(kFlowField));
    // and the cache is whole again
    auto c3 = f.load();
    EXPECT_EQ(ensureFields(c3, f.path, r).reused, std::vector<std::string>{"flow"});
}

TEST(Cache, FieldListParsing)
{
    const auto r = parseFieldList("importance,flow");
    EXPECT_TRUE(r.importance);
    EXPECT_FALSE(r.orientation);
    EXPECT_TRUE(r.flow);
    EXPECT_THROW(parseFieldList("importance,colour"), ValueError);
    const auto all = parseFieldList("all");
    EXPECT_TRUE(all.importance && all.orientation && all.flow);
}
