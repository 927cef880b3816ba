#include <cubist/core/error.h>
#include <cubist/solids/solids_file.h>

#include "test_support.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>

using namespace cubist;
using cubist::test::slurp;
using cubist::test::spit;
using namespace cubist::solids;
namespace fs = std::filesystem;

namespace {
SolidsFile sample()
{
    SolidsFile f;
    f.metadata = "{\"kind\": \"worms\"}";
    for (int k = 0; k < 5; ++k) {
        Solid s;
        s.kind = k == 4 ? SolidKind::KdCell : SolidKind::Worm;
        s.id = 1000 + k;
        s.t0 = k;
        s.t1 = 40 + k * 0.5;
        std::vector<double> y(41);
        for (int i = 0; i < 41; ++i) y[i] = std::sin(0.1 * i * (k + 1)) * 1e-7 + k * 1e9;
        s.tracks.emplace_back("x", fitFrames(s.t0, y));
        s.tracks.emplace_back("colour.r", fitFrames(s.t0, std::vector<double>(41, 0.25)));
        f.solids.push_back(s);
    }
    return f;
}
void expectIoError(const std::string& path, const std::string& part)
{
    try {
        readSolids(path);
        ADD_FAILURE() << "no error for " << path;
    } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
}
} // namespace

TEST(SolidsFile, RoundTripsExactly)
{
    test::TempDir d;
    const SolidsFile f = sample();
    writeSolids(f, d / "a.cbs");
    const SolidsFile g = readSolids(d / "a.cbs");
    EXPECT_EQ(g.metadata, f.metadata);
    ASSERT_EQ(g.solids.size(), f.solids.size());
    for (std::size_t k = 0; k < f.solids.size(); ++k) {
        const auto &a = f.solids[k], &b = g.solids[k];
        EXPECT_EQ(a.kind, b.kind);
        EXPECT_EQ(a.id, b.id);
        EXPECT_EQ(a.t0, b.t0);
        EXPECT_EQ(a.t1, b.t1);
        ASSERT_EQ(a.tracks.size(), b.tracks.size());
        for (std::size_t j = 0; j < a.tracks.size(); ++j) {
            EXPECT_EQ(a.tracks[j].first, b.tracks[j].first);
            EXPECT_TRUE(a.tracks[j].second.layout == b.tracks[j].second.layout);
            EXPECT_EQ(a.tracks[j].second.control, b.tracks[j].second.control); // bit for bit
        }
    }
    writeSolids(SolidsFile{}, d / "empty.cbs");
    EXPECT_TRUE(readSolids(d / "empty.cbs").solids.empty());
}

TEST(SolidsFile, TruncatedCorruptForeignAndNewerFilesAreNamed)
{
    test::TempDir d;
    writeSolids(sample(), d / "a.cbs");
    const std::string good = slurp(d / "a.cbs");
    spit(d / "cut.cbs", good.substr(0, good.size() / 2));
    expectIoError(d / "cut.cbs", "truncated");
    spit(d / "head.cbs", good.substr(0, 12));
    expectIoError(d / "head.cbs", "truncated");
    std::string flipped = good;
    flipped[good.size() - 9] ^= 0x40;
    spit(d / "flip.cbs", flipped);
    expectIoError(d / "flip.cbs", "checksum");
    spit(d / "long.cbs", good + "x");
    expectIoError(d / "long.cbs", "corrupt");
    spit(d / "foreign.cbs", "PK\x03\x04 not solids at all");
    expectIoError(d / "foreign.cbs", "not a cubist solids file");
    std::string newer = good;
    const std::uint32_t v = 7;
    std::memcpy(&newer[8], &v, 4);
    spit(d / "newer.cbs", newer);
    expectIoError(d / "newer.cbs", "newer cubist");
    expectIoError(d / "missing.cbs", "no such file");
}

TEST(SolidsWriter, WritesWhatWriteSolidsWritesOfTheSolidsSortedById)
{
    test::TempDir d;
    SolidsFile f = sample();
    // more solids, two of one id, added out of id order
    for (int k = 0; k < 40; ++k) {
        Solid s = f.solids[std::size_t(k % 5)];
        s.id = std::uint64_t((k * 37) % 23);
        s.t0 = k;
        f.solids.push_back(s);
    }
    std::vector<Solid> shuffled = f.solids;
    std::reverse(shuffled.begin(), shuffled.end());
    SolidsWriter w(d / "streamed.cbs", f.metadata);
    for (const auto& s : shuffled) w.add(s);
    EXPECT_EQ(w.count(), f.solids.size());
    EXPECT_FALSE(fs::exists(d / "streamed.cbs")) << "nothing at the target before finish()";
    w.finish();
    // writeSolids of the same solids sorted by id, ties in the order added
    SolidsFile sorted = f;
    sorted.solids = shuffled;
    std::stable_sort(sorted.solids.begin(), sorted.solids.end(), [](const Solid& a, const Solid& b) { return a.id < b.id; });
    writeSolids(sorted, d / "whole.cbs");
    EXPECT_EQ(slurp(d / "streamed.cbs"), slurp(d / "whole.cbs"));
    const auto back = readSolids(d / "streamed.cbs");
    ASSERT_EQ(back.solids.size(), sorted.solids.size());
    for (std::size_t i = 0; i < back.solids.size(); ++i) EXPECT_EQ(back.solids[i].t0, sorted.solids[i].t0) << i;
    // only the two files: the spill is gone
    std::size_t files = 0;
    for (const auto& e : fs::directory_iterator(d.path())) files += e.is_regular_file();
    EXPECT_EQ(files, 2u);
    EXPECT_THROW(w.add(f.solids[0]), ValueError);
    EXPECT_THROW(w.finish(), ValueError);
    // none at all
    SolidsWriter none(d / "none.cbs", "{}");
    none.finish();
    SolidsFile empty;
    empty.metadata = "{}";
    writeSolids(empty, d / "empty.cbs");
    EXPECT_EQ(slurp(d / "none.cbs"), slurp(d / "empty.cbs"));
}

TEST(SolidsWriter, AnUnfinishedWriterLeavesNothing)
{
    test::TempDir d;
    {
        SolidsWriter w(d / "sub/out.cbs", "{}");
        for (const auto& s : sample().solids) w.add(s);
    } // destroyed unfinished, as an exception would
    EXPECT_TRUE(fs::is_empty(d.path())) << "no target, spill, temporary or folder made for them";
    Solid bad = sample().solids[0];
    bad.tracks[0].first = std::string(70000, 'a');
    {
        SolidsWriter w(d / "bad.cbs", "{}");
        EXPECT_THROW(w.add(bad), ValueError);
    }
    EXPECT_TRUE(fs::is_empty(d.path()));
}
