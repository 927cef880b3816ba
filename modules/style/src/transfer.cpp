#include <cubist/style/transfer.h>

#include <cubist/core/error.h>
#include <cubist/core/srgb.h>
#include <cubist/core/text.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace cubist::style {
namespace {

/// Equally spaced sRGB entries as control points.
std::vector<ColourPoint> spaced(const std::vector<std::array<double, 3>>& c)
{
    std::vector<ColourPoint> p;
    for (std::size_t i = 0; i < c.size(); ++i) p.push_back({double(i) / double(c.size() - 1), c[i][0], c[i][1], c[i][2]});
    return p;
}

/// viridis (Nathaniel J. Smith and Stefan van der Walt, CC0): entries 0, 8, ..., 248 and 255
/// of matplotlib 3.6.3's _viridis_data (Debian python3-matplotlib 3.6.3-1, _cm_listed.py):
/// linear between them within 0.0066 of all 256 entries. pipeline::ColourMap takes its viridis
/// from here.
const std::vector<std::array<double, 3>> kViridis = {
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

/// ParaView's default "Cool to Warm" (Kenneth Moreland, "Diverging Color Maps for Scientific
/// Visualization", 2009): its three points (0.231373, 0.298039, 0.752941), (0.865003,
/// 0.865003, 0.865003), (0.705882, 0.0156863, 0.14902) interpolated in Moreland's diverging
/// (Msh) space, sampled at u = i/32 with the linked VTK 9.1's vtkColorTransferFunction
/// (SetColorSpaceToDiverging); at u = 1/2 and 1 the points themselves (VTK's Msh round trip
/// returns them within 1.3e-4). The ParaView preset JSON is not packaged here (no ParaView).
const std::vector<std::array<double, 3>> kCoolToWarm = {
    {0.231373, 0.298039, 0.752941}, {0.267716, 0.352442, 0.800760}, {0.305230, 0.405905, 0.844288},
    {0.344039, 0.458148, 0.883092}, {0.384117, 0.508828, 0.916792}, {0.425341, 0.557575, 0.945061},
    {0.467504, 0.604007, 0.967632}, {0.510338, 0.647743, 0.984299}, {0.553523, 0.688409, 0.994917},
    {0.596701, 0.725646, 0.999405}, {0.639487, 0.759114, 0.997743}, {0.681478, 0.788495, 0.989974},
    {0.722258, 0.813500, 0.976198}, {0.761412, 0.833867, 0.956576}, {0.798524, 0.849366, 0.931320},
    {0.833188, 0.859805, 0.900695}, {0.865003, 0.865003, 0.865003}, {0.897538, 0.848612, 0.820621},
    {0.923997, 0.827124, 0.774355}, {0.944439, 0.800730, 0.726667}, {0.958910, 0.769633, 0.677997},
    {0.967458, 0.734059, 0.628773}, {0.970145, 0.694249, 0.579401}, {0.967050, 0.650455, 0.530266},
    {0.958279, 0.602922, 0.481726}, {0.943964, 0.551869, 0.434116}, {0.924264, 0.497457, 0.387738},
    {0.899371, 0.439730, 0.342869}, {0.869508, 0.378497, 0.299759}, {0.834927, 0.313063, 0.258627},
    {0.795915, 0.241471, 0.219675}, {0.752785, 0.157431, 0.183082}, {0.705882, 0.0156863, 0.14902},
};

std::string num(double v)
{
    std::ostringstream s;
    s << v;
    return s.str();
}

} // namespace

double rangePosition(double v, double lo, double hi, bool log)
{
    if (!std::isfinite(v)) return std::nan("");
    double u;
    if (log) u = v <= 0 ? 0.0 : (std::log(v) - std::log(lo)) / (std::log(hi) - std::log(lo));
    else u = (v - lo) / (hi - lo);
    return std::clamp(u, 0.0, 1.0);
}

const std::vector<std::string>& TransferFunction::names()
{
    static const std::vector<std::string> n = {"viridis", "cool_to_warm", "grey"};
    return n;
}

std::vector<ColourPoint> TransferFunction::preset(const std::string& name)
{
    if (name == "viridis") return spaced(kViridis);
    if (name == "cool_to_warm") return spaced(kCoolToWarm);
    if (name == "grey") return {{0, 0, 0, 0}, {1, 1, 1, 1}};
    std::string list;
    for (const auto& n : names()) list += (list.empty() ? "" : ", ") + n;
    throw ValueError("colour map '" + printable(name) + "': expected " + list + " (or control points)");
}

TransferFunction::TransferFunction(std::vector<ColourPoint> points, double lo, double hi, bool log,
                                   std::array<double, 3> nanLinear)
    : mPoints(std::move(points)), mLo(lo), mHi(hi), mLog(log), mNan(nanLinear)
{
    if (mPoints.size() < 2) throw ValueError("transfer function: " + std::to_string(mPoints.size()) + " control points (expected at least 2)");
    if (mPoints.front()[0] != 0 || mPoints.back()[0] != 1)
        throw ValueError("transfer function: control points span [" + num(mPoints.front()[0]) + ", " + num(mPoints.back()[0]) +
                         "] (expected u from 0 to 1)");
    for (std::size_t i = 0; i < mPoints.size(); ++i) {
        for (int k = 0; k < 4; ++k)
            if (!(mPoints[i][k] >= 0 && mPoints[i][k] <= 1))
                throw ValueError("transfer function: control point " + std::to_string(i) + " holds " + num(mPoints[i][k]) +
                                 " (expected u and sRGB in [0, 1])");
        if (i > 0 && !(mPoints[i][0] > mPoints[i - 1][0]))
            throw ValueError("transfer function: control point " + std::to_string(i) + " at u = " + num(mPoints[i][0]) +
                             " (expected u strictly increasing)");
    }
    if (!(std::isfinite(lo) && std::isfinite(hi) && lo < hi))
        throw ValueError("transfer function: range [" + num(lo) + ", " + num(hi) + "]: expected finite lo < hi");
    if (log && !(lo > 0))
        throw ValueError("transfer function: range [" + num(lo) + ", " + num(hi) + "] on a log scale: expected lo > 0");
}

double TransferFunction::valueAt(double u) const
{
    u = std::clamp(u, 0.0, 1.0);
    if (mLog) return std::exp(std::log(mLo) + u * (std::log(mHi) - std::log(mLo)));
    return mLo + u * (mHi - mLo);
}

std::array<double, 3> TransferFunction::srgb(double v) const
{
    const double u = position(v);
    std::array<double, 3> c;
    if (std::isnan(u)) {
        for (int k = 0; k < 3; ++k) c[k] = linearToSrgb(std::clamp(mNan[k], 0.0, 1.0));
        return c;
    }
    // the segment holding u: the first point at or past it, and the one before
    const auto it = std::lower_bound(mPoints.begin() + 1, mPoints.end() - 1, u,
                                     [](const ColourPoint& p, double x) { return p[0] < x; });
    const ColourPoint& a = *(it - 1);
    const ColourPoint& b = *it;
    const double w = (u - a[0]) / (b[0] - a[0]);
    for (int k = 0; k < 3; ++k) c[k] = a[k + 1] + w * (b[k + 1] - a[k + 1]);
    return c;
}

std::array<double, 3> TransferFunction::linear(double v) const
{
    if (std::isnan(position(v))) return mNan;
    auto c = srgb(v);
    for (auto& x : c) x = srgbToLinear(x);
    return c;
}

} // namespace cubist::style
