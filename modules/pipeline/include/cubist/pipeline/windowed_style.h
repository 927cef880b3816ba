#pragma once
// A style drawn from a solids file a window of time at a time (issue 15, item 4): a render of
// a long input holds only the solids alive near the frames it draws, not all of them. The
// frames are those the style draws from all the solids, bit for bit: for each window of
// output frames the solids whose intervals meet the window's source times (sourceTimesOf:
// the time curve, the time shift and jitter) are read from the file and the style is made
// from them, each carrying its index in the file as its id (Scene::solidIndex).
#include <cubist/style/params.h>
#include <cubist/style/styles.h>

#include <cstdint>
#include <memory>
#include <vector>

namespace cubist::solids {
class SolidsReader;
}

namespace cubist::pipeline {

/// Whether `p`'s style draws a frame, on its time plane or a cutting plane, from the solids
/// whose intervals meet the frame's source times alone, the same as from all of them: paint
/// (a stroke is its worm at that time; strokes are ordered by size and id), unless a data map
/// takes its range from all the solids (data.*.range [0, 0]). Not voronoi: off a time plane a
/// cell can be a worm's that ended long before.
bool drawsFromLiveSolids(const style::StyleParams&);

class WindowedStyle final : public style::Style {
public:
    /// `base`: the scene without its solids (frame size, depth, fps, textures, solidsName);
    /// `chunk`: the output frames whose solids are read at once (the frames played after the
    /// one asked for). Makes the style once from the file's first solid, so that parameters
    /// the solids cannot serve are refused here, as makeStyle refuses them. Throws as
    /// makeStyle.
    WindowedStyle(const style::StyleParams&, const style::Scene& base, std::shared_ptr<const solids::SolidsReader>,
                  int chunk = 16);
    ~WindowedStyle() override;
    style::DrawList frame(double T) override;
    void frame(double T, style::DrawList& out) override;
    void frame(const volume::SliceGeometry& plane, double T, style::DrawList& out) override;
    void frameAtTime(double t, double T, style::DrawList& out) override;
    const char* name() const override;
    /// The solids held now, and the most held at once so far (for tests and benchmarks).
    std::size_t held() const { return mSolids.size(); }
    std::size_t mostHeld() const { return mMost; }

private:
    style::StyleParams mP;
    style::Scene mScene;
    std::shared_ptr<const solids::SolidsReader> mFile;
    int mChunk;
    std::vector<solids::Solid> mSolids;
    std::vector<std::uint32_t> mIndex; ///< each held solid's index in the file
    std::unique_ptr<style::Style> mStyle;
    double mLo = 1, mHi = 0; ///< the source times whose solids are held (none while mLo > mHi)
    std::size_t mMost = 0;
    /// Holds the solids meeting [lo, hi] (and the file's first, whatever its time: the style is
    /// made from at least one solid, which it need not draw).
    void hold(double lo, double hi);
    bool holds(double lo, double hi) const { return mLo <= lo && hi <= mHi; }
};

} // namespace cubist::pipeline
