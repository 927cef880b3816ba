#include <cubist/pipeline/player.h>

#include <cubist/analysis/fields.h>
#include <cubist/core/error.h>
#include <cubist/pipeline/data_map.h>
#include <cubist/render/rasteriser.h>
#include <cubist/volume/cube.h>
#include <cubist/volume/slice.h>

#include <algorithm>

namespace cubist::pipeline {
namespace {

class CpuBackend final : public Backend {
public:
    explicit CpuBackend(bool id) { mOpt.idChannel = id; }
    void draw(const draw::DrawList& d, Image& out) override { mRaster.draw(d, out, mOpt); }

private:
    render::Rasteriser mRaster;
    render::RasterOptions mOpt;
};

} // namespace

std::unique_ptr<Backend> cpuBackend(bool idChannel) { return std::make_unique<CpuBackend>(idChannel); }

Player::Player(style::Style& s, Backend& b, PlayerOptions o) : mStyle(s), mBackend(b), mOpt(std::move(o)) {}
Player::~Player() = default;

void Player::frame(double T, const std::optional<volume::SliceGeometry>& plane, Image& out)
{
    if (plane) mStyle.frame(*plane, T, mList);
    else mStyle.frame(T, mList);
    const bool data = mOpt.dataCube && !mOpt.dataFields.empty();
    if (!mOpt.importance && !data) {
        mBackend.draw(mList, out);
        return;
    }
    // The importance field and the data fields on the same plane, as more channels.
    mBackend.draw(mList, mImage);
    const volume::Cube& cube = mOpt.importance ? *mOpt.importance : *mOpt.dataCube;
    const auto& info = cube.info;
    volume::SliceGeometry g;
    if (plane) {
        g = *plane;
    } else {
        const double t = mOpt.samplingTime ? mOpt.samplingTime(T) : T;
        g = volume::resolvePlane(volume::PlaneSpec::time(std::clamp(t, 0.0, double(info.depth - 1))), info,
                                 mImage.width, mImage.height);
    }
    const bool reuse = mFrames++ > 0;
    std::size_t layers = 0;
    auto names = mImage.channels;
    const auto add = [&](const volume::Cube& c, const std::string& field, const std::string& channel) {
        volume::SliceOptions so;
        so.field = field;
        if (mLayers.size() <= layers) mLayers.resize(layers + 1);
        Image& img = mLayers[layers++];
        if (!reuse) {
            volume::sliceCube(c, g, so, img);
        } else {
            auto it = std::find_if(mSlicers.begin(), mSlicers.end(), [&](const auto& e) { return e.first == &c; });
            if (it == mSlicers.end())
                it = mSlicers.insert(mSlicers.end(), {&c, std::make_unique<volume::CubeSlicer>(c)});
            it->second->slice(g, so, img);
        }
        if (img.width != mImage.width || img.height != mImage.height)
            throw ValueError(channel + " layer of " + std::to_string(img.width) + "x" + std::to_string(img.height) +
                             " for a frame of " + std::to_string(mImage.width) + "x" + std::to_string(mImage.height));
        names.push_back(channel);
    };
    if (mOpt.importance) add(*mOpt.importance, analysis::kImportanceField, "importance");
    if (data)
        for (const auto& f : mOpt.dataFields) add(*mOpt.dataCube, f, dataChannel(f));
    if (out.width != mImage.width || out.height != mImage.height || out.channels != names)
        out = Image(mImage.width, mImage.height, names);
    const int nc = mImage.numChannels(), oc = int(names.size());
    for (std::size_t k = 0; k < std::size_t(mImage.width) * mImage.height; ++k) {
        for (int c = 0; c < nc; ++c) out.data[k * oc + c] = mImage.data[k * nc + c];
        for (std::size_t e = 0; e < layers; ++e) out.data[k * oc + nc + e] = mLayers[e].data[k * mLayers[e].numChannels()];
    }
}

void play(Player& p, int first, int count, const std::vector<volume::SliceGeometry>& planes,
          const std::function<void(int, const Image&)>& sink, const ProgressFn& progress)
{
    if (!planes.empty() && int(planes.size()) != count)
        throw ValueError("play: " + std::to_string(planes.size()) + " planes for " + std::to_string(count) + " frames");
    Image img;
    for (int i = 0; i < count; ++i) {
        const double T = first + i;
        p.frame(T, planes.empty() ? std::nullopt : std::optional<volume::SliceGeometry>(planes[i]), img);
        sink(i, img);
        reportProgress(progress, i + 1, count);
    }
}

} // namespace cubist::pipeline
