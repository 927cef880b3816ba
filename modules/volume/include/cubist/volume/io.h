#pragma once
// Loading cubes from videos, image and EXR sequences and scientific volumes, and writing
// them as .vdb or .vti. Every error is an IoError or ValueError naming the file.
#include <cubist/core/progress.h>
#include <cubist/core/text.h>
#include <cubist/volume/cube.h>

#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace cubist::volume {

enum class SourceKind {
    Video,         ///< anything OpenCV's FFmpeg back end reads: .mp4 .avi .mov .webm .mkv ...
    ImageSequence, ///< PNG/JPEG/TIFF frames by printf pattern, #### pattern or folder
    ExrSequence,   ///< OpenEXR frames (half or float, RGB/RGBA/Y) by pattern or folder
    Vdb,           ///< OpenVDB file
    VtkImage,      ///< .vti, legacy .vtk structured points, .mha/.mhd, .nrrd/.nhdr
    Raw,           ///< headerless samples: shape and type given in LoadOptions
    Slc,           ///< .slc (8-bit SLC volume, vtkSLCReader)
    VtkGrid,       ///< .vtr, .vts, legacy .vtk rectilinear or structured grid: resampled onto an image
    Plot3d,        ///< binary PLOT3D grid (.xyz .x .g .grd .p3d, or NAMExyz.bin) and its q file: resampled
    Unknown        ///< none of these: loadCube refuses it, naming the formats it reads
};
const char* toString(SourceKind);

/// Every input format loadCube reads, in one line (for refusals); its videos are
/// videoExtensions(), every one.
const std::string& supportedFormats();
/// The extensions (lower case, with the dot) that make a path a video to detectSource.
const std::vector<std::string>& videoExtensions();

/// The PLOT3D solution (q) file beside a grid file by name, or empty when none exists: in the
/// grid's file name the last "xyz" becomes "q" (bluntfinxyz.bin: bluntfinq.bin; grid.xyz:
/// grid.q), else NAME.q for NAME.x, .g, .grd or .p3d.
std::string plot3dSolutionFor(const std::string& grid);

/// Keeps third-party libraries (OpenCV, FFmpeg through OpenCV, VTK, OpenVDB) from printing on
/// stderr: errors reach the user as cubist's one line. Called by every loader; idempotent.
void silenceLibraryLogs();

/// Guesses the kind from the path (extension, pattern, folder contents, LoadOptions::raw, and
/// for a legacy .vtk file the DATASET its header names). Never blocks: only regular files are
/// opened. An extension of no format read is Unknown (a video needs a video extension).
SourceKind detectSource(const std::string& path, bool rawGiven = false);

/// Every file that loading `input` would read, cheaply (no decoding): for a sequence pattern
/// (frame_%04d.png, f.####.exr) the existing files it matches, in frame order; for a folder
/// its frame files (image and EXR extensions); for a MetaImage .mhd the header and its data
/// file; for a PLOT3D grid the grid and its q file beside it (plot3dSolutionFor); otherwise
/// the path itself. Never throws for a missing or unreadable input (it lists
/// what exists), so a command can protect its inputs before it validates them.
std::vector<std::string> inputFiles(const std::string& input);

/// Integer voxel box, inclusive, in index space.
struct VoxelBox {
    std::array<int, 3> min{0, 0, 0}, max{-1, -1, -1};
    bool empty() const { return max[0] < min[0] || max[1] < min[1] || max[2] < min[2]; }
};

struct RawLayout {
    std::array<int, 3> shape{0, 0, 0}; ///< samples along x, y, z (x fastest)
    std::string type;                  ///< uint8 int8 uint16 int16 uint32 int32 float32 float64,
                                       ///< with an optional le/be suffix (default le)
    std::string name = "value";        ///< field name of the grid
    std::int64_t headerBytes = 0;      ///< bytes to skip at the start
};

struct LoadOptions {
    FrameRange frames;  ///< video/sequences: source frames to keep; volumes: z slices
    double scale = 1.0; ///< spatial scale of video frames in (0, 4]; volumes take only 1
    double fps = 0;     ///< frame rate for image sequences (0: 24); overrides a video's when > 0
    std::vector<std::string> fields;  ///< volumes: arrays or grids to load (empty: all)
    std::optional<VoxelBox> window;   ///< .vdb: read only this index box (bounded memory)
    std::optional<RawLayout> raw;     ///< raw files: their layout
    Vec3 spacing{0, 0, 0};            ///< raw: voxel spacing (0: 1)
    bool keepAlpha = true;            ///< RGBA sources: also load an "alpha" grid
    /// .vdb, whole file: read the topology only and each leaf's voxels when first touched
    /// (OpenVDB's delayed loading from a mapped file), so reading a few frames of a long cube
    /// costs those frames. The NaN/Inf check is then the reader's (see readFrame).
    bool delayLoad = false;
    /// Rectilinear and structured grids and PLOT3D: the image they are resampled onto, points
    /// along x, y, z (vtkResampleToImage, linear). {0, 0, 0}: the grid's own point counts (for
    /// several blocks, the most along each axis). Each 1..kMaxVolumeSide; 1 along an axis on
    /// which the grid is flat. Other inputs refuse it.
    std::array<int, 3> resample{0, 0, 0};
    /// PLOT3D: the solution (q) file of the grid; empty: the one beside it (plot3dSolutionFor).
    std::string plot3dQ;
    /// Receives what the user should know about how the input was read (a grid resampled onto
    /// an image, and how many of its points lie outside the grid's domain). Called from the
    /// loading thread; without it nothing is said.
    std::function<void(const std::string&)> note;
    ProgressFn progress;
    /// Videos and image or EXR sequences: hand the cube to `chunkSink` `chunkFrames` frames at
    /// a time (a multiple of 8), each chunk as soon as its frames are decoded, its grids holding
    /// those frames alone at their own t (what ChunkedVdbWriter::add takes); loadCube then
    /// returns the cube's info with empty grids. Memory: one chunk, whatever the length.
    /// 0: the whole cube at once. Other inputs refuse it.
    int chunkFrames = 0;
    std::function<void(const Cube&)> chunkSink;
};

/// Loads a cube. Video and image colour become a Vec3 "color" grid in linear light (sRGB
/// decoded exactly); EXR is taken as linear. Grids (rectilinear, structured, PLOT3D) are
/// resampled onto an image (LoadOptions::resample) whose points outside the grid's domain are
/// 0 in every field; their "vtkValidPointMask" field (1 inside, 0 outside) is always loaded.
/// PLOT3D gives Density, Momentum, StagnationEnergy and VTK's derived Temperature (function
/// 120), Pressure (110) and Velocity (200). Voxels equal to a grid's background (0) are not
/// stored. Throws IoError/ValueError naming the path on any bad input (missing, corrupt,
/// truncated, zero frames, changing frame size, unsupported pixel type, NaN/Inf voxels,
/// frames out of range).
Cube loadCube(const std::string& path, const LoadOptions& options = {});

/// One video's frames one at a time, without building a cube: what a ring buffer of frames
/// streams from (memory one frame, whatever the video's length). Frames are decoded as
/// loadCube decodes them (linear light, exact sRGB). Reading forwards costs one decode a
/// frame; reading an earlier frame reopens the stream. Throws IoError naming the path for a
/// missing or unreadable video, ValueError for a frame out of range or of another size.
class VideoReader {
public:
    explicit VideoReader(const std::string& path);
    ~VideoReader();
    VideoReader(const VideoReader&) = delete;
    VideoReader& operator=(const VideoReader&) = delete;
    int width() const;
    int height() const;
    int frameCount() const; ///< as the container reports it
    double fps() const;
    /// Frame t as width * height * 3 linear RGB floats, row 0 at the top.
    void read(int t, std::vector<float>& rgb);

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

/// A video's cube as its container describes it, decoding only the first frame and the last
/// frame the container claims (as VideoReader does): its info (the size, the frame count the
/// header gives, fps) and an empty colour grid, for `cubist info` and cache keys. The stream
/// itself is not checked: loadCube may still find it shorter. Same errors as VideoReader.
Cube readVideoHeader(const std::string& path);

/// Reads only the header of a .vdb written by cubist (or any .vdb): the cube's info and its
/// fields' names, types and stored ranges. No voxel data is read.
Cube readVdbHeader(const std::string& path);

enum class VdbCompression { None, Zip, Blosc };
struct VdbWriteOptions {
    VdbCompression compression = VdbCompression::Blosc;
    bool half = false; ///< store float data as 16-bit half (lossy, half the size)
};

/// Writes all grids with names and cube metadata that vdb_print and pyopenvdb read.
/// Atomic: a temporary file renamed into place.
void saveVdb(const Cube&, const std::string& path, const VdbWriteOptions& = {});

/// Long cubes (issue 15, item 4): a chunked .vdb, so that reading a window of frames costs the
/// window, not the whole tree (bench_chunks measures it against one file). PATH is an index: a
/// .vdb holding the cube's metadata and, per field, an empty grid with the field's name, type,
/// transform, range and voxel count (so readVdbHeader, `cubist info` and vdb_print read it as
/// any .vdb), plus "cubist_chunk_frames" (K), "cubist_chunk_count" and "cubist_chunk_dir". The
/// folder PATH.chunks-TOKEN beside it holds chunk_NNNNNN.vdb for frames [N, N + K): each an
/// ordinary cubist .vdb with the whole cube's metadata and only those frames' voxels, at their
/// own t (it opens alone in ParaView, in place). loadCube of PATH reads only the chunks that
/// LoadOptions::frames and ::window meet, each clipped, and checks each against the index.
/// Frames go in order, one chunk at a time, so memory is one chunk's, whatever the length.
/// Nothing appears unless finish() succeeds: the chunks are temporaries until then (removed on
/// an error or an interrupt); then the chunks, then the index, are renamed into place, and the
/// chunk folder of an index this one replaces is removed, and so is any other chunk folder of
/// PATH that holds only chunk files and temporaries of processes that are gone (no index names
/// it now). Chunk folders of PATH left by a writer that was killed (kill -9: only temporaries
/// of processes that are gone in them) are removed when a new writer of PATH starts.
class ChunkedVdbWriter {
public:
    /// chunkFrames: K, a multiple of 8 (one leaf deep) in 8..kMaxVolumeSide. `inputs`: files
    /// the path must not name. Throws ValueError / IoError naming the path.
    ChunkedVdbWriter(std::string path, int chunkFrames, const VdbWriteOptions& = {}, std::vector<std::string> inputs = {});
    ~ChunkedVdbWriter();
    ChunkedVdbWriter(const ChunkedVdbWriter&) = delete;
    ChunkedVdbWriter& operator=(const ChunkedVdbWriter&) = delete;
    int chunkFrames() const;
    /// Writes the next chunk (frames [K n, K n + K) for the n-th call): `chunk`'s grids hold
    /// voxels of those frames only (ValueError otherwise), the same fields every time.
    void add(const Cube& chunk);
    /// Commits the chunks and the index (`info`: the whole cube's; its depth must be covered
    /// by the chunks added): prepare(info), then commit().
    void finish(const CubeInfo& info);
    /// The two halves of finish, for files that must appear together or not at all (a
    /// streamed analysis's groups): prepare writes the index as a temporary, the last write
    /// that can fail for want of space (throws as finish); commit renames the chunks, then the
    /// index, into place.
    void prepare(const CubeInfo& info);
    void commit();

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

/// A cube held in memory written chunked (ChunkedVdbWriter's layout), K frames a chunk.
void saveChunkedVdb(const Cube&, const std::string& path, int chunkFrames, const VdbWriteOptions& = {});

/// Frames [first, last] (t in `cube`'s grids) of every grid, moved by `shift` frames (to
/// t + shift), as the chunk ChunkedVdbWriter::add takes: a window computed with margins,
/// cropped to its own frames and put at their place in the whole cube. Leaves are copied whole
/// (first and shift multiples of 8, else ValueError), tiles cut to the frames. Metadata is kept
/// but value_min and value_max, which would describe the frames left out: the caller sets them.
Cube cubeFrames(const Cube& cube, int first, int last, int shift);

/// cubeFrames(cube, first, last, shift) without the copy: the same cube, its leaves moved out
/// of `cube`'s grids (at t in [first, last]), which keep their other leaves, all their tiles
/// (the result's are copies cut to the frames), their metadata and an inactive background
/// tile where each leaf left, so that `cube` then reads 0 there. For a window whose frames go
/// to a chunk while its margins stay, at no extra memory. A grid `cube` does not hold alone
/// (a copy of the cube shares its grid list, the grid or its tree held elsewhere too) is
/// copied as cubeFrames copies it and left as it was. The same errors as cubeFrames, thrown
/// before any leaf moves.
Cube takeFrames(Cube& cube, int first, int last, int shift);

/// Frames a chunk of the .vdb at `path` holds when it is a chunked index, else 0. Reads the
/// header only; the same errors as readVdbHeader.
int vdbChunkFrames(const std::string& path);

/// The headers of a chunked index's chunk files, in frame order, each checked as loadCube
/// checks a chunk before it reads its voxels (a regular .vdb file; the chunk of its frames, as
/// many frames a chunk as the index says; of the index's cube, with its fields): what a cache
/// hit is decided from, reading no voxel. Each cube holds its chunk's info (source: the chunk
/// file) and grids with their metadata, no voxels. Empty for a plain .vdb. Throws IoError or
/// ValueError naming the index or the chunk.
std::vector<Cube> readVdbChunkHeaders(const std::string& path);

/// Writes all fields as point data of a VTK XML ImageData (.vti) for ParaView. Atomic.
void saveVti(const Cube&, const std::string& path, const ProgressFn& progress = {});

/// Throws ValueError naming the field and the first voxel whose value is NaN or Inf.
void checkFinite(const Cube&, const std::string& path);

} // namespace cubist::volume
