#include <cubist/pipeline/data_map.h>

#include <cubist/core/error.h>
#include <cubist/core/text.h>
#include <cubist/solids/bspline.h>
#include <cubist/volume/cube.h>
#include <cubist/volume/slice.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace cubist::pipeline {

std::size_t sampleDataTracks(std::vector<solids::Solid>& solids, const volume::Cube& cube, const std::vector<std::string>& fields)
{
    std::size_t added = 0;
    for (const std::string& f : fields) {
        bool needed = false;
        for (const auto& s : solids) needed |= s.kind == solids::SolidKind::Worm && !s.hasTrack(f);
        if (!needed) continue;
        if (cube.fieldType(f) != volume::FieldType::Float) // fieldType names the fields when absent
            throw ValueError(printable(cube.info.source) + ": data field '" + printable(f) +
                             "' is a vec3 field (expected a float field to map)");
        volume::FieldSampler val(cube, f, volume::Interp::Linear);
        for (auto& s : solids) {
            if (s.kind != solids::SolidKind::Worm || s.hasTrack(f)) continue;
            const solids::Track& x = s.track("x");
            const solids::Track& y = s.track("y");
            const int n = std::max(1, int(std::floor(s.t1 - s.t0)) + 1);
            std::vector<double> v(static_cast<std::size_t>(n));
            for (int i = 0; i < n; ++i) {
                const double t = s.t0 + i;
                v[std::size_t(i)] = val.at({x.at(t), y.at(t), t})[0];
            }
            s.tracks.emplace_back(f, solids::fitFrames(s.t0, v, 4.0, solids::kColourFit));
            ++added;
        }
    }
    return added;
}

namespace {

void resolve(std::array<double, 2>& range, const std::string& field, style::DataScale scale, const volume::Cube* cube,
             const std::vector<solids::Solid>& solids)
{
    if (field.empty() || !(range[0] == 0 && range[1] == 0)) return;
    const bool log = scale == style::DataScale::Log;
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    bool fromCube = false;
    if (cube)
        for (const auto& fi : cube->fields())
            if (fi.name == field && fi.rangeKnown && std::isfinite(fi.min) && std::isfinite(fi.max) && (!log || fi.max > 0)) {
                lo = log ? std::max(fi.min, std::numeric_limits<double>::min()) : fi.min;
                hi = fi.max;
                fromCube = true;
            }
    if (log && fromCube && !(lo > 0)) fromCube = false;
    if (!fromCube)
        for (const auto& s : solids)
            if (s.hasTrack(field))
                for (double c : s.track(field).control)
                    if (std::isfinite(c) && (!log || c > 0)) lo = std::min(lo, c), hi = std::max(hi, c);
    if (!(lo <= hi)) {
        lo = log ? 1 : 0;
        hi = log ? 10 : 1;
    }
    if (!(hi > lo)) hi = log ? lo * 10 : lo + 1;
    range = {lo, hi};
}

} // namespace

void resolveDataRanges(style::DataParams& d, const volume::Cube* cube, const std::vector<solids::Solid>& solids)
{
    resolve(d.colour.range, d.colour.field, d.colour.scale, cube, solids);
    resolve(d.size.range, d.size.field, d.size.scale, cube, solids);
    resolve(d.opacity.range, d.opacity.field, d.opacity.scale, cube, solids);
}

style::TransferFunction colourTransfer(const style::ColourByParams& c)
{
    if (c.range[0] == 0 && c.range[1] == 0)
        throw ValueError("data.colour.range is unset (expected the field's range filled in by resolveDataRanges)");
    return style::TransferFunction(c.points.empty() ? style::TransferFunction::preset(c.map) : c.points, c.range[0],
                                   c.range[1], c.scale == style::DataScale::Log,
                                   {c.nanColour[0], c.nanColour[1], c.nanColour[2]});
}

std::string dataChannel(const std::string& field) { return "data." + field; }

Image legendImage(const style::ColourByParams& c, int width, int height)
{
    if (width < 1 || height < 1)
        throw ValueError("legend of " + std::to_string(width) + "x" + std::to_string(height) + " pixels (expected at least 1x1)");
    const style::TransferFunction tf = colourTransfer(c);
    Image img(width, height, {"R", "G", "B", "A", dataChannel(c.field)});
    for (int i = 0; i < width; ++i) {
        const double v = tf.valueAt((i + 0.5) / width);
        const auto rgb = tf.linear(v);
        for (int j = 0; j < height; ++j) {
            float* p = img.data.data() + (std::size_t(j) * width + i) * 5;
            p[0] = float(rgb[0]);
            p[1] = float(rgb[1]);
            p[2] = float(rgb[2]);
            p[3] = 1;
            p[4] = float(v);
        }
    }
    return img;
}

} // namespace cubist::pipeline
