// Videos (OpenCV's FFmpeg back end) and PNG/JPEG/TIFF image sequences.
#include "detail/loaders.h"

#include "detail/quiet.h"

#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/core/memory.h>
#include <cubist/core/srgb.h>
#include <cubist/volume/precheck.h>
#include <cubist/volume/vdb.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

namespace cubist::volume::detail {
namespace {

/// Converts an 8- or 16-bit image with 1-4 channels (OpenCV's BGR order) to linear RGB and
/// alpha. Throws ValueError for any other pixel type.
void decodePixels(const cv::Mat& m, std::vector<float>& rgb, std::vector<float>& alpha,
                  bool& hasAlpha, const std::string& where)
{
    int bits = 0;
    if (m.depth() == CV_8U) bits = 8;
    else if (m.depth() == CV_16U) bits = 16;
    else
        throw ValueError(printable(where) + ": unsupported pixel type (depth code " +
                         std::to_string(m.depth()) + "); expected 8- or 16-bit unsigned");
    const int ch = m.channels();
    if (ch < 1 || ch > 4)
        throw ValueError(printable(where) + ": " + std::to_string(ch) + " channels; expected 1 to 4");
    const auto& lut = srgbDecodeTable(bits);
    const std::size_t n = std::size_t(m.cols) * m.rows;
    rgb.resize(n * 3);
    hasAlpha = ch == 2 || ch == 4;
    alpha.resize(hasAlpha ? n : 0);
    if (ch == 3 && bits == 8) { // the common case, one tight loop
        const float* t = lut.data();
        for (int y = 0; y < m.rows; ++y) {
            const std::uint8_t* s = m.ptr<std::uint8_t>(y);
            float* o = &rgb[std::size_t(y) * m.cols * 3];
            for (int x = 0; x < m.cols; ++x, s += 3, o += 3) { // BGR -> RGB
                o[0] = t[s[2]];
                o[1] = t[s[1]];
                o[2] = t[s[0]];
            }
        }
        return;
    }
    for (int y = 0; y < m.rows; ++y) {
        for (int x = 0; x < m.cols; ++x) {
            unsigned v[4] = {0, 0, 0, 0};
            for (int c = 0; c < ch; ++c)
                v[c] = bits == 8 ? m.ptr<std::uint8_t>(y)[x * ch + c]
                                 : m.ptr<std::uint16_t>(y)[x * ch + c];
            const std::size_t i = std::size_t(y) * m.cols + x;
            float* o = &rgb[i * 3];
            if (ch <= 2) {
                o[0] = o[1] = o[2] = lut[v[0]];
            } else { // BGR(A) -> RGB
                o[0] = lut[v[2]];
                o[1] = lut[v[1]];
                o[2] = lut[v[0]];
            }
            if (hasAlpha) {
                const double maxCode = double((1u << bits) - 1);
                alpha[i] = float(double(v[ch - 1]) / maxCode); // alpha is linear coverage
            }
        }
    }
}

/// Width and height from a PNG's IHDR chunk (false when `file` is not a PNG), so that a
/// header claiming 2^30 x 2^30 pixels is refused before OpenCV allocates them.
bool pngSize(const std::string& file, std::uint32_t& w, std::uint32_t& h)
{
    std::ifstream in(file, std::ios::binary);
    unsigned char b[24];
    if (!in.read(reinterpret_cast<char*>(b), 24)) return false;
    static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    if (std::memcmp(b, sig, 8) != 0 || std::memcmp(b + 12, "IHDR", 4) != 0) return false;
    w = std::uint32_t(b[16]) << 24 | std::uint32_t(b[17]) << 16 | std::uint32_t(b[18]) << 8 | b[19];
    h = std::uint32_t(b[20]) << 24 | std::uint32_t(b[21]) << 16 | std::uint32_t(b[22]) << 8 | b[23];
    return true;
}

/// Opens a capture through FFmpeg; OpenCV's exceptions are said in cubist's words.
void openCapture(cv::VideoCapture& cap, const std::string& path)
{
    silenceLibraryLogs();
    try {
        MuteStderr quiet; // FFmpeg's own lines, whatever its log level
        cap.open(path, cv::CAP_FFMPEG);
    } catch (const cv::Exception&) {
        throw IoError(printable(path) + ": cannot open as video (corrupt, truncated or unsupported codec)");
    }
    if (!cap.isOpened())
        throw IoError(printable(path) + ": cannot open as video (corrupt, truncated or unsupported codec)");
}

bool readFrame(cv::VideoCapture& cap, cv::Mat& frame, bool decode = true)
{
    try {
        return decode ? cap.read(frame) && !frame.empty() : cap.grab();
    } catch (const cv::Exception&) {
        return false;
    }
}

} // namespace

Cube loadVideo(const std::string& path, const LoadOptions& opts)
{
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw IoError(printable(path) + ": no such file");
    requireRegularFile(path, "video");
    cv::VideoCapture cap;
    openCapture(cap, path);
    const int reported = int(cap.get(cv::CAP_PROP_FRAME_COUNT));
    const double fps = cap.get(cv::CAP_PROP_FPS);
    const int first = opts.frames.first;
    const int wanted = opts.frames.last; // -1: all
    FrameAccumulator acc(path, opts);
    {
        CubeInfo ci;
        ci.fps = opts.fps > 0 ? opts.fps : (fps > 0 ? fps : 24.0);
        ci.firstFrame = first;
        ci.sourceFrames = std::max(reported, 0);
        ci.source = path;
        acc.setChunkInfo(ci);
    }
    std::vector<float> rgb, alpha;
    cv::Mat frame;
    int index = 0;
    const std::int64_t total = wanted >= 0 ? wanted + 1 : std::max(reported, 1);
    {
        // the cube the container says it holds, before the first frame is decoded
        const double w = cap.get(cv::CAP_PROP_FRAME_WIDTH), h = cap.get(cv::CAP_PROP_FRAME_HEIGHT);
        if (w >= 1 && h >= 1 && w <= double(kMaxVolumeSide) && h <= double(kMaxVolumeSide) &&
            opts.scale > 0 && opts.scale <= 4) {
            const double sw = std::max(1.0, std::round(w * opts.scale)), sh = std::max(1.0, std::round(h * opts.scale));
            double n = double(std::max<std::int64_t>(1, total - first));
            if (opts.chunkFrames > 0) n = std::min(n, double(opts.chunkFrames)); // one chunk held
            checkMemory(sw * sh * n * 3 * 4 + sw * sh * 3 * 4 * 8 + w * h * 3 * 5,
                        printable(path) + ": a " + std::to_string(std::int64_t(sw)) + "x" +
                            std::to_string(std::int64_t(sh)) + "x" + std::to_string(std::int64_t(n)) + " cube");
        }
    }
    for (;; ++index) {
        if (wanted >= 0 && index > wanted) break;
        if (index < first) {
            if (!readFrame(cap, frame, false)) break;
            continue;
        }
        if (!readFrame(cap, frame)) break;
        bool hasAlpha = false;
        decodePixels(frame, rgb, alpha, hasAlpha, path);
        acc.add(frame.cols, frame.rows, rgb.data(), hasAlpha ? alpha.data() : nullptr, path);
        reportProgress(opts.progress, index + 1, total);
    }
    const int decoded = index; // frames the stream delivered (up to the range end)
    if (decoded == 0) throw ValueError(printable(path) + ": video has zero frames (expected at least one)");
    if (first >= decoded || (wanted >= 0 && wanted >= decoded))
        throw ValueError(printable(path) + ": LoadOptions::frames " + std::to_string(first) + ":" +
                         (wanted < 0 ? std::string() : std::to_string(wanted)) +
                         " is out of range; the video has frames 0:" + std::to_string(decoded - 1));
    if (wanted < 0 && reported > 1 && decoded < reported - 1)
        throw IoError(printable(path) + ": stream ends after " + std::to_string(decoded) +
                      " frames but the container says " + std::to_string(reported) +
                      " (truncated or corrupt file?)");
    CubeInfo info;
    info.fps = opts.fps > 0 ? opts.fps : (fps > 0 ? fps : 24.0);
    info.firstFrame = first;
    info.sourceFrames = wanted < 0 ? decoded : std::max(decoded, reported);
    info.source = path;
    return acc.finish(info);
}

Cube loadImageSequence(const std::string& path, const LoadOptions& opts)
{
    silenceLibraryLogs();
    return loadSequence(path, imageExtensions(), opts, [](const std::string& file, DecodedFrame& f) {
        requireRegularFile(file, "image");
        std::uint32_t pw = 0, ph = 0;
        if (pngSize(file, pw, ph)) {
            if (pw < 1 || ph < 1 || pw > kMaxVolumeSide || ph > kMaxVolumeSide)
                throw IoError(printable(file) + ": PNG header says " + std::to_string(pw) + "x" + std::to_string(ph) +
                              " pixels (expected each side 1 to " + std::to_string(kMaxVolumeSide) + ")");
            // OpenCV's 16-bit RGBA, then linear RGB and alpha floats
            checkMemory(double(pw) * ph * (8 + 16),
                        printable(file) + ": a " + std::to_string(pw) + "x" + std::to_string(ph) + " frame");
        }
        cv::Mat m;
        try {
            MuteStderr quiet; // libpng and libtiff print their warnings and errors themselves
            m = cv::imread(file, cv::IMREAD_UNCHANGED);
        } catch (const cv::Exception&) {
            m.release();
        }
        if (m.empty()) throw IoError(printable(file) + ": cannot decode image (corrupt or not an image)");
        decodePixels(m, f.rgb, f.alpha, f.hasAlpha, file);
        f.width = m.cols;
        f.height = m.rows;
    });
}

} // namespace cubist::volume::detail

namespace cubist::volume {

struct VideoReader::Impl {
    std::string path;
    cv::VideoCapture cap;
    int next = 0; // the frame the next read() returns
    int W = 0, H = 0, count = 0;
    double fps = 24;
    cv::Mat frame;
    std::vector<float> alpha;

    void open()
    {
        cap.release();
        detail::openCapture(cap, path);
        next = 0;
    }
};

VideoReader::VideoReader(const std::string& path) : mImpl(std::make_unique<Impl>())
{
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw IoError(printable(path) + ": no such file");
    requireRegularFile(path, "video");
    mImpl->path = path;
    mImpl->open();
    mImpl->count = int(mImpl->cap.get(cv::CAP_PROP_FRAME_COUNT));
    const double fps = mImpl->cap.get(cv::CAP_PROP_FPS);
    if (fps > 0 && fps <= 1e6) mImpl->fps = fps;
    if (!detail::readFrame(mImpl->cap, mImpl->frame))
        throw ValueError(printable(path) + ": video has zero frames (expected at least one)");
    mImpl->W = mImpl->frame.cols;
    mImpl->H = mImpl->frame.rows;
    mImpl->count = std::max(mImpl->count, 1);
    // Containers may report a frame more than the stream holds (loadCube tolerates one): if
    // the last reported frame cannot be read, the video ends one frame earlier.
    if (mImpl->count > 1) {
        cv::Mat last;
        try {
            mImpl->cap.set(cv::CAP_PROP_POS_FRAMES, double(mImpl->count - 1));
        } catch (const cv::Exception&) {
        }
        if (!detail::readFrame(mImpl->cap, last)) --mImpl->count;
    }
    mImpl->open(); // back to frame 0
}

VideoReader::~VideoReader() = default;
int VideoReader::width() const { return mImpl->W; }
int VideoReader::height() const { return mImpl->H; }
int VideoReader::frameCount() const { return mImpl->count; }
double VideoReader::fps() const { return mImpl->fps; }

void VideoReader::read(int t, std::vector<float>& rgb)
{
    Impl& m = *mImpl;
    const std::string file = printable(m.path);
    if (t < 0 || t >= m.count)
        throw ValueError(file + ": frame " + std::to_string(t) + " is outside 0.." + std::to_string(m.count - 1));
    if (t < m.next) m.open(); // streams only run forwards: start again
    for (; m.next < t; ++m.next)
        if (!detail::readFrame(m.cap, m.frame, false))
            throw IoError(file + ": stream ends after " + std::to_string(m.next) + " frames (truncated?)");
    if (!detail::readFrame(m.cap, m.frame))
        throw IoError(file + ": stream ends after " + std::to_string(t) + " frames (truncated?)");
    ++m.next;
    if (m.frame.cols != m.W || m.frame.rows != m.H)
        throw ValueError(file + ": frame " + std::to_string(t) + " is " + std::to_string(m.frame.cols) + "x" +
                         std::to_string(m.frame.rows) + ", expected " + std::to_string(m.W) + "x" + std::to_string(m.H));
    bool hasAlpha = false;
    detail::decodePixels(m.frame, rgb, m.alpha, hasAlpha, m.path);
}

Cube readVideoHeader(const std::string& path)
{
    VideoReader r(path); // the container's header, the first frame and the last it claims
    CubeInfo info;
    info.kind = "video";
    info.colorSpace = "linear-srgb";
    info.width = r.width();
    info.height = r.height();
    info.depth = r.frameCount();
    info.firstFrame = 0;
    info.sourceFrames = r.frameCount();
    info.fps = r.fps();
    info.source = path;
    Cube cube;
    cube.info = info;
    auto g = openvdb::Vec3SGrid::create(); // named, empty: the field a decode would hold
    g->setName(kColorField);
    g->setTransform(cubeTransform(info));
    setGrid(cube, g);
    return cube;
}

} // namespace cubist::volume
