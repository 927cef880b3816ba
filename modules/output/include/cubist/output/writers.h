#pragma once
// Writing images: EXR (every channel, half or float), PNG previews (sRGB 8/16-bit) and MP4
// through OpenCV's FFmpeg writer; frame sequences numbered from a start frame and committed
// atomically (all frames appear, or none).
#include <cubist/core/atomic_file.h>
#include <cubist/core/image.h>
#include <cubist/core/input_file.h>

#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace cubist::output {

enum class Format { Exr, Png, Video };
/// From the extension: .exr; .png; .mp4 .avi .mov .mkv (video). Throws ValueError otherwise.
Format formatFor(const std::string& path);

struct WriteOptions {
    bool exrHalf = true;     ///< EXR channels as HALF (else FLOAT)
    int pngBits = 8;         ///< 8 or 16
    double fps = 24;         ///< video container rate
    int startFrame = 1;      ///< number of the first file of a sequence (1001 in film pipelines)
    /// Previews (PNG, video): values mapped from [lo, hi] to [0, 1] and written without the
    /// sRGB curve (for data fields); unset: colour in linear light, sRGB-encoded.
    std::optional<std::pair<double, double>> previewRange;
    /// The images' R, G, B (and Y) are straight, not multiplied by their A (slice --alpha).
    /// EXR is premultiplied by convention, so the EXR writer multiplies them by A; PNG and
    /// video previews are written straight. Unset: the images are premultiplied already
    /// (rendered frames) and EXR gets them as they are.
    bool straightAlpha = false;
};

/// The image with R, G, B and Y multiplied by A (other channels, A itself included, as they
/// are); the image unchanged when it has no A.
Image premultiplied(const Image&);

/// Writes one EXR file with all of the image's channels (ZIP compression); channels named
/// "id" (or "*.id") are always 32-bit FLOAT so that object ids stay exact. `name`, when
/// given, is the path errors mention (the target of a temporary file).
void writeExr(const Image&, const std::string& file, bool half, const std::string& name = "");
/// Encodes a PNG in memory (R,G,B[,A] if present, else the first channel as grey).
std::vector<unsigned char> encodePng(const Image&, const WriteOptions&);

/// Writes `count` frames to `pattern` (a file for a video or a single frame; a #### or %04d
/// pattern for sequences). Frames must come in order 0..count-1. commit() moves every file
/// into place; destroying the writer uncommitted removes everything it wrote. A video is
/// read back before it is committed (its frame count and size must be what was written: a
/// full disk, for one, leaves a file without its index); a video of odd width or height is
/// padded to even by repeating its last column or row (mp4v needs even sizes).
class FrameWriter {
public:
    /// Throws ValueError for a sequence without a counter, an unknown extension or an output
    /// that is one of `inputs`; IoError for an unwritable folder.
    FrameWriter(std::string pattern, int count, WriteOptions opts,
                const std::vector<std::string>& inputs = {});
    /// The same, checking every frame path against every file the command reads (an input
    /// sequence's frames included: see volume::inputFiles).
    FrameWriter(std::string pattern, int count, WriteOptions opts, const InputSet& inputs);
    ~FrameWriter();
    void write(int index, const Image& img);
    /// Returns the paths written.
    std::vector<std::string> commit();

private:
    struct VideoSink;
    std::string mPattern;
    int mCount;
    WriteOptions mOpts;
    Format mFormat;
    int mNext = 0;
    AtomicFileSet mFiles;
    std::unique_ptr<VideoSink> mVideo;
};

} // namespace cubist::output
