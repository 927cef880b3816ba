// The plane options of `cubist slice` and `cubist render`.
#include "commands.h"

#include <cubist/core/error.h>
#include <cubist/core/text.h>
#include <cubist/volume/plane.h>

#include <tuple>

namespace cubist::app {

void addPlaneOptions(CLI::App* c, PlaneArgs& a, bool required)
{
    auto* g = c->add_option_group("plane", "one way to place the plane");
    g->add_option("--time", a.time, "time slice at frame T, or a sequence A:B");
    a.xtOpt = g->add_option("--xt", a.xt, "x-t slice at row Y (x across, t down)");
    a.ytOpt = g->add_option("--yt", a.yt, "y-t slice at column X (t across, y down)");
    g->add_option("--center", a.center, "oblique plane through cx,cy,ct (with --normal)");
    g->add_option("--points", a.points, "oblique plane by corners: top-left;top-right;bottom-left as x,y,t;x,y,t;x,y,t");
    g->add_option("--keys", a.keys, "JSON keyframes of a moving plane: one output frame for each of its \"frames\" (0..frames-1), the plane interpolated between keys");
    if (required) g->require_option(1);
    else g->require_option(0, 1);
    a.group = g;
    c->add_option("--normal", a.normal, "normal nx,ny,nt of the --center plane (right x down = normal)");
    c->add_option("--up", a.up, "up vector of the --center plane (default -y, or -t for planes along y)");
    c->add_option("--extent", a.extent, "size WxH of the --center plane in voxels (default: fit the cube)");
    c->add_option("--size", a.size, "output WxH pixels (0 for either side keeps square pixels)");
}

std::vector<volume::SliceGeometry> resolvePlanes(const PlaneArgs& a, const volume::CubeInfo& dims,
                                                 const std::string& input)
{
    using namespace volume;
    int outW = 0, outH = 0;
    if (!a.size.empty()) std::tie(outW, outH) = parseSize(a.size, "--size");
    std::vector<SliceGeometry> geoms;
    if (!a.time.empty()) {
        const FrameRange r = parseFrameRange(a.time, "--time");
        const int last = r.last < 0 ? dims.depth - 1 : r.last;
        if (r.first >= dims.depth || last >= dims.depth)
            throw ValueError(input + ": --time " + a.time + " is outside frames 0:" + std::to_string(dims.depth - 1));
        for (int t = r.first; t <= last; ++t) geoms.push_back(resolvePlane(PlaneSpec::time(t), dims, outW, outH));
    } else if (a.xtOpt && a.xtOpt->count() > 0) {
        geoms.push_back(resolvePlane(PlaneSpec::xt(a.xt), dims, outW, outH));
    } else if (a.ytOpt && a.ytOpt->count() > 0) {
        geoms.push_back(resolvePlane(PlaneSpec::yt(a.yt), dims, outW, outH));
    } else if (!a.center.empty()) {
        if (a.normal.empty()) throw ValueError("--center needs --normal");
        PlaneSpec p = PlaneSpec::pointNormal(parseVec3(a.center, "--center"), parseVec3(a.normal, "--normal"),
                                             a.up.empty() ? Vec3{} : parseVec3(a.up, "--up"));
        if (!a.extent.empty()) {
            const auto [w, h] = parseSize(a.extent, "--extent");
            p.extentW = w;
            p.extentH = h;
        }
        geoms.push_back(resolvePlane(p, dims, outW, outH));
    } else if (!a.points.empty()) {
        const auto pts = split(a.points, ';');
        if (pts.size() != 3) throw ValueError("--points " + a.points + ": expected three points x,y,t;x,y,t;x,y,t");
        geoms.push_back(resolvePlane(PlaneSpec::threePoints(parseVec3(pts[0], "--points"), parseVec3(pts[1], "--points"),
                                                            parseVec3(pts[2], "--points")),
                                     dims, outW, outH));
    } else if (!a.keys.empty()) {
        int frames = 0;
        const auto keys = readPlaneKeys(a.keys, frames);
        for (int T = 0; T < frames; ++T) geoms.push_back(interpolatePlane(keys, T, dims, outW, outH));
    }
    if ((a.xtOpt && a.xtOpt->count() > 0 && (a.xt < 0 || a.xt > dims.height - 1)) ||
        (a.ytOpt && a.ytOpt->count() > 0 && (a.yt < 0 || a.yt > dims.width - 1)))
        throw ValueError(input + ": --xt/--yt is outside the frame (" + std::to_string(dims.width) + "x" +
                         std::to_string(dims.height) + ")");
    return geoms;
}

} // namespace cubist::app
