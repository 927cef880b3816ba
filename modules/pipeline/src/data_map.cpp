#include <cubist/pipeline/data_map.h>

#include <cubist/core/error.h>
#include <cubist/core/text.h>
#include <cubist/solids/bspline.h>
#include <cubist/volume/cube.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/slice.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

namespace cubist::pipeline {

namespace {

bool sampled(const solids::Solid& s)
{
    return s.kind == solids::SolidKind::Worm || (s.kind == solids::SolidKind::KdCell && s.hasTrack("x0"));
}

/// Each kd-tree cell's mean of `field` per frame (the pixels whose centres lie in its
/// rectangle at t, at least one, as solids::buildKdTree takes the mean colour), from a
/// per-frame 2D prefix sum in double, fitted on the cell's x0 layout (so that the style's
/// tracks share one set of basis weights) and held within its samples' range.
std::size_t sampleCellTracks(std::vector<solids::Solid>& solids, const volume::Cube& cube, const std::string& field)
{
    std::vector<solids::Solid*> cells;
    for (auto& s : solids)
        if (s.kind == solids::SolidKind::KdCell && s.hasTrack("x0") && !s.hasTrack(field)) cells.push_back(&s);
    if (cells.empty()) return 0;
    const int W = cube.info.width, H = cube.info.height, D = cube.info.depth;
    std::vector<std::vector<double>> mean(cells.size(), std::vector<double>(std::size_t(std::max(D, 0))));
    std::vector<float> frame;
    std::vector<double> pre(std::size_t(W + 1) * (H + 1));
    const auto P = [&](int x, int y) -> double& { return pre[std::size_t(y) * (W + 1) + x]; };
    for (int t = 0; t < D; ++t) {
        volume::readFrame(cube, field, t, frame);
        for (int y = 1; y <= H; ++y)
            for (int x = 1; x <= W; ++x)
                P(x, y) = double(frame[std::size_t(y - 1) * W + (x - 1)]) + P(x - 1, y) + P(x, y - 1) - P(x - 1, y - 1);
        for (std::size_t c = 0; c < cells.size(); ++c) {
            const solids::Solid& s = *cells[c];
            const double r[4] = {s.track("x0").at(t), s.track("y0").at(t), s.track("x1").at(t), s.track("y1").at(t)};
            const int x0 = std::clamp(int(std::lround(r[0])), 0, W - 1), y0 = std::clamp(int(std::lround(r[1])), 0, H - 1);
            const int x1 = std::clamp(int(std::lround(r[2])), x0 + 1, W), y1 = std::clamp(int(std::lround(r[3])), y0 + 1, H);
            mean[c][std::size_t(t)] = (P(x1, y1) - P(x0, y1) - P(x1, y0) + P(x0, y0)) / (double(x1 - x0) * (y1 - y0));
        }
    }
    std::vector<double> times(std::size_t(std::max(D, 0)));
    for (int t = 0; t < D; ++t) times[std::size_t(t)] = t;
    std::unique_ptr<solids::TrackFitter> fitter;
    for (std::size_t c = 0; c < cells.size(); ++c) {
        solids::Solid& s = *cells[c];
        const solids::BSplineLayout& layout = s.track("x0").layout;
        if (!fitter || !(fitter->layout() == layout)) fitter = std::make_unique<solids::TrackFitter>(layout, times);
        solids::Track k;
        k.layout = layout;
        const auto& v = mean[c];
        double lo = std::numeric_limits<double>::infinity(), hi = -lo;
        bool finite = true;
        for (double x : v) {
            finite &= std::isfinite(x);
            if (std::isfinite(x)) lo = std::min(lo, x), hi = std::max(hi, x);
        }
        if (finite) {
            k.control = fitter->fit(v);
            k.lo = lo; // held within the samples' range, as colour tracks are (kColourFit)
            k.hi = hi;
        } else { // NaN or infinities in the cell at some frame: the data says no value (the NaN colour)
            k.control.assign(std::size_t(layout.count()), std::numeric_limits<double>::quiet_NaN());
        }
        s.tracks.emplace_back(field, std::move(k));
    }
    return cells.size();
}

/// A float field's frames as 3-channel textures, each channel the value.
class FieldFrames final : public style::FrameSource {
public:
    FieldFrames(const volume::Cube& c, std::string field) : mCube(c), mField(std::move(field)) {}
    int width() const override { return mCube.info.width; }
    int height() const override { return mCube.info.height; }
    int frameCount() const override { return mCube.info.depth; }
    std::string name() const override { return mCube.info.source + " (field " + mField + ")"; }
    draw::TexturePtr read(int t) override
    {
        if (t < 0 || t >= frameCount())
            throw ValueError(name() + ": frame " + std::to_string(t) + " is outside 0.." + std::to_string(frameCount() - 1));
        volume::readFrame(mCube, mField, t, mFrame);
        auto tex = std::make_shared<draw::Texture>();
        tex->width = width();
        tex->height = height();
        tex->channels = 3;
        tex->name = mField + " " + std::to_string(t);
        tex->data.resize(mFrame.size() * 3);
        for (std::size_t i = 0; i < mFrame.size(); ++i) tex->data[3 * i] = tex->data[3 * i + 1] = tex->data[3 * i + 2] = mFrame[i];
        return tex;
    }

private:
    const volume::Cube& mCube;
    std::string mField;
    std::vector<float> mFrame;
};

} // namespace

std::unique_ptr<style::FrameSource> fieldFrames(const volume::Cube& cube, const std::string& field)
{
    if (cube.fieldType(field) != volume::FieldType::Float) // fieldType names the fields when absent
        throw ValueError(printable(cube.info.source) + ": data field '" + printable(field) +
                         "' is a vec3 field (expected a float field to map)");
    return std::make_unique<FieldFrames>(cube, field);
}

std::size_t sampleDataTracks(std::vector<solids::Solid>& solids, const volume::Cube& cube, const std::vector<std::string>& fields)
{
    std::size_t added = 0;
    for (const std::string& f : fields) {
        bool needed = false;
        for (const auto& s : solids) needed |= sampled(s) && !s.hasTrack(f);
        if (!needed) continue;
        if (cube.fieldType(f) != volume::FieldType::Float) // fieldType names the fields when absent
            throw ValueError(printable(cube.info.source) + ": data field '" + printable(f) +
                             "' is a vec3 field (expected a float field to map)");
        added += sampleCellTracks(solids, cube, f);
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
