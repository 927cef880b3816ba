#include <cubist/style/ring.h>

#include <cubist/core/error.h>

#include <algorithm>
#include <cmath>

namespace cubist::style {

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
