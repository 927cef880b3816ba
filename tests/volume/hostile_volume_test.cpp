// Hostile volume and video inputs at the library level (issue 9, cases 2, 9, 10, 12): headers
// that lie, sizes that run away, devices and FIFOs, and the files a source reads.
#include <cubist/core/error.h>
#include <cubist/core/memory.h>
#include <cubist/volume/io.h>
#include <cubist/volume/vdb.h>

#include "cube_fixtures.h"
#include "test_support.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>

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
