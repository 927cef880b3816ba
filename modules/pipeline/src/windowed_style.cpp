#include <cubist/pipeline/scene_builder.h>
#include <cubist/pipeline/windowed_style.h>
#include <cubist/solids/solids_file.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace cubist::pipeline {

bool drawsFromLiveSolids(const style::StyleParams& p)
{
    if (p.style != style::StyleKind::Paint) return false;
    const auto& d = p.data;
    const auto autoRange = [](const std::string& field, const std::array<double, 2>& r) {
        return !field.empty() && r[0] == 0 && r[1] == 0;
    };
    return !autoRange(d.colour.field, d.colour.range) && !autoRange(d.size.field, d.size.range) &&
           !autoRange(d.opacity.field, d.opacity.range) && !autoRange(d.texture.field, d.texture.range);
}

WindowedStyle::WindowedStyle(const style::StyleParams& p, const style::Scene& base,
                             std::shared_ptr<const solids::SolidsReader> file, int chunk)
    : mP(p), mScene(base), mFile(std::move(file)), mChunk(std::max(1, chunk))
{
    mScene.solids = &mSolids;
    mScene.solidIndex = &mIndex;
    if (mFile->size() > 0) {
        mSolids.push_back(mFile->read(0));
        mIndex.push_back(0);
    }
    mMost = mSolids.size();
    mStyle = style::makeStyle(mP, mScene); // refuses what makeStyle refuses, before any frame
}

WindowedStyle::~WindowedStyle() = default;

const char* WindowedStyle::name() const { return mStyle->name(); }

void WindowedStyle::hold(double lo, double hi)
{
    // widened by more than the rounding of a stroke's own time (t + its pose's shift, summed
    // in another order than sourceTimesOf sums): a superset draws the same
    const std::vector<std::uint32_t> meets =
        mFile->meeting(lo - 1e-6 * (1 + std::abs(lo)), hi + 1e-6 * (1 + std::abs(hi)));
    std::vector<std::uint32_t> want = meets;
    if (mFile->size() > 0 && (want.empty() || want.front() != 0)) want.insert(want.begin(), 0);
    mStyle.reset(); // it points into mSolids
    std::vector<solids::Solid> next;
    next.reserve(want.size());
    std::size_t k = 0; // the held solids still wanted move over; the others are read
    for (const std::uint32_t i : want) {
        while (k < mIndex.size() && mIndex[k] < i) ++k;
        if (k < mIndex.size() && mIndex[k] == i)
            next.push_back(std::move(mSolids[k]));
        else
            next.push_back(mFile->read(i));
    }
    mSolids = std::move(next);
    mIndex = std::move(want);
    mMost = std::max(mMost, mSolids.size());
    mLo = lo;
    mHi = hi;
    mStyle = style::makeStyle(mP, mScene);
}

style::DrawList WindowedStyle::frame(double T)
{
    style::DrawList d;
    frame(T, d);
    return d;
}

void WindowedStyle::frame(double T, style::DrawList& out)
{
    const int a = int(std::floor(std::clamp(T, -1e9, 1e9))), b = int(std::ceil(std::clamp(T, -1e9, 1e9)));
    const auto need = sourceTimesOf(mP, a, b);
    if (!holds(need[0], need[1])) {
        // this frame and the chunk played after it
        const auto ahead = sourceTimesOf(mP, a, int(std::min<double>(b + double(mChunk) - 1, 1e9)));
        hold(std::min(need[0], ahead[0]), std::max(need[1], ahead[1]));
    }
    mStyle->frame(T, out);
}

void WindowedStyle::frame(const volume::SliceGeometry& plane, double T, style::DrawList& out)
{
    const auto need = sourceTimesOf(mP, std::vector<volume::SliceGeometry>{plane});
    if (!holds(need[0], need[1])) hold(need[0], need[1]);
    mStyle->frame(plane, T, out);
}

void WindowedStyle::frameAtTime(double t, double T, style::DrawList& out)
{
    const double j = std::abs(mP.transform.jitterTime), s = mP.transform.timeShift;
    if (!holds(t + s - j, t + s + j)) hold(t + s - j, t + s + j);
    mStyle->frameAtTime(t, T, out);
}

} // namespace cubist::pipeline
