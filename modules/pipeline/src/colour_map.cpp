#include <cubist/pipeline/colour_map.h>

#include <cubist/core/error.h>
#include <cubist/core/srgb.h>
#include <cubist/core/text.h>
#include <cubist/style/transfer.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace cubist::pipeline {
namespace {

/// viridis as style::TransferFunction holds it (33 of matplotlib's 256 entries, equally
/// spaced; its provenance is there): the sRGB of its control points.
const std::vector<Rgb3>& viridis()
{
    static const std::vector<Rgb3> v = [] {
        std::vector<Rgb3> c;
        for (const style::ColourPoint& p : style::TransferFunction::preset("viridis")) c.push_back({p[1], p[2], p[3]});
        return c;
    }();
    return v;
}

} // namespace

std::vector<std::string> ColourMap::names() { return {"viridis", "grey"}; }

ColourMap ColourMap::named(const std::string& name)
{
    ColourMap m;
    m.mName = name;
    if (name == "viridis") m.mPoints = viridis();
    else if (name == "grey") m.mPoints = {{0, 0, 0}, {1, 1, 1}};
    else {
        std::string list;
        for (const auto& n : names()) list += (list.empty() ? "" : ", ") + n;
        throw ValueError("colour map '" + printable(name) + "': expected " + list);
    }
    return m;
}

void ColourMap::setRange(double lo, double hi)
{
    if (!(std::isfinite(lo) && std::isfinite(hi) && lo < hi)) {
        std::ostringstream s;
        s << "colour map " << mName << ": range [" << lo << ", " << hi << "]: expected finite lo < hi";
        throw ValueError(s.str());
    }
    mLo = lo;
    mHi = hi;
}

Rgb3 ColourMap::srgb(double value) const
{
    if (!std::isfinite(value)) {
        Rgb3 c;
        for (int k = 0; k < 3; ++k) c[k] = linearToSrgb(std::clamp(nanColour[k], 0.0, 1.0));
        return c;
    }
    const double u = std::clamp((value - mLo) / (mHi - mLo), 0.0, 1.0);
    const double pos = u * double(mPoints.size() - 1);
    const std::size_t i = std::min(std::size_t(pos), mPoints.size() - 2);
    const double w = pos - double(i);
    Rgb3 c;
    for (int k = 0; k < 3; ++k) c[k] = mPoints[i][k] + w * (mPoints[i + 1][k] - mPoints[i][k]);
    return c;
}

Rgb3 ColourMap::linear(double value) const
{
    if (!std::isfinite(value)) return nanColour;
    Rgb3 c = srgb(value);
    for (auto& v : c) v = srgbToLinear(v);
    return c;
}

} // namespace cubist::pipeline
