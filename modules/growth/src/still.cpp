#include <cubist/core/error.h>
#include <cubist/core/memory.h>
#include <cubist/core/srgb.h>
#include <cubist/growth/still.h>
#include <cubist/volume/frames.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <tbb/parallel_for.h>

namespace cubist::growth {

namespace {

/// encodeSrgb(v, 8) without a pow or a search per value: the code is the number of the 255
/// decision levels (linear light of the sRGB midpoints (k + 0.5) / 255) at or below v; each
/// of 16384 equal buckets of [0, 1) holds the code at its lower end, and the levels lie at
/// least 3e-4 apart (four buckets), so one or two comparisons finish it.
struct Encoder8 {
    static constexpr int kBuckets = 16384;
    std::array<double, 255> mid{};
    std::array<std::uint8_t, kBuckets> start{};
    Encoder8()
    {
        for (int k = 0; k < 255; ++k) mid[std::size_t(k)] = srgbToLinear((k + 0.5) / 255.0);
        for (int i = 0; i < kBuckets; ++i)
            start[std::size_t(i)] = std::uint8_t(std::upper_bound(mid.begin(), mid.end(), double(i) / kBuckets) - mid.begin());
    }
    std::uint8_t operator()(float v) const
    {
        if (!(v < 1.0f)) return 255; // and NaN, as the search gives it
        int c = start[v > 0.0f ? std::size_t(double(v) * kBuckets) : 0];
        while (c < 255 && mid[std::size_t(c)] <= double(v)) ++c;
        return std::uint8_t(c);
    }
};

/// Frame t's codes, R, G, B per pixel (channel 0 thrice for one-channel fields).
void codes(const volume::Cube& video, const std::string& field, int t, const Encoder8& enc, std::vector<float>& buf,
           std::vector<std::uint8_t>& out)
{
    const int comps = volume::readFrame(video, field, t, buf);
    const std::size_t n = std::size_t(video.info.width) * video.info.height;
    out.resize(3 * n);
    for (std::size_t p = 0; p < n; ++p)
        for (int c = 0; c < 3; ++c) out[3 * p + c] = enc(buf[p * comps + (comps >= 3 ? c : 0)]);
}

} // namespace

StillMask::StillMask(const volume::Cube& video, int box, double levels)
{
    if (box < 1) throw ValueError("StillMask: box " + std::to_string(box) + " is below 1 pixel");
    if (!(levels > 0)) throw ValueError("StillMask: levels " + std::to_string(levels) + " is not above 0");
    mW = video.info.width;
    mH = video.info.height;
    mD = video.info.depth;
    const std::size_t plane = std::size_t(mW) * mH;
    const std::size_t voxels = plane * std::size_t(std::max(0, mD));
    constexpr int kChunk = 16; // frames in flight: their bytes, then merged into the bits
    checkMemory(double(voxels) / 8 + kChunk * 12.0 * double(plane), "the still mask of " + std::to_string(mW) + "x" +
                                                                     std::to_string(mH) + "x" + std::to_string(mD) + " voxels");
    mBits.assign((voxels + 63) / 64 + 1, 0);
    if (mD < 2 || plane == 0) return;
    const Encoder8 enc;
    const std::string field = video.defaultField();
    const int W = mW, H = mH, r = box / 2;
    std::vector<std::int64_t> count(std::size_t(mD), 0);
    // A chunk of frames at a time: their codes (each frame encoded once), then each frame's
    // mask in its own bytes, merged into the bits after (two frames may share a 64-bit word),
    // so the result does not depend on the schedule.
    std::vector<std::vector<std::uint8_t>> code(static_cast<std::size_t>(kChunk) + 1), bytes(static_cast<std::size_t>(kChunk));
    for (int c0 = 1; c0 < mD; c0 += kChunk) {
        const int c1 = std::min(mD, c0 + kChunk);
        tbb::parallel_for(c0 - 1, c1, [&](int t) {
            std::vector<float> buf;
            codes(video, field, t, enc, buf, code[std::size_t(t - (c0 - 1))]);
        });
        tbb::parallel_for(c0, c1, [&](int t) {
            const auto& a = code[std::size_t(t - c0)];
            const auto& b = code[std::size_t(t - c0 + 1)];
            // Sums of sum_c |code difference| (three times the mean, an integer): exact box sums.
            std::vector<std::int64_t> I(std::size_t(W + 1) * (H + 1), 0);
            for (int y = 0; y < H; ++y) {
                std::int64_t row = 0;
                for (int x = 0; x < W; ++x) {
                    const std::size_t p = 3 * (std::size_t(y) * W + x);
                    row += std::abs(int(b[p]) - int(a[p])) + std::abs(int(b[p + 1]) - int(a[p + 1])) +
                           std::abs(int(b[p + 2]) - int(a[p + 2]));
                    I[std::size_t(y + 1) * (W + 1) + x + 1] = I[std::size_t(y) * (W + 1) + x + 1] + row;
                }
            }
            auto& m = bytes[std::size_t(t - c0)];
            m.assign(plane, 0);
            std::int64_t n = 0;
            for (int y = 0; y < H; ++y) {
                const int y0 = std::max(0, y - r), y1 = std::min(H, y - r + box);
                for (int x = 0; x < W; ++x) {
                    const int x0 = std::max(0, x - r), x1 = std::min(W, x - r + box);
                    const std::int64_t s = I[std::size_t(y1) * (W + 1) + x1] - I[std::size_t(y0) * (W + 1) + x1] -
                                           I[std::size_t(y1) * (W + 1) + x0] + I[std::size_t(y0) * (W + 1) + x0];
                    const bool st = double(s) < 3.0 * levels * double(x1 - x0) * double(y1 - y0); // mean of s / 3 < levels
                    m[std::size_t(y) * W + x] = st;
                    n += st;
                }
            }
            count[std::size_t(t)] = n;
        });
        for (int t = c0; t < c1; ++t) {
            const auto& m = bytes[std::size_t(t - c0)];
            const std::size_t base = std::size_t(t) * plane;
            for (std::size_t i = 0; i < plane; ++i)
                if (m[i]) mBits[(base + i) >> 6] |= std::uint64_t(1) << ((base + i) & 63);
        }
    }
    std::int64_t total = 0;
    for (int t = 1; t < mD; ++t) total += count[std::size_t(t)];
    mFraction = double(total) / (double(plane) * (mD - 1));
}

bool StillMask::at(double x, double y, int t) const
{
    if (t < 1 || t >= mD) return false;
    const double rx = std::round(x), ry = std::round(y);
    if (!(rx >= 0 && ry >= 0 && rx < mW && ry < mH)) return false;
    const std::size_t i = (std::size_t(t) * mH + std::size_t(ry)) * mW + std::size_t(rx);
    return (mBits[i >> 6] >> (i & 63)) & 1;
}

} // namespace cubist::growth
