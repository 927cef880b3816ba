#include <cubist/analysis/sat.h>
#include <cubist/core/error.h>
#include <cubist/solids/kdtree.h>
#include <cubist/volume/frames.h>

#include <algorithm>
#include <array>
#include <cmath>

namespace cubist::solids {
namespace {

using Rect = std::array<double, 4>; // x0, y0, x1, y1

/// The position c in [lo, hi] along `axis` (0: x, 1: y) where the importance of the slab
/// [t0, t1) inside `r` left of (above) c equals that right of (below) it. Bisection: the
/// importance to one side is non-decreasing in c.
double balancedCut(const analysis::SummedAreaTable& sat, const Rect& r, int axis, double t0, double t1, double lo, double hi)
{
    auto part = [&](double c) {
        return axis == 0 ? sat.boxSum(r[0], r[1], t0, c, r[3], t1) : sat.boxSum(r[0], r[1], t0, r[2], c, t1);
    };
    const double total = sat.boxSum(r[0], r[1], t0, r[2], r[3], t1);
    if (!(total > 0)) return 0.5 * (lo + hi); // no importance: halve the cell
    const double half = 0.5 * total;
    if (part(lo) >= half) return lo;
    if (part(hi) <= half) return hi;
    double a = lo, b = hi;
    for (int i = 0; i < 50 && b - a > 1e-6; ++i) {
        const double m = 0.5 * (a + b);
        (part(m) < half ? a : b) = m;
    }
    return 0.5 * (a + b);
}

} // namespace

std::vector<Solid> buildKdTree(const analysis::SummedAreaTable& sat, const volume::Cube* colour, double fps,
                               const KdTreeOptions& o, const ProgressFn& progress)
{
    if (o.depth < 1 || o.depth > 16) throw ValueError("kd-tree depth " + std::to_string(o.depth) + " is outside 1..16");
    if (!(o.balance >= 0 && o.balance < 0.5)) throw ValueError("kd-tree balance " + std::to_string(o.balance) + " is outside [0, 0.5)");
    const int W = sat.width(), H = sat.height(), D = sat.depth();
    if (colour && (colour->info.width != W || colour->info.height != H || colour->info.depth != D))
        throw ValueError(colour->info.source + ": colour cube size differs from the importance table's");
    const double s = o.slabHalfWidth >= 0 ? o.slabHalfWidth : std::max(1.0, std::round(0.25 * (fps > 0 ? fps : 24)));
    const int nodes = 1 << (o.depth + 1); // heap order: node 1 is the frame, children 2n, 2n + 1
    std::vector<std::vector<Rect>> bounds(nodes);
    bounds[1].assign(D, Rect{0, 0, double(W), double(H)});
    std::vector<Track> cuts(nodes);
    std::vector<double> samples(D);
    std::int64_t done = 0;
    const std::int64_t work = (std::int64_t(1) << o.depth) - 1;
    for (int n = 1; n < (1 << o.depth); ++n) { // inner nodes, parents before children
        const int depth = int(std::log2(n));
        const int axis = depth % 2; // vertical first, then horizontal, alternating
        auto range = [&](const Rect& r, double& lo, double& hi) {
            const double a = r[axis], b = r[axis + 2];
            lo = a + o.balance * (b - a);
            hi = b - o.balance * (b - a);
        };
        for (int t = 0; t < D; ++t) {
            double lo, hi;
            range(bounds[n][t], lo, hi);
            samples[t] = balancedCut(sat, bounds[n][t], axis, std::max(0.0, t - s), std::min(double(D), t + s + 1), lo, hi);
        }
        cuts[n] = fitFrames(0, samples, o.spacing);
        bounds[2 * n].resize(D);
        bounds[2 * n + 1].resize(D);
        for (int t = 0; t < D; ++t) {
            double lo, hi;
            range(bounds[n][t], lo, hi);
            const double c = std::clamp(cuts[n].at(t), lo, hi); // the smoothed cut, kept inside
            Rect a = bounds[n][t], b = bounds[n][t];
            a[axis + 2] = c;
            b[axis] = c;
            bounds[2 * n][t] = a;
            bounds[2 * n + 1][t] = b;
        }
        reportProgress(progress, ++done, work);
    }
    // Mean colour of every cell per frame, from a per-frame 2D prefix sum of the colour.
    std::vector<std::array<std::vector<double>, 3>> mean;
    if (colour) {
        mean.resize(nodes);
        for (int n = 2; n < nodes; ++n)
            for (auto& c : mean[n]) c.resize(D);
        std::vector<float> frame;
        std::vector<double> pre(std::size_t(W + 1) * (H + 1) * 3);
        for (int t = 0; t < D; ++t) {
            volume::readFrame(*colour, colour->defaultField(), t, frame);
            std::fill(pre.begin(), pre.end(), 0.0);
            auto P = [&](int x, int y, int c) -> double& { return pre[(std::size_t(y) * (W + 1) + x) * 3 + c]; };
            for (int y = 1; y <= H; ++y)
                for (int x = 1; x <= W; ++x)
                    for (int c = 0; c < 3; ++c)
                        P(x, y, c) = frame[(std::size_t(y - 1) * W + (x - 1)) * 3 + c] + P(x - 1, y, c) + P(x, y - 1, c) -
                                     P(x - 1, y - 1, c);
            for (int n = 2; n < nodes; ++n) {
                const Rect& r = bounds[n][t];
                // pixels whose centres lie in the cell (at least one)
                const int x0 = std::clamp(int(std::lround(r[0])), 0, W - 1), y0 = std::clamp(int(std::lround(r[1])), 0, H - 1);
                const int x1 = std::clamp(int(std::lround(r[2])), x0 + 1, W), y1 = std::clamp(int(std::lround(r[3])), y0 + 1, H);
                const double area = double(x1 - x0) * (y1 - y0);
                for (int c = 0; c < 3; ++c)
                    mean[n][c][t] = (P(x1, y1, c) - P(x0, y1, c) - P(x1, y0, c) + P(x0, y0, c)) / area;
            }
        }
    }
    std::vector<Solid> out;
    for (int n = 2; n < nodes; ++n) {
        Solid so;
        so.kind = SolidKind::KdCell;
        so.id = std::uint64_t(n);
        so.t0 = 0;
        so.t1 = D - 1;
        const char* names[4] = {"x0", "y0", "x1", "y1"};
        for (int k = 0; k < 4; ++k) {
            for (int t = 0; t < D; ++t) samples[t] = bounds[n][t][k];
            so.tracks.emplace_back(names[k], fitFrames(0, samples, o.spacing));
        }
        if (n < (1 << o.depth)) so.tracks.emplace_back("cut", cuts[n]);
        if (colour) {
            const char* cn[3] = {"r", "g", "b"};
            for (int c = 0; c < 3; ++c) so.tracks.emplace_back(cn[c], fitFrames(0, mean[n][c], o.spacing, kColourFit));
        }
        out.push_back(std::move(so));
    }
    return out;
}

} // namespace cubist::solids
