#include <cubist/core/error.h>
#include <cubist/solids/bspline.h>

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <random>

namespace cubist::solids {

BSplineLayout::BSplineLayout(double t0, double t1, int count) : mT0(t0), mT1(t1), mCount(count)
{
    if (count < 4) throw ValueError("B-spline with " + std::to_string(count) + " control points: needs at least 4");
    if (!std::isfinite(t0) || !std::isfinite(t1) || t1 < t0)
        throw ValueError("B-spline interval [" + std::to_string(t0) + ", " + std::to_string(t1) +
                         "] is not a finite interval");
    mInvH = t1 > t0 ? double(count - 3) / (t1 - t0) : 0.0;
}

double BSplineLayout::local(double t, int& span) const
{
    const double u = (std::clamp(t, mT0, mT1) - mT0) * mInvH; // in [0, count - 3]
    span = std::min(int(u), mCount - 4);
    return u - span;
}

BasisWeights BSplineLayout::weights(double t) const
{
    BasisWeights b;
    const double s = local(t, b.first), s2 = s * s, s3 = s2 * s, r = 1 - s;
    b.w[0] = r * r * r / 6;
    b.w[1] = (3 * s3 - 6 * s2 + 4) / 6;
    b.w[2] = (-3 * s3 + 3 * s2 + 3 * s + 1) / 6;
    b.w[3] = s3 / 6;
    return b;
}

BasisWeights BSplineLayout::derivativeWeights(double t) const
{
    BasisWeights b;
    const double s = local(t, b.first), s2 = s * s, r = 1 - s;
    if (t < mT0 || t > mT1 || mT1 == mT0) return b; // held outside: flat
    b.w[0] = -r * r / 2 * mInvH;
    b.w[1] = (3 * s2 - 4 * s) / 2 * mInvH;
    b.w[2] = (-3 * s2 + 2 * s + 1) / 2 * mInvH;
    b.w[3] = s2 / 2 * mInvH;
    return b;
}

struct TrackFitter::Impl {
    Eigen::SparseMatrix<double> at;     ///< A transposed: count x n
    Eigen::SparseMatrix<double> normal; ///< A A^T (plus the penalty when regularised)
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt;
};

TrackFitter::TrackFitter(const BSplineLayout& layout, std::vector<double> times)
    : mLayout(layout), mTimes(std::move(times)), mImpl(std::make_unique<Impl>())
{
    const int m = layout.count();
    const int n = int(mTimes.size());
    if (n == 0) throw ValueError("track fit: no samples");
    for (double t : mTimes)
        if (!std::isfinite(t)) throw ValueError("track fit: a sample time is not finite");
    std::vector<Eigen::Triplet<double>> trip;
    trip.reserve(std::size_t(n) * 4);
    for (int i = 0; i < n; ++i) {
        const BasisWeights b = layout.weights(mTimes[i]);
        for (int k = 0; k < 4; ++k) trip.emplace_back(b.first + k, i, b.w[k]);
    }
    mImpl->at.resize(m, n);
    mImpl->at.setFromTriplets(trip.begin(), trip.end());
    Eigen::SparseMatrix<double> normal = mImpl->at * mImpl->at.transpose();
    std::vector<double> distinct = mTimes;
    std::sort(distinct.begin(), distinct.end());
    distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
    if (int(distinct.size()) < m || layout.t1() == layout.t0()) {
        // Under-determined: close it with a curvature penalty on the control points (second
        // differences, whose null space is the straight lines) and a tiny ridge for what the
        // samples and the penalty leave free.
        mRegularised = true;
        double trace = 0;
        for (int j = 0; j < m; ++j) trace += normal.coeff(j, j);
        const double scale = trace / m;
        const double lambda = 1e-6 * scale, mu = 1e-12 * scale;
        std::vector<Eigen::Triplet<double>> pen;
        for (int j = 0; j + 2 < m; ++j) {
            const int idx[3] = {j, j + 1, j + 2};
            const double d[3] = {1, -2, 1};
            for (int a = 0; a < 3; ++a)
                for (int c = 0; c < 3; ++c) pen.emplace_back(idx[a], idx[c], lambda * d[a] * d[c]);
        }
        for (int j = 0; j < m; ++j) pen.emplace_back(j, j, mu);
        Eigen::SparseMatrix<double> p(m, m);
        p.setFromTriplets(pen.begin(), pen.end());
        normal += p;
    }
    mImpl->normal = normal;
    mImpl->ldlt.compute(normal);
    if (mImpl->ldlt.info() != Eigen::Success)
        throw ValueError("track fit: the normal matrix of " + std::to_string(m) + " control points and " +
                         std::to_string(n) + " samples could not be factorised");
}

TrackFitter::~TrackFitter() = default;
TrackFitter::TrackFitter(TrackFitter&&) noexcept = default;
TrackFitter& TrackFitter::operator=(TrackFitter&&) noexcept = default;

void TrackFitter::fitMany(const double* samples, std::int64_t tracks, double* control) const
{
    const int n = int(mTimes.size()), m = mLayout.count();
    // Blocks of tracks keep the right-hand side in cache; the result does not depend on the
    // block size (each column is solved independently).
    constexpr std::int64_t kBlock = 512;
    for (std::int64_t k0 = 0; k0 < tracks; k0 += kBlock) {
        const std::int64_t nb = std::min(kBlock, tracks - k0);
        Eigen::Map<const Eigen::MatrixXd> y(samples + k0 * n, n, nb);
        Eigen::Map<Eigen::MatrixXd> c(control + k0 * m, m, nb);
        const Eigen::MatrixXd rhs = mImpl->at * y;
        c = mImpl->ldlt.solve(rhs);
    }
}

std::vector<double> TrackFitter::fit(const std::vector<double>& samples) const
{
    if (samples.size() != mTimes.size())
        throw ValueError("track fit: " + std::to_string(samples.size()) + " samples for " +
                         std::to_string(mTimes.size()) + " sample times");
    std::vector<double> c(mLayout.count());
    fitMany(samples.data(), 1, c.data());
    return c;
}

std::vector<double> TrackFitter::fitBounded(const std::vector<double>& samples, double lo, double hi) const
{
    if (!(lo <= hi)) throw ValueError("bounded track fit: empty range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    std::vector<double> c = fit(samples);
    const int m = mLayout.count();
    // 0: free; -1: fixed at lo; +1: fixed at hi.
    std::vector<int> state(m, 0);
    const Eigen::VectorXd rhs = mImpl->at * Eigen::Map<const Eigen::VectorXd>(samples.data(), Eigen::Index(samples.size()));
    for (int round = 0; round < m; ++round) {
        bool moved = false;
        for (int j = 0; j < m; ++j) {
            if (state[j] != 0) continue;
            if (c[j] < lo) state[j] = -1, moved = true;
            else if (c[j] > hi) state[j] = 1, moved = true;
        }
        if (!moved) break;
        // Refit the free points with the fixed ones moved to the right-hand side:
        // N_ff c_f = b_f - N_fx c_x.
        std::vector<int> freeIdx;
        Eigen::VectorXd cx = Eigen::VectorXd::Zero(m);
        for (int j = 0; j < m; ++j) {
            if (state[j] == 0) freeIdx.push_back(j);
            else cx[j] = c[j] = state[j] < 0 ? lo : hi;
        }
        if (freeIdx.empty()) break;
        const int nf = int(freeIdx.size());
        Eigen::SparseMatrix<double> sel(m, nf);
        std::vector<Eigen::Triplet<double>> trip;
        for (int k = 0; k < nf; ++k) trip.emplace_back(freeIdx[k], k, 1.0);
        sel.setFromTriplets(trip.begin(), trip.end());
        const Eigen::SparseMatrix<double> nff = Eigen::SparseMatrix<double>(sel.transpose() * mImpl->normal) * sel;
        const Eigen::VectorXd bf = sel.transpose() * (rhs - mImpl->normal * cx);
        Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(nff);
        if (ldlt.info() != Eigen::Success) break; // keep what is fixed; clamped below
        const Eigen::VectorXd cf = ldlt.solve(bf);
        for (int k = 0; k < nf; ++k) c[freeIdx[k]] = cf[k];
    }
    for (double& v : c) v = std::clamp(v, lo, hi); // rounding, and the factorisation's fallback
    return c;
}

Track fitFrames(double t0, const std::vector<double>& samples, double spacing, FitBound bound)
{
    if (samples.empty()) throw ValueError("track fit: no samples");
    if (!(spacing > 0)) throw ValueError("track fit: control point spacing must be positive");
    const int n = int(samples.size());
    // No more control points than samples (while there are at least four), so that the fit
    // stays well-posed and exact; shorter tracks get four points and the curvature penalty.
    const int intervals = std::max(1, std::min(int(std::ceil((n - 1) / spacing)), n - 3));
    Track tr{BSplineLayout(t0, t0 + n - 1, intervals + 3), {}};
    std::vector<double> times(n);
    for (int i = 0; i < n; ++i) times[i] = t0 + i;
    const TrackFitter fitter(tr.layout, times);
    if (bound == FitBound::None) {
        tr.control = fitter.fit(samples);
        return tr;
    }
    for (double v : samples)
        if (!std::isfinite(v)) throw ValueError("track fit: a sample is not finite");
    const auto [lo, hi] = std::minmax_element(samples.begin(), samples.end());
    if (bound == FitBound::BoundControl) {
        tr.control = fitter.fitBounded(samples, *lo, *hi);
    } else {
        tr.control = fitter.fit(samples);
        if (bound == FitBound::ClampControl)
            for (double& v : tr.control) v = std::clamp(v, *lo, *hi);
        else
            tr.lo = *lo, tr.hi = *hi;
    }
    return tr;
}

namespace {

/// Dense sample times over a layout's interval: enough to determine `count` points.
std::vector<double> denseTimes(const BSplineLayout& l, int count)
{
    const int n = std::max(16, 4 * count);
    std::vector<double> t(n);
    for (int i = 0; i < n; ++i) t[i] = l.t0() + (l.t1() - l.t0()) * i / (n - 1);
    return t;
}

std::vector<double> sampleTrack(const BSplineLayout& l, const std::vector<double>& c, const std::vector<double>& t)
{
    std::vector<double> y(t.size());
    for (std::size_t i = 0; i < t.size(); ++i) y[i] = l.weights(t[i]).apply(c.data());
    return y;
}

} // namespace

Track smooth(const Track& tr, int fewer)
{
    if (fewer < 4) throw ValueError("smoothing to " + std::to_string(fewer) + " control points: needs at least 4");
    if (tr.layout.t1() == tr.layout.t0() || fewer >= tr.layout.count()) return tr;
    const auto times = denseTimes(tr.layout, tr.layout.count());
    const BSplineLayout coarse(tr.layout.t0(), tr.layout.t1(), fewer);
    const auto cc = TrackFitter(coarse, times).fit(sampleTrack(tr.layout, tr.control, times));
    Track out = tr; // keeps the range
    out.control = TrackFitter(tr.layout, times).fit(sampleTrack(coarse, cc, times));
    return out;
}

Track addNoise(const Track& tr, double amplitude, int knots, std::uint64_t seed)
{
    if (knots < 4) throw ValueError("noise with " + std::to_string(knots) + " control points: needs at least 4");
    if (!(amplitude >= 0) || !std::isfinite(amplitude)) throw ValueError("noise amplitude must be finite and >= 0");
    const BSplineLayout nl(tr.layout.t0(), tr.layout.t1(), knots);
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-amplitude, amplitude);
    std::vector<double> nc(knots);
    for (double& v : nc) v = u(rng);
    const auto times = denseTimes(tr.layout, std::max(tr.layout.count(), knots));
    const auto proj = TrackFitter(tr.layout, times).fit(sampleTrack(nl, nc, times));
    Track out = tr;
    for (std::size_t j = 0; j < out.control.size(); ++j) out.control[j] += proj[j];
    return out;
}

} // namespace cubist::solids
