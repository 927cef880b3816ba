// The plain slice style: a cutting plane through the cube at each t (the foundation's
// slices, drawn through the same path as every other style).
#include "detail/common.h"
#include "detail/styles_impl.h"

#include <cubist/core/error.h>
#include <cubist/volume/cube.h>
#include <cubist/volume/plane.h>
#include <cubist/volume/slice.h>

#include <memory>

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
    /// The frame's slice. A style draws frame after frame of one cube (a render, the viewer):
    /// from its second slice on, through a CubeSlicer, whose leaf index (built at that slice)
    /// the later frames share; the first through sliceCube, so that a one-frame render does
    /// not build the index. Both give the same bits.
    Image slice(const volume::SliceGeometry& geom, const volume::SliceOptions& so)
    {
        if (mSlices++ == 0) return volume::sliceCube(*mCube, geom, so);
        if (!mSlicer) mSlicer = std::make_unique<volume::CubeSlicer>(*mCube);
        return mSlicer->slice(geom, so);
    }

    void draw(const volume::SliceGeometry& geom, double t, DrawList& d)
    {
        volume::SliceOptions so;
        so.interp = mInterp;
        Image img = slice(geom, so);
        auto tex = std::make_shared<Texture>();
        tex->width = img.width;
        tex->height = img.height;
        tex->channels = 3;
        tex->name = "slice t=" + std::to_string(t);
        const int nc = img.numChannels();
        const std::size_t n = std::size_t(img.width) * img.height;
        if (nc == 3) {
            // R, G, B already: saturated in place (saturate(c, 1) is c), the buffer handed on.
            if (mP.saturation != 1)
                for (std::size_t i = 0; i < n; ++i) {
                    Rgb c{img.data[i * 3], img.data[i * 3 + 1], img.data[i * 3 + 2]};
                    c = saturate(c, mP.saturation);
                    for (int k = 0; k < 3; ++k) img.data[i * 3 + k] = c[k];
                }
            tex->data = std::move(img.data);
        } else {
            tex->data.resize(n * 3);
            for (std::size_t i = 0; i < n; ++i) {
                Rgb c;
                for (int k = 0; k < 3; ++k) c[k] = img.data[i * nc + (nc >= 3 ? k : 0)];
                c = saturate(c, mP.saturation);
                for (int k = 0; k < 3; ++k) tex->data[i * 3 + k] = c[k];
            }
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
    long mSlices = 0;
    std::unique_ptr<volume::CubeSlicer> mSlicer;
};

} // namespace

std::unique_ptr<Style> makeSlice(const StyleParams& p, const Scene& s) { return std::make_unique<Slice>(p, s); }

} // namespace cubist::style::detail
