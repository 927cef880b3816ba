#pragma once
// Internal: the loaders behind loadCube, and the accumulator that turns frames into a cube.
#include <cubist/volume/io.h>

#include "grid_builder.h"

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace cubist::volume::detail {

/// Collects linear-light frames (RGB, optional alpha) into a video cube, applying --scale
/// and checking that every frame has the size of the first.
class FrameAccumulator {
public:
    FrameAccumulator(std::string path, const LoadOptions& opts);
    /// rgb: w*h*3 floats, linear light; alpha: w*h floats or nullptr. `where` names the frame
    /// (a file for sequences) in errors.
    void add(int w, int h, const float* rgb, const float* alpha, const std::string& where);
    int count() const { return mCount; }
    /// LoadOptions::chunkFrames: what the chunks' info says of the source (fps, first frame,
    /// source frames, path) before the end is known; size and depth are the accumulator's.
    void setChunkInfo(const CubeInfo& info) { mChunkInfo = info; }
    /// Throws ValueError when no frame was added. With LoadOptions::chunkFrames, hands over the
    /// last chunk and returns the info with empty grids.
    Cube finish(CubeInfo info);

private:
    std::string mPath;
    const LoadOptions& mOpts;
    int mSrcW = 0, mSrcH = 0, mW = 0, mH = 0, mCount = 0, mChunkStart = 0;
    bool mHasAlpha = false;
    std::unique_ptr<SlabBuilder> mColor, mAlpha;
    std::vector<float> mScaled, mScaledA;
    CubeInfo mChunkInfo;
    /// The frames since mChunkStart as a cube handed to LoadOptions::chunkSink; new builders
    /// start at mCount.
    void emitChunk(const CubeInfo& info);
    Cube cubeOf(CubeInfo info, int depth);
};

/// One decoded frame of a sequence: linear RGB and optional alpha.
struct DecodedFrame {
    int width = 0, height = 0;
    std::vector<float> rgb, alpha;
    bool hasAlpha = false;
};

/// Loads an image sequence (folder or pattern of files with one of `exts`): the frames that
/// --frames selects are decoded in parallel batches (TBB) by decode(file, frame) and added in
/// order; the first failing frame (in order) throws.
Cube loadSequence(const std::string& path, const std::vector<std::string>& exts, const LoadOptions& opts,
                  const std::function<void(const std::string&, DecodedFrame&)>& decode);

/// Frames [first, last] of a sequence of n frames after --frames; throws ValueError naming
/// the path when the range lies outside.
std::pair<int, int> selectFrames(const FrameRange&, int n, const std::string& path);

/// Files of an image sequence: a folder (all files with one of `exts`, sorted by name) or a
/// pattern with #### or %0Nd (all matching numbers, which must be contiguous).
std::vector<std::string> listSequence(const std::string& path, const std::vector<std::string>& exts);

/// The files in a pattern's folder whose names match it (the counter as any run of digits),
/// by frame number; never throws. Names whose number is wider than kMaxCounterDigits digits
/// (leading zeros aside) are left out, and listed in `overlong` when given.
std::map<long long, std::string> matchPattern(const std::string& pattern,
                                              std::vector<std::string>* overlong = nullptr);

/// File extensions of image and EXR frames (lower case, with the dot).
const std::vector<std::string>& imageExtensions();
const std::vector<std::string>& exrExtensions();

Cube loadVideo(const std::string& path, const LoadOptions&);
Cube loadImageSequence(const std::string& path, const LoadOptions&);
Cube loadExrSequence(const std::string& path, const LoadOptions&);
Cube loadVdb(const std::string& path, const LoadOptions&);
/// A .vdb's chunking, from its header: the chunk folder and frames of a chunked index, or
/// empty and 0 for a plain .vdb (vdbChunkFrames). Errors as readVdbHeader's.
struct VdbChunking {
    std::string dir;
    int frames = 0;
};
VdbChunking readVdbChunking(const std::string& path);
/// Writes `cube` as a .vdb to `tempPath` (errors name `path`), its file metadata the cube's
/// info plus `extraFileMeta`; gridStats false keeps each grid's own file_* statistics (an
/// index's empty grids). Not atomic: the caller commits the temporary.
void writeVdbFile(const Cube& cube, const std::string& tempPath, const std::string& path, const VdbWriteOptions& opts,
                  const openvdb::MetaMap* extraFileMeta, bool gridStats);
Cube loadVtkImage(const std::string& path, const LoadOptions&);
Cube loadRaw(const std::string& path, const LoadOptions&);
/// A PLOT3D solution file by its name: NAME.q, or NAMEq.bin beside a NAMExyz.bin.
bool plot3dSolutionName(const std::string& path);

Cube loadSlc(const std::string& path, const LoadOptions&);
Cube loadVtkGrid(const std::string& path, const LoadOptions&);
Cube loadPlot3d(const std::string& path, const LoadOptions&);

} // namespace cubist::volume::detail
