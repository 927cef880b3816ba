#include <cubist/analysis/cache.h>
#include <cubist/analysis/scalar_importance.h>
#include <cubist/core/error.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/io.h>
#include <cubist/volume/vdb.h>

#include "color_fixtures.h"
#include "cube_fixtures.h"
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
    EXPECT_TRUE(fs::exists(cacheFileOf(c1, f.path, "importance", r)));

    auto c2 = f.load();
    rep = ensureFields(c2, f.path, r);
    EXPECT_EQ(rep.reused, std::vector<std::string>{"importance"});
    EXPECT_TRUE(rep.computed.empty());
    std::vector<float> a, b;
    volume::readFrame(c1, kImportanceField, 3, a);
    volume::readFrame(c2, kImportanceField, 3, b);
    EXPECT_EQ(a, b);

    // Another parameter: another variant (its own file), computed; the first one stays and
    // still hits. (A stale file under a variant's name: CacheVariants.AStaleKey...)
    const AnalysisRequest first = r;
    r.fields.spatialSigma = 3.5;
    auto c3 = f.load();
    rep = ensureFields(c3, f.path, r);
    EXPECT_EQ(rep.computed, std::vector<std::string>{"importance"});
    EXPECT_TRUE(rep.notes.empty()) << rep.notes.front();
    EXPECT_NE(cacheFileOf(c3, f.path, "importance", r), cacheFileOf(c3, f.path, "importance", first));
    volume::readFrame(c3, kImportanceField, 3, b);
    EXPECT_NE(a, b);
    auto c4 = f.load();
    EXPECT_EQ(ensureFields(c4, f.path, first).reused, std::vector<std::string>{"importance"});
    volume::readFrame(c4, kImportanceField, 3, b);
    EXPECT_EQ(a, b);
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
    const std::string file = cacheFileOf(c, f.path, "flow", r);
    fs::resize_file(file, fs::file_size(file) / 2);
    auto c2 = f.load();
    const auto rep = ensureFields(c2, f.path, r);
    EXPECT_EQ(rep.computed, std::vector<std::string>{"flow"});
    ASSERT_FALSE(rep.notes.empty());
    EXPECT_NE(rep.notes[0].find(fs::path(file).filename().string()), std::string::npos) << rep.notes[0];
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

// ---- Variants side by side (issue 14's leftovers): GROUP-<16 hex>.vdb per field and method ----

namespace {
/// A scalar volume of two float fields, Density and Temperature, saved as a .vdb.
struct Volume {
    test::TempDir dir;
    std::string path = dir / "vol.vdb";
    Volume()
    {
        auto c = test::analyticCube(20, 16, 8, [](double x, double y, double z) {
            return std::sqrt((x - 9.5) * (x - 9.5) + (y - 7.5) * (y - 7.5) + (z + 6) * (z + 6));
        }, "Density");
        const auto t = test::analyticCube(20, 16, 8, [](double x, double y, double z) { return 0.3 * x * y + z; }, "Temperature");
        volume::setGrid(c, volume::findGrid(t, "Temperature"));
        volume::saveVdb(c, path);
    }
    volume::Cube load() const { return volume::loadCube(path); }
};

AnalysisRequest flowOf(FlowMethod m)
{
    AnalysisRequest r;
    r.flow = true;
    r.flowOptions.method = m;
    r.flowOptions.field = "Density";
    return r;
}

AnalysisRequest importanceOf(const std::string& field)
{
    AnalysisRequest r;
    r.importance = true;
    r.fields.field = field;
    return r;
}

std::vector<std::string> vdbFiles(const std::string& dir)
{
    std::vector<std::string> out;
    for (const auto& e : fs::directory_iterator(dir))
        if (e.path().extension() == ".vdb") out.push_back(e.path().filename().string());
    std::sort(out.begin(), out.end());
    return out;
}

std::vector<float> frameOf(const volume::Cube& c, const std::string& field, int t)
{
    std::vector<float> v;
    volume::readFrame(c, field, t, v);
    return v;
}
} // namespace

TEST(CacheVariants, AlternatingTwoFlowsHitsEachOnTheSecondRound)
{
    Volume v;
    const auto dis = flowOf(FlowMethod::Dis), iso = flowOf(FlowMethod::IsoDensity);
    std::vector<float> first[2];
    for (int round = 0; round < 2; ++round) {
        int i = 0;
        for (const auto& r : {dis, iso}) {
            SCOPED_TRACE("round " + std::to_string(round) + ", " + toString(r.flowOptions.method));
            auto c = v.load();
            const auto rep = ensureFields(c, v.path, r);
            if (round == 0) {
                EXPECT_EQ(rep.computed, std::vector<std::string>{"flow"});
                first[i] = frameOf(c, kFlowField, 3);
            } else {
                EXPECT_EQ(rep.reused, std::vector<std::string>{"flow"}); // not recomputed
                EXPECT_TRUE(rep.computed.empty());
                EXPECT_TRUE(rep.notes.empty()) << rep.notes.front();
                EXPECT_EQ(frameOf(c, kFlowField, 3), first[i]); // its own flow, not the other's
                EXPECT_TRUE(cacheHits(v.path, r)); // and decided from headers too
            }
            ++i;
        }
    }
    EXPECT_NE(first[0], first[1]) << "the two methods' flows should differ";
    // two files, each its own variant's name
    auto c = v.load();
    const std::string a = fs::path(cacheFileOf(c, v.path, "flow", dis)).filename().string();
    const std::string b = fs::path(cacheFileOf(c, v.path, "flow", iso)).filename().string();
    EXPECT_NE(a, b);
    EXPECT_EQ(vdbFiles(cacheDir(v.path)), (std::vector<std::string>{std::min(a, b), std::max(a, b)}));
    for (const auto& n : {a, b}) {
        EXPECT_TRUE(isCacheFileName(n)) << n;
        EXPECT_EQ(n.rfind("flow-", 0), 0u) << n;
        EXPECT_EQ(n.size(), std::string("flow-0123456789abcdef.vdb").size()) << n;
    }
    // `cubist info`'s listing: both, neither an older cubist's
    const auto listed = listCache(v.path);
    ASSERT_EQ(listed.size(), 2u);
    for (const auto& g : listed) {
        EXPECT_EQ(g.group, "flow");
        EXPECT_FALSE(g.legacy);
        EXPECT_EQ(g.key, cacheKey(c, v.path, "flow", requestFromParams(g.params))) << g.params;
    }
}

TEST(CacheVariants, TwoFieldsImportanceAndAFrameWindowLiveSideBySide)
{
    Volume v;
    std::vector<float> first[2];
    for (int round = 0; round < 2; ++round) {
        int i = 0;
        for (const char* field : {"Density", "Temperature"}) {
            SCOPED_TRACE(std::string(field) + ", round " + std::to_string(round));
            auto c = v.load();
            const auto rep = ensureFields(c, v.path, importanceOf(field));
            EXPECT_EQ(round == 0 ? rep.computed : rep.reused, std::vector<std::string>{"importance"});
            if (round == 0) first[i] = frameOf(c, kImportanceField, 4);
            else EXPECT_EQ(frameOf(c, kImportanceField, 4), first[i]);
            ++i;
        }
    }
    EXPECT_NE(first[0], first[1]);
    // A window of the frames (frames 2..5): keys and a file of its own, beside the whole's.
    volume::LoadOptions lo;
    lo.frames = {2, 5};
    for (int round = 0; round < 2; ++round) {
        auto part = volume::loadCube(v.path, lo);
        ASSERT_EQ(part.info.depth, 4);
        const auto rep = ensureFields(part, v.path, importanceOf("Density"));
        EXPECT_EQ(round == 0 ? rep.computed : rep.reused, std::vector<std::string>{"importance"}) << round;
        auto whole = v.load();
        EXPECT_EQ(ensureFields(whole, v.path, importanceOf("Density")).reused, std::vector<std::string>{"importance"});
    }
    EXPECT_EQ(vdbFiles(cacheDir(v.path)).size(), 3u);
}

TEST(CacheVariants, AFieldsImportanceIsCachedUnderItsOwnGridName)
{
    Volume v;
    const std::string grid = "importance.Density";
    auto c1 = v.load();
    auto rep = ensureImportanceOf(c1, v.path, "Density", grid);
    EXPECT_EQ(rep.computed, std::vector<std::string>{"importance"});
    EXPECT_FALSE(c1.hasField(kImportanceField)) << "only the grid asked for";
    // the very values of scalarImportance
    const auto direct = scalarImportance(v.load(), "Density");
    const std::size_t plane = 20 * 16;
    for (int t = 0; t < 8; ++t)
        EXPECT_EQ(frameOf(c1, grid, t), std::vector<float>(direct.begin() + std::ptrdiff_t(plane * t),
                                                           direct.begin() + std::ptrdiff_t(plane * (t + 1))))
            << t;
    const std::string file = cacheFileOf(c1, v.path, "importance", importanceOf("Density"));
    ASSERT_TRUE(fs::is_regular_file(file));
    const auto written = fs::last_write_time(file);
    // a second run reads it: not written again, the same values, under the grid asked for
    auto c2 = v.load();
    rep = ensureImportanceOf(c2, v.path, "Density", grid);
    EXPECT_EQ(rep.reused, std::vector<std::string>{"importance"});
    EXPECT_TRUE(rep.computed.empty());
    EXPECT_EQ(fs::last_write_time(file), written);
    EXPECT_FALSE(c2.hasField(kImportanceField));
    EXPECT_EQ(frameOf(c2, grid, 5), frameOf(c1, grid, 5));
    // the same file as `cubist analyze --fields importance --field Density`: it hits too
    auto c3 = v.load();
    EXPECT_EQ(ensureFields(c3, v.path, importanceOf("Density")).reused, std::vector<std::string>{"importance"});
    EXPECT_EQ(frameOf(c3, kImportanceField, 5), frameOf(c1, grid, 5));
    // other options: another variant, computed
    FieldOptions wide;
    wide.spatialSigma = 3;
    auto c4 = v.load();
    EXPECT_EQ(ensureImportanceOf(c4, v.path, "Density", grid, wide).computed, std::vector<std::string>{"importance"});
    EXPECT_NE(frameOf(c4, grid, 5), frameOf(c1, grid, 5));
    EXPECT_EQ(vdbFiles(cacheDir(v.path)).size(), 2u);
    // a field the cube lacks is named
    auto c5 = v.load();
    try {
        ensureImportanceOf(c5, v.path, "Pressure", "importance.Pressure");
        ADD_FAILURE() << "no error for a missing field";
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("Pressure"), std::string::npos) << e.what();
    }
}

TEST(CacheVariants, AStaleKeyUnderAVariantsNameIsRecomputed)
{
    Volume v;
    const auto dis = flowOf(FlowMethod::Dis), iso = flowOf(FlowMethod::IsoDensity);
    auto c = v.load();
    ensureFields(c, v.path, dis);
    ensureFields(c, v.path, iso);
    const std::string disFile = cacheFileOf(c, v.path, "flow", dis), isoFile = cacheFileOf(c, v.path, "flow", iso);
    // the iso-density file under DIS's name: a file whose key is not DIS's
    fs::copy_file(isoFile, disFile, fs::copy_options::overwrite_existing);
    EXPECT_FALSE(cacheHits(v.path, dis));
    auto c2 = v.load();
    const auto rep = ensureFields(c2, v.path, dis);
    EXPECT_EQ(rep.computed, std::vector<std::string>{"flow"});
    ASSERT_EQ(rep.notes.size(), 1u);
    EXPECT_NE(rep.notes[0].find(disFile), std::string::npos) << rep.notes[0];
    EXPECT_NE(rep.notes[0].find("other parameters or input"), std::string::npos) << rep.notes[0];
    auto fresh = v.load();
    computeFlow(fresh, dis.flowOptions);
    EXPECT_EQ(frameOf(c2, kFlowField, 2), frameOf(fresh, kFlowField, 2)) << "DIS's flow, not iso-density's";
    auto c3 = v.load();
    EXPECT_EQ(ensureFields(c3, v.path, dis).reused, std::vector<std::string>{"flow"}); // replaced
    auto c4 = v.load();
    EXPECT_EQ(ensureFields(c4, v.path, iso).reused, std::vector<std::string>{"flow"}); // untouched
}

TEST(CacheVariants, AnOlderCubistsPlainNameIsNeverReadAndGoesAtTheNextWrite)
{
    Volume v;
    const auto r = importanceOf("Density");
    auto c = v.load();
    ensureFields(c, v.path, r);
    const std::string file = cacheFileOf(c, v.path, "importance", r);
    const std::string dir = cacheDir(v.path);
    // what the previous binary wrote: importance.vdb, with this very key inside
    fs::rename(file, dir + "/importance.vdb");
    test::spit(dir + "/orientation.vdb", "an older orientation, not even readable");
    EXPECT_FALSE(cacheHits(v.path, r)) << "a plain name is not a hit";
    EXPECT_TRUE(hasCachedFields(v.path));
    {
        const auto listed = listCache(v.path);
        ASSERT_EQ(listed.size(), 2u);
        EXPECT_TRUE(listed[0].legacy && listed[1].legacy);
    }
    // recognised as cubist's: listed, cleared and evicted as before
    EXPECT_TRUE(isCacheFileName("importance.vdb"));
    EXPECT_EQ(inspectCacheFolder(dir).files.size(), 3u); // the tag and the two
    auto c2 = v.load();
    const auto rep = ensureFields(c2, v.path, r);
    EXPECT_EQ(rep.computed, std::vector<std::string>{"importance"}) << "read from the plain name";
    EXPECT_TRUE(fs::is_regular_file(file));
    EXPECT_FALSE(fs::exists(dir + "/importance.vdb")) << "the group's plain file is removed when its variant is written";
    ASSERT_EQ(rep.notes.size(), 1u);
    EXPECT_NE(rep.notes[0].find(dir + "/importance.vdb"), std::string::npos) << rep.notes[0];
    EXPECT_EQ(test::slurp(dir + "/orientation.vdb"), "an older orientation, not even readable") << "another group's: kept";
    // a plain name that is a link is never removed
    fs::remove(dir + "/orientation.vdb");
    test::spit(v.dir / "mine.vdb", "mine");
    fs::create_symlink(v.dir / "mine.vdb", dir + "/importance.vdb");
    fs::remove(file);
    auto c3 = v.load();
    EXPECT_EQ(ensureFields(c3, v.path, r).computed, std::vector<std::string>{"importance"});
    EXPECT_TRUE(fs::is_symlink(dir + "/importance.vdb"));
    EXPECT_EQ(test::slurp(v.dir / "mine.vdb"), "mine");
    // no derived field in the folder: the light `cubist info`
    fs::remove(dir + "/importance.vdb");
    fs::remove(file);
    EXPECT_FALSE(hasCachedFields(v.path));
}
