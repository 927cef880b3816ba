#include <cubist/style/ring.h>

#include <cubist/core/error.h>

#include <algorithm>
#include <cmath>

namespace cubist::style {

void FrameSource::readRegion(int t, int x0, int y0, int x1, int y1, std::vector<float>& out)
{
    if (!(0 <= x0 && x0 < x1 && x1 <= width() && 0 <= y0 && y0 < y1 && y1 <= height()))
        throw ValueError(name() + ": region [" + std::to_string(x0) + ", " + std::to_string(x1) + ") x [" +
                         std::to_string(y0) + ", " + std::to_string(y1) + ") of frame " + std::to_string(t) +
                         " (expected a non-empty box inside " + std::to_string(width()) + "x" +
                         std::to_string(height()) + ")");
    const TexturePtr f = read(t);
    const int w = x1 - x0;
    out.resize(std::size_t(w) * (y1 - y0) * 3);
    for (int y = y0; y < y1; ++y) {
        const float* src = &f->data[(std::size_t(y) * f->width + x0) * 3];
        std::copy(src, src + std::size_t(w) * 3, &out[std::size_t(y - y0) * w * 3]);
    }
}

FrameRing::FrameRing(FrameSource& s, int N) : mSource(s), mN(N)
{
    if (N < 0) throw ValueError("ring N = " + std::to_string(N) + ": expected N >= 0");
    if (2 * std::int64_t(N) + 1 > s.frameCount())
        throw ValueError(s.name() + ": ring N = " + std::to_string(N) + " needs 2N + 1 = " + std::to_string(2 * N + 1) +
                         " frames but the video has " + std::to_string(s.frameCount()));
}

void FrameRing::centre(int c)
{
    mCentre = std::clamp(c, 0, mSource.frameCount() - 1);
    mFrames.erase(std::remove_if(mFrames.begin(), mFrames.end(),
                                 [&](const auto& f) { return std::abs(f.first - mCentre) > mN; }),
                  mFrames.end());
}

TexturePtr FrameRing::at(int t)
{
    t = std::clamp(t, std::max(0, mCentre - mN), std::min(mSource.frameCount() - 1, mCentre + mN));
    for (const auto& f : mFrames)
        if (f.first == t) return f.second;
    mFrames.emplace_back(t, mSource.read(t));
    ++mLoads;
    mPeak = std::max(mPeak, int(mFrames.size()));
    return mFrames.back().second;
}

} // namespace cubist::style
