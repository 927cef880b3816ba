#include <cubist/core/error.h>
#include <cubist/core/hash.h>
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
void expectSame(const Solid& a, const Solid& b)
{
    EXPECT_EQ(a.kind, b.kind);
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.t0, b.t0);
    EXPECT_EQ(a.t1, b.t1);
    ASSERT_EQ(a.tracks.size(), b.tracks.size());
    for (std::size_t j = 0; j < a.tracks.size(); ++j) {
        EXPECT_EQ(a.tracks[j].first, b.tracks[j].first);
        EXPECT_TRUE(a.tracks[j].second.layout == b.tracks[j].second.layout);
        EXPECT_EQ(a.tracks[j].second.control, b.tracks[j].second.control);
        EXPECT_EQ(a.tracks[j].second.lo, b.tracks[j].second.lo);
        EXPECT_EQ(a.tracks[j].second.hi, b.tracks[j].second.hi);
    }
}
/// Every solid of `r`, asked for as a render asks (meeting() over all time, then read()); the
/// message of the IoError this throws, or "" for none.
std::string readAllOf(const SolidsReader& r)
{
    try {
        for (const std::uint32_t i : r.meeting(-1e300, 1e300)) (void)r.read(i);
        for (std::size_t i = 0; i < r.size(); ++i) (void)r.read(i);
    } catch (const IoError& e) {
        return e.what();
    }
    return "";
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
    for (std::size_t k = 0; k < f.solids.size(); ++k) expectSame(f.solids[k], g.solids[k]); // bit for bit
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
    // more solids (in several blocks), two of one id, added out of id order
    for (int k = 0; k < 400; ++k) {
        Solid s = f.solids[std::size_t(k % 5)];
        s.id = std::uint64_t((k * 37) % 23);
        s.t0 = k;
        s.t1 = k + 40.5;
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


TEST(SolidsReader, ReadsEachSolidAsReadSolidsDoesAndFindsThoseMeetingATimeSpan)
{
    test::TempDir d;
    SolidsFile f = sample();
    // intervals that floats cannot hold (0.1, 1e9 + 0.3), and one solid of 2.4 MB, so that
    // records straddle the reader's 1 MiB buffer
    for (int k = 0; k < 60; ++k) {
        Solid s = f.solids[std::size_t(k % 5)];
        s.id = 2000 + k;
        s.t0 = k == 7 ? 1e9 + 0.3 : 0.1 * k;
        s.t1 = k == 7 ? 1e9 + 0.7 : s.t0 + 0.1 * (k % 13);
        if (k == 30) s.tracks.emplace_back("big", fitFrames(0, std::vector<double>(300000, 0.5)));
        s.tracks[0].second.lo = -1.5 * k;
        f.solids.push_back(s);
    }
    writeSolids(f, d / "a.cbs");
    const SolidsFile g = readSolids(d / "a.cbs");
    // streamed (1 MiB buffer, records read back from the file), and the file's bytes held
    for (const std::uint64_t hold : {std::uint64_t(0), SolidsReader::kHoldBytes}) {
        SCOPED_TRACE(hold ? "held" : "streamed");
        writeSolids(f, d / "a.cbs");
        ASSERT_LE(fs::file_size(d / "a.cbs"), SolidsReader::kHoldBytes);
        const SolidsReader r(d / "a.cbs", hold);
        EXPECT_EQ(r.metadata(), g.metadata);
        ASSERT_EQ(r.size(), g.solids.size());
        for (std::size_t i : {std::size_t(64), std::size_t(0), std::size_t(35), std::size_t(7), std::size_t(36)})
            expectSame(r.read(i), g.solids[i]); // in any order
        for (std::size_t i = 0; i < r.size(); ++i) {
            expectSame(r.read(i), g.solids[i]);
            EXPECT_LE(double(r.t0(i)), g.solids[i].t0) << i;
            EXPECT_GE(double(r.t1(i)), g.solids[i].t1) << i;
            EXPECT_LE(double(r.t1(i)) - g.solids[i].t1, 1e-6 * std::max(1.0, g.solids[i].t1)) << i;
        }
        EXPECT_THROW(r.read(r.size()), ValueError);
        // meeting(a, b): every solid whose interval meets [a, b]; the others only within a
        // float's rounding of it
        for (double a = -1; a < 50; a += 0.37)
            for (double len : {0.0, 0.05, 3.0, 100.0}) {
                const auto m = r.meeting(a, a + len);
                EXPECT_TRUE(std::is_sorted(m.begin(), m.end()));
                std::size_t k = 0;
                for (std::size_t i = 0; i < g.solids.size(); ++i) {
                    const bool meets = g.solids[i].t0 <= a + len && g.solids[i].t1 >= a;
                    const bool listed = k < m.size() && m[k] == i;
                    if (listed) ++k;
                    if (meets) {
                        EXPECT_TRUE(listed) << i << " meets [" << a << ", " << a + len << "]";
                    }
                    if (listed && !meets) {
                        EXPECT_TRUE(g.solids[i].t0 - (a + len) < 1e-6 || a - g.solids[i].t1 < 1e-6) << i;
                    }
                }
                EXPECT_EQ(k, m.size());
            }
        EXPECT_TRUE(r.meeting(5, 4).empty());
        EXPECT_TRUE(r.meeting(std::nan(""), 4).empty());
        // the file stays open: replaced under its name, the reader still reads what it opened
        writeSolids(sample(), d / "a.cbs");
        expectSame(r.read(40), g.solids[40]);
        // none
        writeSolids(SolidsFile{}, d / "empty.cbs");
        EXPECT_EQ(SolidsReader(d / "empty.cbs", hold).size(), 0u);
    }
}

TEST(SolidsReader, RefusesTruncatedCorruptAndForeignFilesAsReadSolidsDoes)
{
    test::TempDir d;
    writeSolids(sample(), d / "a.cbs");
    const std::string v3 = slurp(d / "a.cbs");
    // the current version, and version 2 (no block index: the streamed reader checks it whole)
    for (const bool blocks : {true, false}) {
        const std::string good = blocks ? v3 : test::solidsAsVersion2(v3);
        SCOPED_TRACE(blocks ? "version 3" : "version 2");
        ASSERT_EQ(int(good[8]), blocks ? 3 : 2); // the version field
        // every prefix and every flipped byte: refused by both, with the same message; the
        // streamed reader of a version 3 file when it opens (the header, head and index) or
        // else when the block is read
        for (std::size_t n = 0; n <= good.size(); n += (n < 64 ? 1 : 97)) {
            for (int flip = 0; flip < 2; ++flip) {
                std::string bytes = good.substr(0, n);
                if (flip) {
                    if (n == 0 || n == good.size()) continue;
                    bytes = good;
                    bytes[n] = char(bytes[n] ^ 0x21);
                }
                spit(d / "x.cbs", bytes);
                std::string a, b, b2;
                try {
                    readSolids(d / "x.cbs");
                } catch (const IoError& e) {
                    a = e.what();
                }
                try {
                    SolidsReader r(d / "x.cbs", 0); // streamed
                    b = readAllOf(r);
                    if (!blocks) {
                        EXPECT_EQ(b, "") << "version 2 is checked whole when opened: " << n << " " << flip;
                    }
                } catch (const IoError& e) {
                    b = e.what();
                }
                try {
                    SolidsReader r(d / "x.cbs"); // held
                } catch (const IoError& e) {
                    b2 = e.what();
                }
                if (n == good.size() && !flip) {
                    EXPECT_TRUE(a.empty() && b.empty() && b2.empty()) << a << " / " << b << " / " << b2;
                    continue;
                }
                EXPECT_FALSE(a.empty()) << n << " " << flip;
                EXPECT_EQ(a, b) << n << " " << flip;
                EXPECT_EQ(a, b2) << n << " " << flip;
            }
        }
        // changed in place after opening, inside the last record: read() of the streamed
        // reader names the file (the held one keeps the bytes it checked)
        spit(d / "a.cbs", good);
        SolidsReader r(d / "a.cbs", 0);
        {
            std::ofstream o(d / "a.cbs", std::ios::binary | std::ios::in | std::ios::out);
            o.seekp(std::streamoff(good.size() - (blocks ? 36 : 0) - 20)); // before version 3's one-block index
            o.write("\xff\xff\xff\xff\xff\xff\xff\xff", 8);
        }
        try {
            for (std::size_t i = 0; i < r.size(); ++i) (void)r.read(i);
            ADD_FAILURE() << "a record changed in place was read";
        } catch (const IoError& e) {
            EXPECT_NE(std::string(e.what()).find("a.cbs"), std::string::npos) << e.what();
        }
        fs::resize_file(d / "a.cbs", 100);
        EXPECT_THROW((void)r.read(r.size() - 1), IoError);
    }
}

TEST(SolidsReader, AWindowOfALongFileReadsOnlyTheBlocksMeetingIt)
{
    // 10000 worms born a frame apart over 10000 frames, each living 8 to 40 frames, and one
    // alive throughout (id 0, so the first block spans every window): a render of frames
    // 5000..5015 reads the header, the index and the few blocks alive then
    test::TempDir d;
    SolidsFile f;
    f.metadata = "{}";
    for (int k = 0; k < 10000; ++k) {
        Solid s;
        s.id = std::uint64_t(k);
        s.t0 = k;
        s.t1 = k == 0 ? 10040 : k + 8 + (k * 7919) % 33;
        const std::size_t n = std::size_t(s.t1 - s.t0) + 1;
        std::vector<double> x(n), y(n);
        for (std::size_t i = 0; i < n; ++i) {
            x[i] = 100 + 3.5 * double(i) + k;
            y[i] = 50 + std::sin(0.1 * double(i) + k);
        }
        s.tracks.emplace_back("x", fitFrames(s.t0, x));
        s.tracks.emplace_back("y", fitFrames(s.t0, y));
        for (const char* t : {"size", "colour.r", "colour.g", "colour.b"}) s.tracks.emplace_back(t, fitFrames(s.t0, y));
        f.solids.push_back(s);
    }
    writeSolids(f, d / "long.cbs");
    const SolidsFile g = readSolids(d / "long.cbs");
    const auto size = fs::file_size(d / "long.cbs");
    ASSERT_GT(size, 100 * kSolidsBlockBytes) << "many blocks";
    const SolidsReader r(d / "long.cbs", 0);
    EXPECT_EQ(r.version(), 3u);
    EXPECT_EQ(r.size(), f.solids.size());
    const std::uint64_t opened = r.bytesRead();
    EXPECT_EQ(r.span(), std::make_pair(0.0, 10040.0)) << "from the index";
    {
        spit(d / "v2.cbs", test::solidsAsVersion2(slurp(d / "long.cbs")));
        const SolidsReader r2(d / "v2.cbs", 0);
        EXPECT_EQ(r2.span(), std::make_pair(0.0, 10040.0)) << "version 2: from the intervals indexed when opened";
        EXPECT_EQ(SolidsReader(d / "v2.cbs").span(), std::make_pair(0.0, 10040.0)) << "held";
        writeSolids(SolidsFile{}, d / "none.cbs");
        EXPECT_EQ(SolidsReader(d / "none.cbs").span(), std::make_pair(0.0, -1.0));
    }
    // the header, the head ("{}" and the counts) and the index: 36 bytes a block, each block
    // fuller than half of kSolidsBlockBytes (its records are far smaller)
    EXPECT_LE(opened, 32 + 22 + 36 * (size / (kSolidsBlockBytes / 2) + 1)) << "the header, the head and the index alone";
    const auto m = r.meeting(5000, 5015);
    // exactly the solids meeting the window (their times are whole numbers: floats hold them)
    std::vector<std::uint32_t> want;
    for (std::size_t i = 0; i < g.solids.size(); ++i)
        if (g.solids[i].t0 <= 5015 && g.solids[i].t1 >= 5000) want.push_back(std::uint32_t(i));
    EXPECT_EQ(m, want);
    for (const std::uint32_t i : m) expectSame(r.read(i), g.solids[i]);
    // the blocks of solids born from about 4960 (alive at 5000) to 5015, and the first
    const double read = double(r.bytesRead());
    EXPECT_LT(read, 0.05 * double(size)) << read << " of " << size << " bytes for 16 of 10040 frames";
    EXPECT_GT(read, double(opened)) << "its blocks were read";
    // later windows: each reads about as much, and what passed is let go (read again if asked)
    const std::uint64_t before = r.bytesRead();
    EXPECT_EQ(r.meeting(8000, 8015).size(), std::size_t(std::count_if(g.solids.begin(), g.solids.end(), [](const Solid& s) {
                  return s.t0 <= 8015 && s.t1 >= 8000;
              })));
    EXPECT_LT(double(r.bytesRead() - before), 0.05 * double(size));
    expectSame(r.read(5001), g.solids[5001]); // its block dropped by the last meeting(): read again
    EXPECT_EQ(r.t0(9999), float(g.solids[9999].t0));
    // the whole file, as readSolids reads it
    for (std::size_t i = 0; i < r.size(); i += 37) expectSame(r.read(i), g.solids[i]);
    EXPECT_EQ(r.meeting(-1, 20000).size(), g.solids.size());
}
