#include <cubist/pipeline/sweep.h>

#include <cubist/core/error.h>
#include <cubist/core/memory.h>
#include <cubist/core/text.h>
#include <cubist/volume/frames.h>

#include <array>
#include <utility>
#include <vector>

namespace cubist::pipeline {

SweepAxis parseSweepAxis(const std::string& text, const std::string& what)
{
    if (text == "x") return SweepAxis::X;
    if (text == "y") return SweepAxis::Y;
    if (text == "z") return SweepAxis::Z;
    throw ValueError(what + " '" + printable(text) + "': expected x, y or z");
}

const char* toString(SweepAxis a)
{
    switch (a) {
    case SweepAxis::X: return "x";
    case SweepAxis::Y: return "y";
    case SweepAxis::Z: return "z";
    }
    return "?";
}

volume::Cube sweepCube(const volume::Cube& cube, SweepAxis axis)
{
    if (axis == SweepAxis::Z) return cube;
    if (cube.info.kind == "video")
        throw ValueError(printable(cube.info.source) + ": sweep " + toString(axis) +
                         ": a video sweeps along t only (expected a scientific volume)");
    const int n[3] = {cube.info.width, cube.info.height, cube.info.depth};
    // The source axis each turned axis comes from: sweep x: (y, z, x); sweep y: (z, x, y).
    const std::array<int, 3> from = axis == SweepAxis::X ? std::array<int, 3>{1, 2, 0} : std::array<int, 3>{2, 0, 1};
    volume::Cube out;
    out.info = cube.info;
    const double sp[3] = {cube.info.spacing.x, cube.info.spacing.y, cube.info.spacing.z};
    const double og[3] = {cube.info.origin.x, cube.info.origin.y, cube.info.origin.z};
    out.info.width = n[from[0]];
    out.info.height = n[from[1]];
    out.info.depth = out.info.sourceFrames = n[from[2]];
    out.info.firstFrame = 0;
    out.info.spacing = {sp[from[0]], sp[from[1]], sp[from[2]]};
    out.info.origin = {og[from[0]], og[from[1]], og[from[2]]};
    out.info.axes = {cube.info.axes[from[0]], cube.info.axes[from[1]], cube.info.axes[from[2]]};
    const std::size_t voxels = std::size_t(n[0]) * n[1] * n[2];
    for (const auto& f : cube.fields()) {
        const int comps = f.type == volume::FieldType::Vec3 ? 3 : 1;
        checkMemory(4.0 * comps * 2 * double(voxels), printable(cube.info.source) + ": sweep " + toString(axis) +
                                                          " of field '" + printable(f.name) + "'");
        std::vector<float> src;
        volume::readFrames(cube, f.name, 0, n[2], src);
        const int W = out.info.width, H = out.info.height;
        volume::FieldWriter w(out.info, comps, f.name);
        std::vector<float> frame(std::size_t(W) * H * comps);
        int idx[3];
        for (int k = 0; k < out.info.depth; ++k) {
            idx[from[2]] = k;
            for (int j = 0; j < H; ++j) {
                idx[from[1]] = j;
                for (int i = 0; i < W; ++i) {
                    idx[from[0]] = i;
                    const std::size_t s = ((std::size_t(idx[2]) * n[1] + idx[1]) * n[0] + idx[0]) * comps;
                    const std::size_t d = (std::size_t(j) * W + i) * comps;
                    for (int c = 0; c < comps; ++c) frame[d + c] = src[s + c];
                }
            }
            w.add(frame.data());
        }
        w.finishInto(out);
    }
    return out;
}

} // namespace cubist::pipeline
