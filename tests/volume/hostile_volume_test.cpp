// Hostile volume and video inputs at the library level (issue 9, cases 2, 9, 10, 12): headers
// that lie, sizes that run away, devices and FIFOs, and the files a source reads.
#include <cubist/core/error.h>
#include <cubist/core/memory.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/io.h>
#include <cubist/volume/precheck.h>
#include <cubist/volume/slice.h>
#include <cubist/volume/vdb.h>

#include "cube_fixtures.h"
#include "test_support.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>
#include <limits>

using namespace cubist;
using namespace cubist::volume;
namespace fs = std::filesystem;

namespace {

void writeFile(const std::string& path, const std::string& bytes)
{
    std::ofstream(path, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
}

} // namespace

// ---- case 9 (helper for the lead): every file a source reads ----

TEST(InputFiles, PatternFolderMetaImageAndPlainFiles)
{
    test::TempDir d;
    const std::string pattern = test::writePngSequence(d / "seq", 8, 8, 3);
    writeFile(d / "seq/notes.txt", "x");
    const std::vector<std::string> frames = {d / "seq/frame_0000.png", d / "seq/frame_0001.png",
                                             d / "seq/frame_0002.png"};
    EXPECT_EQ(inputFiles(pattern), frames);
    EXPECT_EQ(inputFiles(d / "seq/frame_####.png"), frames);
    EXPECT_EQ(inputFiles(d / "seq"), frames); // a folder: its frame files, not notes.txt
    EXPECT_EQ(inputFiles(d / "seq/frame_%04d.exr"), std::vector<std::string>{}); // none exist yet

    fs::create_directories(d / "exr");
    writeFile(d / "exr/f.0007.exr", "x");
    writeFile(d / "exr/f.0008.exr", "x");
    EXPECT_EQ(inputFiles(d / "exr/f.####.exr"),
              (std::vector<std::string>{d / "exr/f.0007.exr", d / "exr/f.0008.exr"}));

    writeFile(d / "v.mhd", "NDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\nElementDataFile = v.raw\n");
    writeFile(d / "v.raw", std::string(8, '\0'));
    EXPECT_EQ(inputFiles(d / "v.mhd"), (std::vector<std::string>{d / "v.mhd", d / "v.raw"}));
    writeFile(d / "l.mha", "NDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n" +
                               std::string(8, '\0'));
    EXPECT_EQ(inputFiles(d / "l.mha"), std::vector<std::string>{d / "l.mha"});
    EXPECT_EQ(inputFiles(d / "clip.mp4"), std::vector<std::string>{d / "clip.mp4"});
    EXPECT_EQ(inputFiles(d / "seq/frame_0001.png"), std::vector<std::string>{d / "seq/frame_0001.png"});
}

namespace {

/// Expects `f` to throw a cubist::Error whose one-line message contains every part.
template <typename F>
std::string expectError(F&& f, const std::vector<std::string>& parts)
{
    try {
        f();
    } catch (const Error& e) {
        const std::string msg = e.what();
        EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
        for (const auto& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
        return msg;
    } catch (const std::exception& e) {
        ADD_FAILURE() << "not a cubist error: " << e.what();
        return e.what();
    }
    ADD_FAILURE() << "no error (expected one mentioning " << (parts.empty() ? "" : parts.front()) << ")";
    return {};
}

std::string readAll(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), {});
}

void put32(std::string& bytes, std::size_t at, std::uint32_t v)
{
    for (int i = 0; i < 4; ++i) bytes[at + i] = char((v >> (8 * i)) & 0xff);
}

std::uint32_t get32(const std::string& bytes, std::size_t at)
{
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= std::uint32_t(std::uint8_t(bytes[at + i])) << (8 * i);
    return v;
}

VdbHeaderInfo checkBytes(const std::string& b, std::uint64_t fileSize)
{
    return checkVdbHeader(reinterpret_cast<const unsigned char*>(b.data()), b.size(), fileSize, "x.vdb");
}

/// Resets the memory budget when a test ends.
struct MemoryLimit {
    explicit MemoryLimit(std::uint64_t bytes) { setMemoryLimit(bytes); }
    ~MemoryLimit() { setMemoryLimit(0); }
};

const char* kGoodMhd = "ObjectType = Image\nNDims = 3\nDimSize = 4 4 4\nElementSpacing = 1 1 2\n"
                       "ElementType = MET_UCHAR\nElementDataFile = LOCAL\n";

} // namespace

// ---- case 2: a MetaImage header is checked before VTK reads it ----

TEST(MetaImagePrecheck, GoodHeaderPasses)
{
    const MetaImageHeader h = checkMetaImageHeader(kGoodMhd, "a.mha", 64);
    EXPECT_EQ(h.ndims, 3);
    EXPECT_EQ(h.dims, (std::array<std::int64_t, 3>{4, 4, 4}));
    EXPECT_EQ(h.elementBytes, 1);
    EXPECT_TRUE(h.local());
    EXPECT_EQ(h.headerBytes, std::string(kGoodMhd).size());
    const MetaImageHeader f =
        checkMetaImageHeader("NDims = 2\nDimSize = 3 5\nElementNumberOfChannels = 3\nElementType = MET_FLOAT\n"
                             "HeaderSize = 16\nElementDataFile = f.raw\n",
                             "f.mhd", 16 + 3 * 5 * 3 * 4);
    EXPECT_EQ(f.dims, (std::array<std::int64_t, 3>{3, 5, 1}));
    EXPECT_EQ(f.dataFile, "f.raw");
}

TEST(MetaImagePrecheck, RefusesWhatVtkWouldMisread)
{
    auto mhd = [](const std::string& body) { return body + "ElementDataFile = LOCAL\n"; };
    const std::string t = "ElementType = MET_UCHAR\n";
    struct Case {
        std::string text;
        std::uint64_t available;
        std::vector<std::string> mentions;
    };
    const std::vector<Case> cases = {
        {mhd("NDims = 9\nDimSize = 2 2 2 2 2 2 2 2 2\n" + t), 512, {"a.mha", "NDims", "9", "1 to 3"}},
        {mhd("NDims = 1000\nDimSize = 4 4 4\n" + t), 64, {"NDims", "1000"}},
        {mhd("NDims = 0\nDimSize = 4\n" + t), 4, {"NDims", "0"}},
        {mhd("NDims = 3\nDimSize = 4 4\n" + t), 16, {"DimSize", "2 values", "3"}},
        {mhd("NDims = 2\nDimSize = 4 4 4\n" + t), 64, {"DimSize", "3 values", "2"}},
        {mhd("NDims = 3\nDimSize = 4 0 4\n" + t), 0, {"DimSize", "0"}},
        {mhd("NDims = 3\nDimSize = 4 -4 4\n" + t), 64, {"DimSize", "-4"}},
        {mhd("NDims = 3\nDimSize = 4 4 99999999999999999999\n" + t), 64, {"DimSize"}},
        {mhd("NDims = 3\nDimSize = 2097152 1 1\n" + t), 2097152, {"DimSize", "2097152", "1048576"}},
        {mhd("NDims = 3\nDimSize = 4 4 4\nElementType = MET_WHATEVER\n"), 64, {"ElementType", "MET_WHATEVER"}},
        {mhd("NDims = 3\nDimSize = 4 4 4\n"), 64, {"ElementType"}},
        {mhd("NDims = 3\nDimSize = 4 4 4\nElementNumberOfChannels = 0\n" + t), 64, {"ElementNumberOfChannels", "0"}},
        {mhd("NDims = 3\nDimSize = 4 4 4\nElementNumberOfChannels = 1000\n" + t), 64000, {"ElementNumberOfChannels"}},
        {mhd("NDims = 3\nDimSize = 4 4 4\nHeaderSize = -7\n" + t), 64, {"HeaderSize", "-7"}},
        {mhd("NDims = 3\nDimSize = 4 4 4\nElementSpacing = 1 1\n" + t), 64, {"ElementSpacing"}},
        {mhd("NDims = 3\nDimSize = 1000 1000 1000\n" + t), 64, {"a.mha", "1000x1000x1000", "64 bytes"}},
        {mhd("NDims = 3\nDimSize = 4 4 4\n" + t), 63, {"63 bytes", "64"}},
        {mhd("NDims = 3\nDimSize = 4 4 4\n" + t), 65, {"65 bytes", "64"}},
        {"NDims = 3\nDimSize = 4 4 4\n" + t, 64, {"ElementDataFile"}},
        {"NDims = 3\nDimSize = 4 4 4\n" + t + "ElementDataFile = LIST\na.raw\n", 64, {"LIST"}},
        {"NDims = 3\nDimSize = 4 4 4\n" + t + "ElementDataFile = s%03d.raw 1 4 1\n", 64, {"pattern"}},
    };
    for (const auto& c : cases) {
        SCOPED_TRACE(c.text);
        expectError([&] { checkMetaImageHeader(c.text, "a.mha", c.available); }, c.mentions);
    }
    expectError([] { checkMetaImageHeader(std::string(kMaxHeaderBytes + 10, 'x'), "a.mha", 0); }, {"a.mha"});
}

// ---- case 10: headers that lie, through loadCube ----

TEST(LyingHeaders, MetaImageWithTooManyDimensionsOrTooLittleData)
{
    test::TempDir d;
    writeFile(d / "d64.raw", std::string(64, '\x05'));
    writeFile(d / "n1000.mhd", "NDims = 1000\nDimSize = 4 4 4\nElementType = MET_UCHAR\nElementDataFile = d64.raw\n");
    expectError([&] { loadCube(d / "n1000.mhd"); }, {"n1000.mhd", "NDims", "1000"});
    writeFile(d / "short.mhd", "NDims = 3\nDimSize = 4 4 8\nElementType = MET_UCHAR\nElementDataFile = d64.raw\n");
    expectError([&] { loadCube(d / "short.mhd"); }, {"short.mhd", "4x4x8", "128", "d64.raw", "64 bytes"});
    writeFile(d / "nodata.mhd", "NDims = 3\nDimSize = 4 4 4\nElementType = MET_UCHAR\nElementDataFile = gone.raw\n");
    expectError([&] { loadCube(d / "nodata.mhd"); }, {"gone.raw"});
    // the honest header over the same data loads
    writeFile(d / "ok.mhd", "NDims = 3\nDimSize = 4 4 4\nElementType = MET_UCHAR\nElementDataFile = d64.raw\n");
    const Cube c = loadCube(d / "ok.mhd");
    EXPECT_EQ(c.info.width, 4);
    EXPECT_EQ(c.info.depth, 4);
}

TEST(LyingHeaders, LegacyVtkWithTenValuesForAThousandPoints)
{
    test::TempDir d;
    const std::string head = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\n"
                             "DIMENSIONS 10 10 10\nSPACING 1 1 1\nORIGIN 0 0 0\n";
    writeFile(d / "ten.vtk", head + "POINT_DATA 1000\nSCALARS s float 1\nLOOKUP_TABLE default\n1 2 3 4 5 6 7 8 9 10\n");
    expectError([&] { loadCube(d / "ten.vtk"); }, {"ten.vtk", "1000", "10"});
    writeFile(d / "pd.vtk", head + "POINT_DATA 10\nSCALARS s float 1\nLOOKUP_TABLE default\n1 2 3 4 5 6 7 8 9 10\n");
    expectError([&] { loadCube(d / "pd.vtk"); }, {"pd.vtk", "POINT_DATA", "10", "1000"});
    writeFile(d / "dims.vtk", "# vtk DataFile Version 3.0\nt\nBINARY\nDATASET STRUCTURED_POINTS\n"
                              "DIMENSIONS 100000 100000 100000\nPOINT_DATA 1000000000000000\n");
    expectError([&] { loadCube(d / "dims.vtk"); }, {"dims.vtk", "DIMENSIONS", "100000"});
}

// ---- case 9: the .vdb pre-check ----

TEST(VdbPrecheck, OurOwnFilesPass)
{
    test::TempDir d;
    Cube cube = test::analyticCube(20, 12, 10, [](double x, double y, double z) { return 1 + x + y * z; });
    saveVdb(cube, d / "a.vdb");
    const std::string b = readAll(d / "a.vdb");
    const VdbHeaderInfo h = checkBytes(b, b.size());
    EXPECT_EQ(h.fileVersion, 224u);
    EXPECT_EQ(h.gridCount, 1);
    EXPECT_EQ(h.gridNames, std::vector<std::string>{"value"});
    // a prefix is checked as far as it goes
    EXPECT_NO_THROW(checkBytes(b.substr(0, 100), b.size()));
}

TEST(VdbPrecheck, TruncatedFilesRefused)
{
    test::TempDir d;
    Cube cube = test::analyticCube(32, 32, 32, [](double x, double y, double z) { return 1 + x * y + z; });
    saveVdb(cube, d / "a.vdb");
    const std::string b = readAll(d / "a.vdb");
    for (std::size_t n : {std::size_t(0), std::size_t(7), std::size_t(20), std::size_t(56), std::size_t(256),
                          std::size_t(466), std::size_t(1024), b.size() - 1}) {
        SCOPED_TRACE(n);
        const std::string cut = b.substr(0, n);
        expectError([&] { checkBytes(cut, cut.size()); }, {"x.vdb"});
        writeFile(d / "cut.vdb", cut);
        if (n == 256 || n == 466 || n == 20) {
            expectError([&] { loadCube(d / "cut.vdb"); }, {"cut.vdb"});
            expectError([&] { readVdbHeader(d / "cut.vdb"); }, {"cut.vdb"});
        }
    }
    std::string junk = b;
    junk[0] = 'X';
    expectError([&] { checkBytes(junk, junk.size()); }, {"x.vdb", "not an OpenVDB file"});
}

TEST(VdbPrecheck, HugeCountsAndLengthsRefused)
{
    test::TempDir d;
    Cube cube = test::analyticCube(16, 16, 16, [](double x, double, double) { return 1 + x; });
    saveVdb(cube, d / "a.vdb");
    const std::string b = readAll(d / "a.vdb");
    // header: magic 8, version 4, library 4+4, offsets flag 1, UUID 36; the file metadata
    // count follows at 57, then the first entry's name length.
    ASSERT_GT(get32(b, 57), 0u);
    const std::size_t firstName = 61;
    ASSERT_LT(get32(b, firstName), 64u);
    struct Patch {
        std::size_t at;
        std::uint32_t value;
        std::string mention;
    };
    const std::uint32_t nameLen = get32(b, firstName);
    const std::size_t firstType = firstName + 4 + nameLen;
    const std::uint32_t typeLen = get32(b, firstType);
    const std::size_t firstValue = firstType + 4 + typeLen;
    for (const Patch& p : {Patch{57, 0x7fffffffu, "metadata"}, Patch{firstName, 0xfffffff0u, "name"},
                           Patch{firstType, 0x40000000u, "type"}, Patch{firstValue, 0x7ffffff0u, "value"},
                           Patch{12, 0xffffu, "version"}, Patch{8, 100, "version"}}) {
        SCOPED_TRACE(p.at);
        std::string bad = b;
        put32(bad, p.at, p.value);
        expectError([&] { checkBytes(bad, bad.size()); }, {"x.vdb", p.mention});
        writeFile(d / "bad.vdb", bad);
        expectError([&] { loadCube(d / "bad.vdb"); }, {"bad.vdb"});
        expectError([&] { readVdbHeader(d / "bad.vdb"); }, {"bad.vdb"});
    }
}

TEST(VdbPrecheck, GridDescriptorsBoundedByTheFile)
{
    test::TempDir d;
    Cube cube = test::analyticCube(16, 16, 16, [](double x, double, double) { return 1 + x; });
    saveVdb(cube, d / "a.vdb");
    const std::string b = readAll(d / "a.vdb");
    // find the grid count: the 4 bytes after the file metadata, just before the length of "value"
    const std::size_t nameAt = b.find(std::string("\x05\0\0\0value", 9));
    ASSERT_NE(nameAt, std::string::npos);
    const std::size_t countAt = nameAt - 4;
    ASSERT_EQ(get32(b, countAt), 1u);
    std::string many = b;
    put32(many, countAt, 0x7fffffffu);
    expectError([&] { checkBytes(many, many.size()); }, {"x.vdb", "grid"});
    std::string longName = b;
    put32(longName, nameAt, 0xfffffff0u);
    expectError([&] { checkBytes(longName, longName.size()); }, {"x.vdb", "grid"});
    // the grid's end offset, past the file
    const std::size_t typeAt = nameAt + 9;
    const std::size_t parentAt = typeAt + 4 + get32(b, typeAt);
    const std::size_t offsetsAt = parentAt + 4 + get32(b, parentAt);
    std::string far = b;
    put32(far, offsetsAt + 16, 0x7fffff00u);
    expectError([&] { checkBytes(far, far.size()); }, {"x.vdb"});
    writeFile(d / "far.vdb", far);
    expectError([&] { loadCube(d / "far.vdb"); }, {"far.vdb"});
}

TEST(VdbInfo, MetadataBeyondCapsOrGridsRefused)
{
    test::TempDir d;
    Cube cube = test::analyticCube(16, 12, 8, [](double x, double, double) { return 1 + x; });
    cube.info.width = 2147483647;
    saveVdb(cube, d / "wide.vdb");
    expectError([&] { readVdbHeader(d / "wide.vdb"); }, {"wide.vdb", "width", "2147483647"});
    expectError([&] { loadCube(d / "wide.vdb"); }, {"wide.vdb", "width", "2147483647"});
    cube.info.width = 4; // the grid holds voxels up to x = 15
    saveVdb(cube, d / "narrow.vdb");
    expectError([&] { readVdbHeader(d / "narrow.vdb"); }, {"narrow.vdb", "4x12x8", "15"});
    cube.info.width = 16;
    cube.info.fps = std::numeric_limits<double>::quiet_NaN();
    saveVdb(cube, d / "fps.vdb");
    expectError([&] { readVdbHeader(d / "fps.vdb"); }, {"fps.vdb", "fps"});
    cube.info.fps = 24;
    cube.info.depth = 0;
    saveVdb(cube, d / "flat.vdb");
    expectError([&] { readVdbHeader(d / "flat.vdb"); }, {"flat.vdb", "frame_count", "0"});
}

// ---- case 9: raw layouts ----

TEST(RawLayoutCheck, WrappingProductsNegativeHeadersAndShortFiles)
{
    RawLayout L;
    L.type = "float64";
    L.shape = {65536, 32768, 1073741824};
    expectError([&] { checkRawLayout(L, 0, "e.raw"); }, {"e.raw", "1073741824", "1048576"});
    L.shape = {1024, 1024, 1024};
    expectError([&] { checkRawLayout(L, 0, "e.raw"); }, {"e.raw", "holds 0 bytes", "8589934592"});
    L.shape = {2, 2, 2};
    L.headerBytes = -5;
    expectError([&] { checkRawLayout(L, 64, "e.raw"); }, {"e.raw", "-5"});
    L.headerBytes = 0;
    L.shape = {2, 0, 2};
    expectError([&] { checkRawLayout(L, 64, "e.raw"); }, {"e.raw", "2x0x2"});
    L.shape = {2, 2, 2};
    L.type = "complex128";
    expectError([&] { checkRawLayout(L, 64, "e.raw"); }, {"e.raw", "complex128"});
    L.type = "float64";
    EXPECT_NO_THROW(checkRawLayout(L, 64, "e.raw"));
    L.headerBytes = 16;
    EXPECT_NO_THROW(checkRawLayout(L, 80, "e.raw"));
    expectError([&] { checkRawLayout(L, 64, "e.raw"); }, {"e.raw", "holds 64 bytes", "80"});
    L.headerBytes = std::numeric_limits<std::int64_t>::max();
    expectError([&] { checkRawLayout(L, 64, "e.raw"); }, {"e.raw"});
}

TEST(RawLayoutCheck, ThroughLoadCube)
{
    test::TempDir d;
    writeFile(d / "e.raw", "");
    LoadOptions o;
    RawLayout L;
    L.type = "float64";
    L.shape = {65536, 32768, 1073741824};
    o.raw = L;
    expectError([&] { loadCube(d / "e.raw", o); }, {"e.raw"});
    fs::create_directories(d / "folder.raw");
    L.shape = {2, 2, 2};
    o.raw = L;
    const std::string msg = expectError([&] { loadCube(d / "folder.raw", o); }, {"folder.raw", "folder"});
    EXPECT_EQ(msg.find("filesystem error"), std::string::npos) << msg;
}

// ---- case 6: memory estimated before work ----

TEST(MemoryBeforeWork, LoadersCheckTheirEstimate)
{
    test::TempDir d;
    {
        MemoryLimit limit(100 * 1024);
        expectError([&] { loadCube(test::sourcePath("data-samples/moving_square")); },
                    {"moving_square", "64x48x16", "memory"});
        expectError([&] { loadCube(test::sourcePath("data-samples/mri_head/HeadMRVolume.mhd")); },
                    {"HeadMRVolume.mhd", "48x62x42", "memory"});
        writeFile(d / "r.raw", std::string(64 * 64 * 64, '\x01'));
        LoadOptions o;
        RawLayout L;
        L.type = "uint8";
        L.shape = {64, 64, 64};
        o.raw = L;
        expectError([&] { loadCube(d / "r.raw", o); }, {"r.raw", "64x64x64", "memory"});
    }
    Cube cube = test::analyticCube(64, 64, 64, [](double x, double, double) { return 1 + x; });
    saveVdb(cube, d / "a.vdb");
    MemoryLimit limit(100 * 1024);
    expectError([&] { loadCube(d / "a.vdb"); }, {"a.vdb", "64x64x64", "memory"});
}

TEST(MemoryBeforeWork, SliceImageCheckedBeforeSampling)
{
    Cube cube = test::analyticCube(16, 16, 16, [](double x, double, double) { return 1 + x; });
    SliceGeometry g;
    {
        MemoryLimit roomy(std::uint64_t(1) << 40); // the plane itself is measured too (plane.cpp)
        g = resolvePlane(PlaneSpec::time(3), cube.info, 30000, 30000);
    }
    MemoryLimit limit(std::uint64_t(1) << 30);
    expectError([&] { sliceWindow({g}, cube.info, Interp::Linear); }, {"30000x30000", "memory"});
    expectError([&] { sliceCube(cube, g); }, {"30000x30000", "memory"});
}

// ---- case 12: the file named is the file read; no raw library text ----

TEST(FileNamedIsFileRead, VdbErrorsNameTheFileNotItsRecordedSource)
{
    test::TempDir d;
    Cube cube = test::analyticCube(8, 8, 8, [](double x, double, double) { return 1 + x; });
    cube.info.source = "sq";
    saveVdb(cube, d / "sq.vdb");
    const Cube c = loadCube(d / "sq.vdb");
    EXPECT_EQ(c.info.source, d / "sq.vdb");
    EXPECT_EQ(c.info.madeFrom, "sq");
    expectError([&] { c.fieldType("nope"); }, {d / "sq.vdb", "nope"});
    const Cube h = readVdbHeader(d / "sq.vdb");
    EXPECT_EQ(h.info.source, d / "sq.vdb");
    expectError([&] { findGrid(h, "nope"); }, {d / "sq.vdb"});
    // saved again, the recorded source stays the original one
    saveVdb(c, d / "again.vdb");
    EXPECT_EQ(loadCube(d / "again.vdb").info.madeFrom, "sq");
}

TEST(NoRawLibraryText, CorruptInputsSayItInCubistWords)
{
    test::TempDir d;
    writeFile(d / "junk.vti", "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\"><ImageData WholeExtent=\"0 3");
    std::string msg = expectError([&] { loadCube(d / "junk.vti"); }, {"junk.vti"});
    EXPECT_EQ(msg.find("vtk"), std::string::npos) << msg;
    writeFile(d / "junk.exr", std::string("\x76\x2f\x31\x01", 4) + std::string(200, '\x02'));
    msg = expectError([&] { loadCube(d / "junk.exr"); }, {"junk.exr"});
    EXPECT_EQ(msg.find("Cannot"), std::string::npos) << msg;
    Cube cube = test::analyticCube(16, 16, 16, [](double x, double, double) { return 1 + x; });
    saveVdb(cube, d / "a.vdb");
    std::string b = readAll(d / "a.vdb");
    writeFile(d / "cut.vdb", b.substr(0, b.size() / 2));
    msg = expectError([&] { loadCube(d / "cut.vdb"); }, {"cut.vdb"});
    for (const char* raw : {"IoError", "ValueError:", "LookupError", "bad_alloc", "Metadata name"})
        EXPECT_EQ(msg.find(raw), std::string::npos) << msg;
    fs::create_directories(d / "dir.vdb");
    msg = expectError([&] { loadCube(d / "dir.vdb"); }, {"dir.vdb", "folder"});
    msg = expectError([&] { readVdbHeader(d / "dir.vdb"); }, {"dir.vdb", "folder"});
}

TEST(MemoryBeforeWork, DenseFramesOfAHugeSparseCubeAreMeasured)
{
    test::TempDir d;
    Cube cube = test::analyticCube(8, 8, 8, [](double x, double, double) { return 1 + x; });
    cube.info.width = cube.info.height = int(kMaxVolumeSide); // honest: the grid lies inside
    saveVdb(cube, d / "sparse.vdb");
    const Cube c = loadCube(d / "sparse.vdb");
    EXPECT_EQ(c.info.width, kMaxVolumeSide);
    MemoryLimit limit(std::uint64_t(1) << 30);
    std::vector<float> out;
    expectError([&] { readFrame(c, "value", 0, out); }, {"sparse.vdb", "1048576x1048576", "memory"});
    expectError([&] { FieldWriter w(c.info, 3, "big"); }, {"sparse.vdb", "1048576x1048576", "memory"});
}
