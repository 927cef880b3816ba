#include <cubist/core/error.h>
#include <cubist/core/srgb.h>
#include <cubist/core/text.h>
#include <cubist/output/writers.h>

#include "detail/checked_write.h"

#include <Iex.h>
#include <IexErrnoExc.h>
#include <half.h>
#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfOutputFile.h>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace cubist::output {

Format formatFor(const std::string& path)
{
    std::string e = std::filesystem::path(path).extension().string();
    std::transform(e.begin(), e.end(), e.begin(), ::tolower);
    if (e == ".exr") return Format::Exr;
    if (e == ".png") return Format::Png;
    if (e == ".mp4" || e == ".avi" || e == ".mov" || e == ".mkv") return Format::Video;
    throw ValueError(printable(path) + ": output extension '" + printable(e) + "' is not one of .exr .png .mp4 .avi .mov .mkv");
}

Image premultiplied(const Image& img)
{
    const int a = img.channelIndex("A");
    if (a < 0) return img;
    Image out = img;
    std::vector<int> colour;
    for (const char* c : {"R", "G", "B", "Y"})
        if (img.channelIndex(c) >= 0) colour.push_back(img.channelIndex(c));
    const std::size_t nc = img.channels.size(), n = std::size_t(img.width) * img.height;
    for (std::size_t i = 0; i < n; ++i) {
        float* p = &out.data[i * nc];
        for (int c : colour) p[c] *= p[a];
    }
    return out;
}

void writeExr(const Image& img, const std::string& file, bool half, const std::string& name)
{
    const std::string& shown = name.empty() ? file : name;
    if (img.width <= 0 || img.height <= 0 || img.channels.empty())
        throw ValueError(printable(shown) + ": image is empty");
    try {
        Imf::Header hdr(img.width, img.height);
        hdr.compression() = Imf::ZIP_COMPRESSION;
        Imf::FrameBuffer fb;
        const std::size_t nc = img.channels.size();
        const std::size_t n = std::size_t(img.width) * img.height;
        // Each channel in its own plane. OpenEXR does not convert FLOAT buffers to HALF
        // channels, so halves are converted here; "id" channels stay FLOAT (integers up to
        // 2^24 exact, where half holds only up to 2048).
        std::vector<Imath::half> halves;
        std::vector<float> floats;
        std::vector<bool> isHalf(nc);
        for (std::size_t c = 0; c < nc; ++c) {
            const std::string& nm = img.channels[c];
            const bool id = nm == "id" || (nm.size() > 3 && nm.compare(nm.size() - 3, 3, ".id") == 0);
            isHalf[c] = half && !id;
        }
        // Half holds finite values up to 65504, and rounds to nearest: from 65520 on a value
        // would be written as Inf with no word said (below it, it becomes 65504). Refused
        // before the file is opened (a sequence then commits nothing).
        constexpr float kHalfInf = 65520.0f;
        for (std::size_t c = 0; c < nc; ++c) {
            if (!isHalf[c]) continue;
            for (std::size_t i = 0; i < n; ++i) {
                const float v = img.data[i * nc + c];
                if (std::fabs(v) >= kHalfInf) { // NaN compares false and passes: it stays NaN
                    char buf[64];
                    std::snprintf(buf, sizeof buf, "%g", double(v));
                    throw ValueError(printable(shown) + ": value " + buf + " in channel " + printable(img.channels[c]) +
                                     " at pixel " + std::to_string(i % std::size_t(img.width)) + "," +
                                     std::to_string(i / std::size_t(img.width)) +
                                     " is beyond half float's range of +-65504 (expected WriteOptions::exrHalf = false for 32-bit EXR)");
                }
            }
        }
        halves.resize(n * nc);
        floats.resize(n * nc);
        for (std::size_t c = 0; c < nc; ++c)
            for (std::size_t i = 0; i < n; ++i) {
                if (isHalf[c]) halves[c * n + i] = Imath::half(img.data[i * nc + c]);
                else floats[c * n + i] = img.data[i * nc + c];
            }
        for (std::size_t c = 0; c < nc; ++c) {
            const Imf::PixelType t = isHalf[c] ? Imf::HALF : Imf::FLOAT;
            const std::size_t elem = isHalf[c] ? sizeof(Imath::half) : sizeof(float);
            const char* base = isHalf[c] ? reinterpret_cast<const char*>(halves.data() + c * n)
                                         : reinterpret_cast<const char*>(floats.data() + c * n);
            hdr.channels().insert(img.channels[c], Imf::Channel(t));
            fb.insert(img.channels[c], Imf::Slice(t, const_cast<char*>(base), elem, elem * std::size_t(img.width)));
        }
        Imf::OutputFile out(file.c_str(), hdr);
        out.setFrameBuffer(fb);
        out.writePixels(img.height);
    } catch (const Iex::EnospcExc&) {
        throw IoError(printable(shown) + ": cannot write (" + std::strerror(ENOSPC) + ")");
    } catch (const Iex::ErrnoExc&) {
        // OpenEXR's text names the temporary file; the errno it came from says the same
        const int e = errno;
        throw IoError(printable(shown) + ": cannot write (" + (e ? std::strerror(e) : "I/O error") + ")");
    } catch (const Iex::BaseExc&) {
        throw IoError(printable(shown) + ": cannot write EXR (OpenEXR refused the image)");
    }
}

namespace {

/// 8- or 16-bit preview in OpenCV's BGR(A) order.
cv::Mat previewMat(const Image& img, const WriteOptions& o, bool allowAlpha)
{
    const int bits = o.pngBits == 16 ? 16 : 8;
    const int r = img.channelIndex("R"), g = img.channelIndex("G"), b = img.channelIndex("B");
    const int a = allowAlpha ? img.channelIndex("A") : -1;
    const bool rgb = r >= 0 && g >= 0 && b >= 0;
    const int outCh = rgb ? (a >= 0 ? 4 : 3) : 1;
    cv::Mat m(img.height, img.width, CV_MAKETYPE(bits == 8 ? CV_8U : CV_16U, outCh));
    const int src[4] = {rgb ? b : 0, g, r, a}; // BGRA
    const double maxCode = bits == 8 ? 255.0 : 65535.0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x)
            for (int c = 0; c < outCh; ++c) {
                float v = img.at(x, y, src[c]);
                std::uint16_t code;
                if (c == 3) { // alpha is linear coverage
                    code = std::uint16_t(std::lround(std::clamp(v, 0.0f, 1.0f) * maxCode));
                } else if (o.previewRange) {
                    const auto [lo, hi] = *o.previewRange;
                    const double t = hi > lo ? (v - lo) / (hi - lo) : 0.0;
                    code = std::uint16_t(std::lround(std::clamp(t, 0.0, 1.0) * maxCode));
                } else {
                    code = encodeSrgb(v, bits);
                }
                if (bits == 8) m.ptr<std::uint8_t>(y)[x * outCh + c] = std::uint8_t(code);
                else m.ptr<std::uint16_t>(y)[x * outCh + c] = code;
            }
    return m;
}

} // namespace

std::vector<unsigned char> encodePng(const Image& img, const WriteOptions& o)
{
    if (img.width <= 0 || img.height <= 0 || img.channels.empty())
        throw ValueError("PNG: image is empty");
    std::vector<unsigned char> buf;
    if (!cv::imencode(".png", previewMat(img, o, true), buf)) throw IoError("PNG encoding failed");
    return buf;
}

struct FrameWriter::VideoSink {
    cv::VideoWriter writer;
    int width = 0, height = 0;         ///< of the images
    int codedWidth = 0, codedHeight = 0; ///< even, as mp4v needs
    int written = 0;
};

namespace {
/// FFmpeg and OpenCV print their own diagnostics on stderr; cubist's error line says what went
/// wrong, so they stay quiet unless the user asked for their logs (the variables set).
void quietVideoLibraries()
{
    setenv("OPENCV_FFMPEG_LOGLEVEL", "-8", 0); // AV_LOG_QUIET
    if (!std::getenv("OPENCV_LOG_LEVEL"))
        cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
}

} // namespace

namespace {
InputSet toSet(const std::vector<std::string>& inputs)
{
    InputSet s;
    s.add(inputs);
    return s;
}
} // namespace

FrameWriter::FrameWriter(std::string pattern, int count, WriteOptions opts,
                         const std::vector<std::string>& inputs)
    : FrameWriter(std::move(pattern), count, opts, toSet(inputs))
{
}

FrameWriter::FrameWriter(std::string pattern, int count, WriteOptions opts, const InputSet& inputs)
    : mPattern(std::move(pattern)), mCount(count), mOpts(opts), mFormat(formatFor(mPattern))
{
    if (count < 1) throw ValueError(printable(mPattern) + ": nothing to write (0 frames)");
    const bool seq = isSequencePattern(mPattern);
    if (mFormat == Format::Video) {
        if (seq) throw ValueError(printable(mPattern) + ": a video file takes no frame counter");
        // Checked before anything is written: FFmpeg refuses a rate of 0 (a volume's) only
        // when the first frame arrives, as "cannot open a video writer".
        if (!(opts.fps > 0 && opts.fps <= 1e6))
            throw ValueError(printable(mPattern) + ": frame rate " + (std::ostringstream() << opts.fps).str() +
                             " (expected a frame rate in (0, 1000000])");
        quietVideoLibraries();
        inputs.check(mPattern);
        mFiles.add(mPattern);
    } else {
        if (!seq && count > 1)
            throw ValueError(printable(mPattern) + ": " + std::to_string(count) +
                             " frames need a counter in the name, e.g. frame.####.exr");
        for (int i = 0; i < count; ++i) {
            const std::string path = expandPattern(mPattern, opts.startFrame + i);
            inputs.check(path);
        }
        for (int i = 0; i < count; ++i) {
            const std::string path = expandPattern(mPattern, opts.startFrame + i);
            mFiles.add(path);
        }
    }
}

FrameWriter::~FrameWriter()
{
    if (mVideo) mVideo->writer.release();
}

void FrameWriter::write(int index, const Image& img)
{
    if (index != mNext || index >= mCount)
        throw ValueError(printable(mPattern) + ": frame " + std::to_string(index) + " written out of order");
    ++mNext;
    if (mFormat == Format::Video) {
        AtomicFile& f = *mFiles.begin();
        if (!mVideo) {
            if (img.width <= 0 || img.height <= 0 || img.channels.empty())
                throw ValueError(printable(mPattern) + ": image is empty");
            mVideo = std::make_unique<VideoSink>();
            mVideo->width = img.width;
            mVideo->height = img.height;
            mVideo->codedWidth = img.width + (img.width & 1);
            mVideo->codedHeight = img.height + (img.height & 1);
            // mp4v is in every FFmpeg build; H.264 would need an encoder Debian may lack.
            const int fourcc = cv::VideoWriter::fourcc('m', 'p', '4', 'v');
            try {
                mVideo->writer.open(f.tempPath(), cv::CAP_FFMPEG, fourcc, mOpts.fps,
                                    cv::Size(mVideo->codedWidth, mVideo->codedHeight), true);
            } catch (const cv::Exception&) {
            }
            if (!mVideo->writer.isOpened())
                throw IoError(printable(mPattern) + ": cannot open a video writer (FFmpeg mp4v, " +
                              std::to_string(mVideo->codedWidth) + "x" +
                              std::to_string(mVideo->codedHeight) + ")");
        }
        if (img.width != mVideo->width || img.height != mVideo->height)
            throw ValueError(printable(mPattern) + ": frame size changed within the video");
        WriteOptions o = mOpts;
        o.pngBits = 8;
        cv::Mat m = previewMat(img, o, false);
        if (m.channels() == 1) cv::cvtColor(m, m, cv::COLOR_GRAY2BGR);
        if (mVideo->codedWidth != m.cols || mVideo->codedHeight != m.rows)
            cv::copyMakeBorder(m, m, 0, mVideo->codedHeight - m.rows, 0, mVideo->codedWidth - m.cols,
                               cv::BORDER_REPLICATE);
        try {
            mVideo->writer.write(m);
        } catch (const cv::Exception&) {
            throw IoError(printable(mPattern) + ": cannot write (" +
                          detail::writeFailure(f.tempPath(), "the video encoder failed") + ")");
        }
        ++mVideo->written;
        return;
    }
    AtomicFile& f = mFiles.begin()[index];
    if (mFormat == Format::Exr) {
        writeExr(mOpts.straightAlpha ? premultiplied(img) : img, f.tempPath(), mOpts.exrHalf, f.target());
    } else {
        const auto bytes = encodePng(img, mOpts);
        detail::writeChecked(f.tempPath(), f.target(), bytes.data(), bytes.size());
    }
}

std::vector<std::string> FrameWriter::commit()
{
    if (mNext != mCount)
        throw ValueError(printable(mPattern) + ": only " + std::to_string(mNext) + " of " +
                         std::to_string(mCount) + " frames were written");
    if (mVideo) {
        mVideo->writer.release();
        // FFmpeg's writer reports no I/O errors: read the file back (the index is written
        // last, so a full disk loses it) before it replaces anything.
        const std::string tmp = mFiles.begin()->tempPath();
        cv::VideoCapture cap;
        try {
            cap.open(tmp, cv::CAP_FFMPEG);
        } catch (const cv::Exception&) {
        }
        const bool opened = cap.isOpened();
        const int frames = opened ? int(cap.get(cv::CAP_PROP_FRAME_COUNT)) : 0;
        const int w = opened ? int(cap.get(cv::CAP_PROP_FRAME_WIDTH)) : 0;
        const int h = opened ? int(cap.get(cv::CAP_PROP_FRAME_HEIGHT)) : 0;
        cap.release();
        if (!opened)
            throw IoError(printable(mPattern) + ": cannot write (" +
                          detail::writeFailure(tmp, "the video written does not read back") + ")");
        if (frames != mVideo->written || w != mVideo->codedWidth || h != mVideo->codedHeight)
            throw IoError(printable(mPattern) + ": cannot write (" +
                          detail::writeFailure(tmp, "the video written reads back as " + std::to_string(frames) +
                                                " frames of " + std::to_string(w) + "x" + std::to_string(h) +
                                                ", not " + std::to_string(mVideo->written) + " of " +
                                                std::to_string(mVideo->codedWidth) + "x" +
                                                std::to_string(mVideo->codedHeight)) +
                          ")");
    }
    std::vector<std::string> paths;
    for (auto it = mFiles.begin(); it != mFiles.end(); ++it) paths.push_back(it->target());
    mFiles.commit();
    return paths;
}

} // namespace cubist::output
