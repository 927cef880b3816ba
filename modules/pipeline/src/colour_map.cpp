#include <cubist/pipeline/colour_map.h>

#include <cubist/core/error.h>
#include <cubist/core/srgb.h>
#include <cubist/core/text.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace cubist::pipeline {
namespace {

/// viridis (Nathaniel J. Smith and Stefan van der Walt, CC0): entries 0, 8, ..., 248 and 255
/// of matplotlib 3.6.3's _viridis_data (Debian python3-matplotlib 3.6.3-1, _cm_listed.py),
/// sRGB. Linear between them the map stays within 0.0066 of all 256 entries.
const std::vector<Rgb3>& viridis()
{
    static const std::vector<Rgb3> v = {
        {0.267004, 0.004874, 0.329415}, {0.277018, 0.050344, 0.375715}, {0.282327, 0.094955, 0.417331},
        {0.282884, 0.135920, 0.453427}, {0.278826, 0.175490, 0.483397}, {0.270595, 0.214069, 0.507052},
        {0.258965, 0.251537, 0.524736}, {0.244972, 0.287675, 0.537260}, {0.229739, 0.322361, 0.545706},
        {0.214298, 0.355619, 0.551184}, {0.199430, 0.387607, 0.554642}, {0.185556, 0.418570, 0.556753},
        {0.172719, 0.448791, 0.557885}, {0.160665, 0.478540, 0.558115}, {0.149039, 0.508051, 0.557250},
        {0.137770, 0.537492, 0.554906}, {0.127568, 0.566949, 0.550556}, {0.120565, 0.596422, 0.543611},
        {0.120638, 0.625828, 0.533488}, {0.132268, 0.655014, 0.519661}, {0.157851, 0.683765, 0.501686},
        {0.196571, 0.711827, 0.479221}, {0.246070, 0.738910, 0.452024}, {0.304148, 0.764704, 0.419943},
        {0.369214, 0.788888, 0.382914}, {0.440137, 0.811138, 0.340967}, {0.515992, 0.831158, 0.294279},
        {0.595839, 0.848717, 0.243329}, {0.678489, 0.863742, 0.189503}, {0.762373, 0.876424, 0.137064},
        {0.845561, 0.887322, 0.099702}, {0.926106, 0.897330, 0.104071}, {0.993248, 0.906157, 0.143936},
    };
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
