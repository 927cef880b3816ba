#include "detail/loaders.h"

#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/core/memory.h>
#include <cubist/volume/vdb.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <opencv2/imgproc.hpp>
#include <regex>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

namespace fs = std::filesystem;

namespace cubist::volume::detail {

FrameAccumulator::FrameAccumulator(std::string path, const LoadOptions& opts)
    : mPath(std::move(path)), mOpts(opts)
{
    if (!(opts.scale > 0.0 && opts.scale <= 4.0))
        throw ValueError(printable(mPath) + ": LoadOptions::scale " + std::to_string(opts.scale) +
                         " is outside (0, 4]");
    if (opts.chunkFrames != 0 && (opts.chunkFrames < 8 || opts.chunkFrames % 8 != 0 || !opts.chunkSink))
        throw ValueError(printable(mPath) + ": LoadOptions::chunkFrames " + std::to_string(opts.chunkFrames) +
                         " (expected a multiple of 8, with a chunkSink)");
    mChunkInfo.firstFrame = std::max(0, opts.frames.first);
    mChunkInfo.source = mPath;
}

void FrameAccumulator::add(int w, int h, const float* rgb, const float* alpha,
                           const std::string& where)
{
    if (w <= 0 || h <= 0) throw IoError(printable(where) + ": frame has no pixels");
    if (mCount == 0) {
        mSrcW = w;
        mSrcH = h;
        mW = std::max(1, int(std::lround(w * mOpts.scale)));
        mH = std::max(1, int(std::lround(h * mOpts.scale)));
        mHasAlpha = alpha != nullptr && mOpts.keepAlpha;
        mColor = std::make_unique<SlabBuilder>(mW, mH, 3, kColorField, mPath);
        if (mHasAlpha) mAlpha = std::make_unique<SlabBuilder>(mW, mH, 1, kAlphaField, mPath);
    } else if (w != mSrcW || h != mSrcH) {
        throw ValueError(printable(where) + ": frame " + std::to_string(mCount) + " is " +
                         std::to_string(w) + "x" + std::to_string(h) + ", expected " +
                         std::to_string(mSrcW) + "x" + std::to_string(mSrcH) +
                         " like the first frame");
    } else if ((alpha != nullptr && mOpts.keepAlpha) != mHasAlpha) {
        throw ValueError(printable(where) + ": frame " + std::to_string(mCount) +
                         (mHasAlpha ? " has no alpha channel" : " has an alpha channel") +
                         ", unlike the first frame");
    }
    // The cube grows a frame at a time (a stream may hold more than its container says):
    // its voxels stay within the memory budget.
    // (in chunks: the chunk being built)
    const int held = mCount - mChunkStart + 1;
    checkMemory(double(mW) * mH * double(held) * (mHasAlpha ? 4 : 3) * sizeof(float),
                printable(mPath) + ": a " + std::to_string(mW) + "x" + std::to_string(mH) + "x" +
                    std::to_string(held) + " cube");
    const float* c = rgb;
    const float* a = alpha;
    if (mW != w || mH != h) {
        // Resampling in linear light: INTER_AREA averages when shrinking.
        const int mode = mOpts.scale < 1.0 ? cv::INTER_AREA : cv::INTER_LINEAR;
        try {
            cv::Mat src(h, w, CV_32FC3, const_cast<float*>(rgb));
            mScaled.resize(std::size_t(mW) * mH * 3);
            cv::Mat dst(mH, mW, CV_32FC3, mScaled.data());
            cv::resize(src, dst, dst.size(), 0, 0, mode);
            c = mScaled.data();
            if (mHasAlpha) {
                cv::Mat sa(h, w, CV_32FC1, const_cast<float*>(alpha));
                mScaledA.resize(std::size_t(mW) * mH);
                cv::Mat da(mH, mW, CV_32FC1, mScaledA.data());
                cv::resize(sa, da, da.size(), 0, 0, mode);
                a = mScaledA.data();
            }
        } catch (const cv::Exception&) {
            throw ValueError(printable(where) + ": cannot scale a " + std::to_string(w) + "x" + std::to_string(h) +
                             " frame to " + std::to_string(mW) + "x" + std::to_string(mH) + " (LoadOptions::scale " +
                             std::to_string(mOpts.scale) + ")");
        }
    }
    mColor->addSlice(c);
    if (mHasAlpha) mAlpha->addSlice(a);
    ++mCount;
    if (mOpts.chunkFrames > 0 && mCount - mChunkStart == mOpts.chunkFrames) emitChunk(mChunkInfo);
}

Cube FrameAccumulator::cubeOf(CubeInfo info, int depth)
{
    Cube cube;
    info.kind = "video";
    info.width = mW;
    info.height = mH;
    info.depth = depth;
    info.scale = mOpts.scale;
    info.colorSpace = "linear-srgb";
    if (info.source.empty()) info.source = mPath;
    cube.info = info;
    auto xf = cubeTransform(info);
    auto g = mColor->finish();
    g->setTransform(xf);
    setGrid(cube, g);
    if (mAlpha) {
        auto ga = mAlpha->finish();
        ga->setTransform(xf);
        setGrid(cube, ga);
    }
    return cube;
}

void FrameAccumulator::emitChunk(const CubeInfo& info)
{
    // the chunk's own cube: frames [mChunkStart, mCount) at their own t, a depth that covers them
    const Cube chunk = cubeOf(info, mCount);
    mOpts.chunkSink(chunk);
    mChunkStart = mCount;
    mColor = std::make_unique<SlabBuilder>(mW, mH, 3, kColorField, mPath, mCount);
    if (mHasAlpha) mAlpha = std::make_unique<SlabBuilder>(mW, mH, 1, kAlphaField, mPath, mCount);
}

Cube FrameAccumulator::finish(CubeInfo info)
{
    if (mCount == 0) throw ValueError(printable(mPath) + ": no frames to load (expected at least one)");
    if (mOpts.chunkFrames <= 0) return cubeOf(info, mCount);
    if (mCount > mChunkStart) emitChunk(info);
    // the info alone: the builders emitChunk left are empty, so the grids only name the fields
    return cubeOf(info, mCount);
}

Cube loadSequence(const std::string& path, const std::vector<std::string>& exts, const LoadOptions& opts,
                  const std::function<void(const std::string&, DecodedFrame&)>& decode)
{
    const auto files = listSequence(path, exts);
    const auto range = selectFrames(opts.frames, int(files.size()), path);
    const int first = range.first, last = range.second; // not a structured binding: lambdas capture these (C++17)
    FrameAccumulator acc(path, opts);
    {
        CubeInfo ci;
        ci.fps = opts.fps > 0 ? opts.fps : 24.0;
        ci.firstFrame = first;
        ci.sourceFrames = int(files.size());
        ci.source = path;
        acc.setChunkInfo(ci);
    }
    // Batches of a few frames per core: decoding runs in parallel, building in order.
    const int batch = std::max(2, 2 * int(tbb::this_task_arena::max_concurrency()));
    std::vector<DecodedFrame> frames(batch);
    std::vector<std::exception_ptr> errors(batch);
    // The first frame alone gives the size of the cube: it is checked against the memory
    // budget before the others are decoded.
    decode(files[first], frames[0]);
    {
        const DecodedFrame& f = frames[0];
        const double sw = std::max(1.0, std::round(f.width * opts.scale)), sh = std::max(1.0, std::round(f.height * opts.scale));
        const int n = opts.chunkFrames > 0 ? std::min(opts.chunkFrames, last - first + 1) : last - first + 1;
        checkMemory(sw * sh * n * ((f.hasAlpha && opts.keepAlpha) ? 4 : 3) * sizeof(float) +
                        double(f.width) * f.height * 16 * batch,
                    printable(path) + ": a " + std::to_string(std::int64_t(sw)) + "x" + std::to_string(std::int64_t(sh)) +
                        "x" + std::to_string(n) + " cube");
    }
    for (int b0 = first; b0 <= last; b0 += batch) {
        const int n = std::min(batch, last - b0 + 1);
        tbb::parallel_for(0, n, [&](int i) {
            errors[i] = nullptr;
            if (b0 == first && i == 0) return; // decoded above
            try {
                decode(files[b0 + i], frames[i]);
            } catch (...) {
                errors[i] = std::current_exception();
            }
        });
        for (int i = 0; i < n; ++i) {
            if (errors[i]) std::rethrow_exception(errors[i]);
            const DecodedFrame& f = frames[i];
            acc.add(f.width, f.height, f.rgb.data(), f.hasAlpha ? f.alpha.data() : nullptr, files[b0 + i]);
            reportProgress(opts.progress, b0 + i - first + 1, last - first + 1);
        }
    }
    CubeInfo info;
    info.fps = opts.fps > 0 ? opts.fps : 24.0;
    info.firstFrame = first;
    info.sourceFrames = int(files.size());
    info.source = path;
    return acc.finish(info);
}

const std::vector<std::string>& imageExtensions()
{
    static const std::vector<std::string> e{".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp"};
    return e;
}

const std::vector<std::string>& exrExtensions()
{
    static const std::vector<std::string> e{".exr"};
    return e;
}

static bool hasExt(const fs::path& p, const std::vector<std::string>& exts)
{
    std::string e = p.extension().string();
    std::transform(e.begin(), e.end(), e.begin(), ::tolower);
    return std::find(exts.begin(), exts.end(), e) != exts.end();
}

std::map<long long, std::string> matchPattern(const std::string& path, std::vector<std::string>* overlong)
{
    std::map<long long, std::string> byNumber;
    const fs::path p(path);
    const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
    const std::string name = p.filename().string();
    // Turn the file-name pattern into a regex with one number group.
    std::smatch m;
    static const std::regex counter("(#+)|%(0?)([0-9]*)d");
    if (!std::regex_search(name, m, counter)) return byNumber;
    auto quote = [](const std::string& s) {
        return std::regex_replace(s, std::regex(R"([.^$|()\[\]{}*+?\\])"), R"(\$&)");
    };
    const std::regex fileRe(quote(m.prefix().str()) + "([0-9]+)" + quote(m.suffix().str()));
    std::error_code ec;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        std::smatch fm;
        const std::string fn = it->path().filename().string();
        if (!std::regex_match(fn, fm, fileRe)) continue;
        std::string digits = fm[1].str();
        digits.erase(0, std::min(digits.find_first_not_of('0'), digits.size() - 1));
        if (digits.size() > std::size_t(kMaxCounterDigits)) {
            if (overlong) overlong->push_back(it->path().string());
            continue;
        }
        byNumber[std::stoll(digits)] = it->path().string();
    }
    return byNumber;
}

std::vector<std::string> listSequence(const std::string& path, const std::vector<std::string>& exts)
{
    std::vector<std::string> files;
    std::error_code ec;
    const fs::file_status st = fs::status(path, ec);
    if (fs::is_regular_file(st) && hasExt(path, exts)) return {path}; // one frame
    if (fs::is_directory(st)) {
        for (fs::directory_iterator it(path, ec), end; !ec && it != end; it.increment(ec)) {
            if (!hasExt(it->path(), exts)) continue;
            std::error_code ec2;
            if (!fs::is_regular_file(it->path(), ec2)) requireRegularFile(it->path().string(), "frame");
            files.push_back(it->path().string());
        }
        if (ec) throw IoError(printable(path) + ": cannot list the folder (" + ec.message() + ")");
        std::sort(files.begin(), files.end());
        if (files.empty()) throw IoError(printable(path) + ": folder holds no image files (expected one of " +
                                         [&] { std::string s; for (auto& x : exts) s += x + " "; return s; }() + ")");
        return files;
    }
    if (fs::exists(st)) requireRegularFile(path, "frame"); // a FIFO, device or socket
    if (!isSequencePattern(path)) throw IoError(printable(path) + ": no such file or folder");
    static const std::regex counter("(#+)|%(0?)([0-9]*)d");
    if (!std::regex_search(fs::path(path).filename().string(), counter))
        throw IoError(printable(path) + ": pattern has no counter in its file name");
    std::vector<std::string> overlong;
    const std::map<long long, std::string> byNumber = matchPattern(path, &overlong);
    if (!overlong.empty())
        throw IoError(printable(overlong.front()) + ": frame number wider than " +
                      std::to_string(kMaxCounterDigits) + " digits (expected a frame of " + printable(path) + ")");
    if (byNumber.empty()) throw IoError(printable(path) + ": no files match the pattern");
    long long expect = byNumber.begin()->first;
    for (const auto& [num, file] : byNumber) {
        if (num != expect)
            throw IoError(printable(path) + ": frame number " + std::to_string(expect) +
                          " is missing from the sequence (next found: " + std::to_string(num) + ")");
        std::error_code ec2;
        if (!fs::is_regular_file(file, ec2)) requireRegularFile(file, "frame");
        files.push_back(file);
        ++expect;
    }
    return files;
}

} // namespace cubist::volume::detail
