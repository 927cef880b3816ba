#pragma once
// Transfer functions (issue 14, item 4): data values to colour, stroke size and opacity at
// render time, as a style file says (StyleParams::data). A colour map is a list of sRGB
// control points at positions u in [0, 1], interpolated linearly in sRGB between them (as
// matplotlib interpolates its listed maps; ParaView's own presets interpolate in their own
// colour spaces, so the tables below are those maps sampled densely: see transfer.cpp for
// where each comes from). A value maps to u through a range [lo, hi], linearly or by its
// logarithm, clamped to [0, 1]: values outside the range take the end colours. NaN and
// infinities take the NaN colour. Pure: no file is read.
#include <array>
#include <string>
#include <vector>

namespace cubist::style {

/// u in [0, 1] and an sRGB colour, each in [0, 1].
using ColourPoint = std::array<double, 4>;

/// Where value v lies in [lo, hi]: (v - lo) / (hi - lo), or by logarithms when `log` (then a
/// value <= 0 lies below any range, at 0), clamped to [0, 1]; NaN for a non-finite value.
double rangePosition(double v, double lo, double hi, bool log);

class TransferFunction {
public:
    /// The preset maps: "viridis", "cool_to_warm", "grey".
    static const std::vector<std::string>& names();
    /// A preset's control points. Throws ValueError naming the map and listing the presets.
    static std::vector<ColourPoint> preset(const std::string& name);

    /// `points`: at least two, u strictly increasing from 0 to 1, colours in [0, 1] (sRGB);
    /// [lo, hi]: finite, lo < hi, and lo > 0 for a log scale; `nanLinear`: the colour of NaN
    /// in linear light (as the style file's colours are). Throws ValueError naming what is wrong.
    TransferFunction(std::vector<ColourPoint> points, double lo, double hi, bool log,
                     std::array<double, 3> nanLinear = {1, 0, 1});

    double lo() const { return mLo; }
    double hi() const { return mHi; }
    bool logScale() const { return mLog; }
    const std::vector<ColourPoint>& points() const { return mPoints; }
    /// u of a value (rangePosition).
    double position(double v) const { return rangePosition(v, mLo, mHi, mLog); }
    /// The value at u in [0, 1] (the inverse of position inside the range): for legends.
    double valueAt(double u) const;
    /// The sRGB colour of a value; the NaN colour sRGB-encoded for a non-finite one.
    std::array<double, 3> srgb(double v) const;
    /// The linear-light colour of a value (what styles draw).
    std::array<double, 3> linear(double v) const;

private:
    std::vector<ColourPoint> mPoints;
    double mLo, mHi;
    bool mLog;
    std::array<double, 3> mNan;
};

} // namespace cubist::style
