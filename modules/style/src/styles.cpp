#include <cubist/style/styles.h>

#include "detail/styles_impl.h"

#include <cubist/core/error.h>
#include <cubist/core/text.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

namespace cubist::style {



bool isTimePlane(const volume::SliceGeometry& g, int W, int H, double& t)
{
    if (g.width != W || g.height != H) return false;
    if (!(g.du[0] == 1 && g.du[1] == 0 && g.du[2] == 0 && g.dv[0] == 0 && g.dv[1] == 1 && g.dv[2] == 0)) return false;
    if (g.origin[0] != -0.5 || g.origin[1] != -0.5) return false;
    t = g.origin[2];
    return true;
}

void Style::frame(const volume::SliceGeometry& plane, double T, DrawList& out)
{
    double t = 0;
    if (plane.width < 1 || plane.height < 1)
        throw ValueError(std::string(name()) + " style: a cutting plane of " + std::to_string(plane.width) + "x" +
                         std::to_string(plane.height) + " pixels (expected at least 1x1)");
    // Styles that cut only time planes draw those through frameAtTime; the frame size is the
    // plane's, so a time plane must cover the frame one voxel a pixel.
    if (!isTimePlane(plane, plane.width, plane.height, t))
        throw ValueError(std::string(name()) + " style: cuts only time planes so far (expected PlaneSpec::time, or no plane)");
    frameAtTime(t, T, out);
}

void Style::frameAtTime(double, double, DrawList&)
{
    throw ValueError(std::string(name()) + " style: cannot draw a given time plane (expected no plane options)");
}

Needs needsOf(const StyleParams& p)
{
    Needs n;
    if (p.style == StyleKind::Paint) {
        n.worms = true;
        n.importance = p.paint.importanceScale < 1;
        n.orientation = p.paint.orientation == StrokeOrientation::Track;
        n.fields = p.data.fields();
    } else if (p.style == StyleKind::Voronoi) {
        n.worms = true;
        n.fields = p.data.fields();
    } else if (p.style == StyleKind::Shards) {
        n.shardLines = true;
        n.video = true;
        n.ring = p.shards.ring;
        n.fields = p.data.fields();
    } else if (p.style == StyleKind::Mosaic) {
        n.video = true;
        n.ring = p.mosaic.ring;
    } else if (p.style == StyleKind::Tiles) {
        n.kdCells = true;
        n.importance = true;
        n.fields = p.data.fields();
    } else if (p.style == StyleKind::Slice) {
        n.cube = true;
    }
    return n;
}

std::unique_ptr<Style> makeStyle(const StyleParams& p, const Scene& s)
{
    if (s.width <= 0 || s.height <= 0) throw ValueError("style " + std::string(toString(p.style)) + ": the scene has no frame size");
    checkDataUse(p, "the style parameters");
    if (s.solidIndex && (!s.solids || s.solidIndex->size() != s.solids->size()))
        throw ValueError("style " + std::string(toString(p.style)) + ": " + std::to_string(s.solidIndex->size()) +
                         " solid indices for " + std::to_string(s.solids ? s.solids->size() : 0) +
                         " solids (expected one each)");
    if (p.style == StyleKind::Paint) return detail::makePaint(p, s);
    if (p.style == StyleKind::Voronoi) return detail::makeVoronoi(p, s);
    if (p.style == StyleKind::Shards) return detail::makeShards(p, s);
    if (p.style == StyleKind::Mosaic) return detail::makeMosaic(p, s);
    if (p.style == StyleKind::Tiles) return detail::makeTiles(p, s);
    if (p.style == StyleKind::Slice) return detail::makeSlice(p, s);
    throw ValueError("style " + std::to_string(int(p.style)) + ": expected paint, voronoi, shards, mosaic, tiles or slice");
}

namespace detail {

std::string solidsPrefix(const Scene& s) { return s.solidsName.empty() ? "" : s.solidsName + ": "; }

std::vector<const solids::Solid*> wormsOf(const Scene& s, const char* style)
{
    const std::string at = solidsPrefix(s);
    if (!s.solids || s.solids->empty())
        throw ValueError(at + style + " style: zero solids (expected worm solids from pipeline::buildWorms)");
    std::vector<const solids::Solid*> w;
    std::map<std::string, int> kinds;
    for (const auto& so : *s.solids) {
        if (so.kind == solids::SolidKind::Worm) w.push_back(&so);
        ++kinds[solids::toString(so.kind)];
    }
    if (w.empty()) {
        std::string list;
        for (const auto& [k, c] : kinds) list += (list.empty() ? "" : ", ") + std::to_string(c) + " " + k;
        throw ValueError(at + style + " style needs worm solids; the solids are " + list);
    }
    for (const auto* so : w)
        for (const char* t : {"x", "y", "r", "g", "b"})
            if (!so->hasTrack(t))
                throw ValueError(at + style + " style: worm " + std::to_string(so->id) + " has no track \"" + t +
                                 "\" (grow the worms from a colour cube)");
    return w;
}

namespace {
TransferFunction transferOf(const ColourByParams& c, std::array<double, 2> r)
{
    return TransferFunction(c.points.empty() ? TransferFunction::preset(c.map) : c.points, r[0], r[1],
                            c.scale == DataScale::Log, {c.nanColour[0], c.nanColour[1], c.nanColour[2]});
}
} // namespace

std::unique_ptr<TransferFunction> trackColour(const StyleParams& p, const std::vector<const solids::Solid*>& solids,
                                              const Scene& s, const char* style)
{
    const ColourByParams& c = p.data.colour;
    if (c.field.empty()) return nullptr;
    for (const auto* so : solids)
        if (!so->hasTrack(c.field)) {
            std::string list;
            for (const auto& [n, t] : so->tracks) list += (list.empty() ? "" : ", ") + n;
            throw ValueError(solidsPrefix(s) + style + " style: data field '" + printable(c.field) + "': " +
                             solids::toString(so->kind) + " " + std::to_string(so->id) + " has no track of that name (tracks: " +
                             list + "); the pipeline samples a float field of the cube into it");
        }
    std::array<double, 2> r = c.range;
    if (r[0] == 0 && r[1] == 0) {
        const bool log = c.scale == DataScale::Log;
        double lo = std::numeric_limits<double>::infinity(), hi = -lo;
        for (const auto* so : solids)
            for (double v : so->track(c.field).control)
                if (std::isfinite(v) && (!log || v > 0)) lo = std::min(lo, v), hi = std::max(hi, v);
        if (!(lo <= hi)) lo = log ? 1 : 0, hi = log ? 10 : 1;
        if (!(hi > lo)) hi = log ? lo * 10 : lo + 1; // a constant: its value at the low end
        r = {lo, hi};
    }
    return std::make_unique<TransferFunction>(transferOf(c, r));
}

std::unique_ptr<TransferFunction> givenColour(const StyleParams& p, const char* style)
{
    const ColourByParams& c = p.data.colour;
    if (c.field.empty()) return nullptr;
    if (c.range[0] == 0 && c.range[1] == 0)
        throw ValueError(std::string(style) + " style: data.colour.range of '" + printable(c.field) +
                         "' is unset (expected a range, or the pipeline's from the field: pipeline::resolveDataRanges)");
    return std::make_unique<TransferFunction>(transferOf(c, c.range));
}

} // namespace detail
} // namespace cubist::style
