// The plain slice style: a cutting plane through the cube at each t (the foundation's
// slices, drawn through the same path as every other style).
#include "detail/common.h"
#include "detail/styles_impl.h"

#include <cubist/core/error.h>
#include <cubist/volume/cube.h>
#include <cubist/volume/plane.h>
#include <cubist/volume/slice.h>

namespace cubist::style::detail {

namespace {

class Slice final : public Style {
public:
    const char* name() const override { return "slice"; }
    Slice(const StyleParams& p, const Scene& s) : mP(p.slice), mTime(p.time), mShift(p.transform.timeShift), mCube(s.cube)
    {
        if (!mCube) throw ValueError("slice style needs a cube to cut");
        mInterp = mP.interp;
    }

    DrawList frame(double T) override
    {
        DrawList d;
        frameAtTime(mTime.at(T), T, d);
        return d;
    }

    void frameAtTime(double tBase, double T, DrawList& d) override
    {
        const auto& info = mCube->info;
        const double t = tBase + mShift;
        // The frame's centre in index space is ((W - 1) / 2, (H - 1) / 2): voxel x sits at x,
        // so a W-wide extent about it puts pixel i on voxel i, as `cubist slice --time` does
        // (W / 2 shifted every pixel by half a voxel: issue 11's defect).
        volume::PlaneSpec spec = volume::PlaneSpec::pointNormal(
            {(info.width - 1) / 2.0, (info.height - 1) / 2.0, t}, {mP.normal[0], mP.normal[1], mP.normal[2]});
        spec.extentW = info.width;
        spec.extentH = info.height;
        draw(volume::resolvePlane(spec, info, info.width, info.height), t, d);
        (void)T;
    }

    /// Any plane: the cube sampled on it, as `cubist slice` samples it (slice.normal applies
    /// only without a plane).
    void frame(const volume::SliceGeometry& plane, double, DrawList& d) override
    {
        volume::SliceGeometry g = plane;
        g.origin[2] += mShift;
        draw(g, g.origin[2], d);
    }

private:
    void draw(const volume::SliceGeometry& geom, double t, DrawList& d) const
    {
        volume::SliceOptions so;
        so.interp = mInterp;
        const Image img = volume::sliceCube(*mCube, geom, so);
        auto tex = std::make_shared<Texture>();
        tex->width = img.width;
        tex->height = img.height;
        tex->channels = 3;
        tex->name = "slice t=" + std::to_string(t);
        tex->data.resize(std::size_t(img.width) * img.height * 3);
        const int nc = img.numChannels();
        for (std::size_t i = 0; i < std::size_t(img.width) * img.height; ++i) {
            Rgb c;
            for (int k = 0; k < 3; ++k) c[k] = img.data[i * nc + (nc >= 3 ? k : 0)];
            c = saturate(c, mP.saturation);
            for (int k = 0; k < 3; ++k) tex->data[i * 3 + k] = c[k];
        }
        d = DrawList{};
        d.width = geom.width;
        d.height = geom.height;
        d.background = {0, 0, 0};
        ImageLayer l;
        l.texture = d.addTexture(tex);
        d.layers.emplace_back(l);
    }

    SliceParams mP;
    TimeParams mTime;
    double mShift;
    const volume::Cube* mCube;
    volume::Interp mInterp;
};

} // namespace

std::unique_ptr<Style> makeSlice(const StyleParams& p, const Scene& s) { return std::make_unique<Slice>(p, s); }

} // namespace cubist::style::detail
