#pragma once
// Data values to colour (issue 14, item 3): the first piece of the transfer functions of item
// 4. A map is a named table of sRGB control points, equally spaced over [0, 1], interpolated
// linearly in sRGB (as matplotlib and ParaView interpolate their presets), applied to a value
// through a range: u = (v - lo) / (hi - lo), clamped to [0, 1]. Colours come out in linear
// light, as a cube's "color" field holds them, so that styles draw them as they draw video.
#include <array>
#include <string>
#include <vector>

namespace cubist::pipeline {

using Rgb3 = std::array<double, 3>;

class ColourMap {
public:
    /// "viridis" (matplotlib's, 33 of its 256 entries: within 0.0066 of every entry) or
    /// "grey" (black to white in sRGB). Throws ValueError naming the map and listing those.
    static ColourMap named(const std::string& name);
    /// The names `named` takes.
    static std::vector<std::string> names();

    /// The range the map spans; values outside it take the end colours. Throws ValueError
    /// unless lo < hi, both finite.
    void setRange(double lo, double hi);
    double lo() const { return mLo; }
    double hi() const { return mHi; }
    const std::string& name() const { return mName; }
    /// The colour of NaN (and of infinities): magenta unless set. Linear light.
    Rgb3 nanColour = {1, 0, 1};

    /// The sRGB colour (each in [0, 1]) of a value.
    Rgb3 srgb(double value) const;
    /// The linear-light colour of a value: srgb() decoded.
    Rgb3 linear(double value) const;

private:
    std::string mName;
    std::vector<Rgb3> mPoints; ///< sRGB, equally spaced over [0, 1]
    double mLo = 0, mHi = 1;
};

} // namespace cubist::pipeline
