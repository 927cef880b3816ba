#include <cubist/analysis/fields.h>
#include <cubist/core/error.h>
#include <cubist/volume/frames.h>

#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace cubist::analysis {
namespace {

using volume::Cube;

std::vector<double> gaussianWeights(double sigma, int& radius)
{
    radius = sigma > 0 ? int(std::ceil(3.0 * sigma)) : 0;
    std::vector<double> w(2 * radius + 1);
    for (int d = -radius; d <= radius; ++d)
        w[d + radius] = sigma > 0 ? std::exp(-0.5 * d * d / (sigma * sigma)) : 1.0;
    return w;
}

void blur(cv::Mat& m, double sigma)
{
    if (sigma > 0) cv::GaussianBlur(m, m, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
}

/// Frames produced in order k = 0..D-1 by `produce` (CV_64F, any channel count), smoothed
/// over time with Gaussian weights renormalised at the cube's ends, handed to `consume` in
/// order. Holds 2R+1 frames. Double precision: the channels are squared gradients, which
/// overflow or underflow float for fields scaled far from [0, 1] (issue 10).
void temporalSweep(int D, double sigmaT, const std::function<cv::Mat(int)>& produce,
                   const std::function<void(int, const cv::Mat&)>& consume)
{
    int R = 0;
    const auto w = gaussianWeights(sigmaT, R);
    std::map<int, cv::Mat> window;
    int next = 0;
    for (int j = 0; j < D; ++j) {
        while (next < D && next <= j + R) window[next] = produce(next), ++next;
        while (!window.empty() && window.begin()->first < j - R) window.erase(window.begin());
        // One fused, parallel pass: acc = sum_k w_k m_k / sum_k w_k (fixed order: deterministic).
        std::vector<const double*> src;
        std::vector<double> wk;
        double wsum = 0;
        for (const auto& [k, m] : window) wsum += w[k - j + R];
        for (const auto& [k, m] : window) {
            src.push_back(m.ptr<double>());
            wk.push_back(w[k - j + R] / wsum);
        }
        const cv::Mat& first = window.begin()->second;
        cv::Mat acc(first.size(), first.type());
        const std::size_t n = first.total() * first.channels();
        double* dst = acc.ptr<double>();
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 14), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                double s = 0;
                for (std::size_t q = 0; q < src.size(); ++q) s += wk[q] * src[q][i];
                dst[i] = s;
            }
        });
        consume(j, acc);
    }
}

/// Frame k of the colour field, linear RGB pre-smoothed in x and y, as CV_32FC3.
class SmoothedFrames {
public:
    SmoothedFrames(const Cube& c, const FieldOptions& o)
        : mCube(c), mField(o.field.empty() ? c.defaultField() : o.field), mSigma(o.derivativeSigma)
    {
        if (c.fieldType(mField) != volume::FieldType::Vec3)
            throw ValueError(c.info.source + ": field '" + mField + "' is not a colour (vec3) field");
    }
    /// The largest |component| of the field (its recorded range), 1 for an all-zero field.
    double peakMagnitude() const
    {
        for (const auto& f : mCube.fields())
            if (f.name == mField && f.rangeKnown) {
                const double m = std::max(std::abs(f.min), std::abs(f.max));
                if (m > 0 && std::isfinite(m)) return m;
            }
        return 1.0;
    }
    const cv::Mat& get(int k)
    {
        auto it = mCache.find(k);
        if (it != mCache.end()) return it->second;
        const int W = mCube.info.width, H = mCube.info.height;
        const int slab = k & ~7; // frames that share leaves are read together
        if (slab != mSlabStart) {
            volume::readFrames(mCube, mField, slab, 8, mSlab);
            mSlabStart = slab;
        }
        cv::Mat m = cv::Mat(H, W, CV_32FC3, mSlab.data() + std::size_t(k - slab) * W * H * 3).clone();
        blur(m, mSigma);
        // Frames are asked for in increasing order; keep the last three. (Callers hold
        // cv::Mat copies, which share the pixels, so an evicted frame stays valid for them.)
        while (mCache.size() >= 3) mCache.erase(mCache.begin());
        return mCache.emplace(k, std::move(m)).first->second;
    }

private:
    const Cube& mCube;
    std::string mField;
    double mSigma;
    std::map<int, cv::Mat> mCache;
    std::vector<float> mSlab;
    int mSlabStart = -1;
};

void checkCube(const Cube& c)
{
    if (c.info.width < 1 || c.info.height < 1 || c.info.depth < 1)
        throw ValueError(c.info.source + ": cube is empty");
}

} // namespace

namespace {

/// One sweep for both fields: per frame the channels [|grad|, Jxx, Jxy, Jyy] are formed from
/// the same smoothed frames and gradients, blurred in space together and in time together.
void computeFields(Cube& cube, bool importance, bool orientation, const FieldOptions& o,
                   const ProgressFn& progress)
{
    checkCube(cube);
    const int D = cube.info.depth, W = cube.info.width, H = cube.info.height;
    SmoothedFrames frames(cube, o);
    // The structure tensor counts as flat below 1e-10 of the field's peak magnitude squared
    // (for video in [0, 1]: 1e-10, as before), so that coherence, which is scale-free, does
    // not depend on the units of the field (issue 10).
    const double peak = frames.peakMagnitude();
    const double flatTrace = 1e-10 * peak * peak;
    std::unique_ptr<volume::FieldWriter> impOut, angleOut, cohOut;
    if (importance) impOut = std::make_unique<volume::FieldWriter>(cube.info, 1, kImportanceField);
    if (orientation) {
        angleOut = std::make_unique<volume::FieldWriter>(cube.info, 1, kOrientationField);
        cohOut = std::make_unique<volume::FieldWriter>(cube.info, 1, kCoherenceField);
    }
    auto produce = [&](int k) {
        const int a = std::max(0, k - 1), b = std::min(D - 1, k + 1);
        const cv::Mat sa = frames.get(a), s = frames.get(k), sb = frames.get(b);
        const double dt = b > a ? 1.0 / double(b - a) : 0.0;
        // One fused pass per frame: central differences (one-sided at the faces, 0 across a
        // single sample) of the three channels, then [|grad|, Jxx, Jxy, Jyy].
        cv::Mat all(H, W, CV_64FC4);
        tbb::parallel_for(0, H, [&](int y) {
            const int yu = std::max(0, y - 1), yd = std::min(H - 1, y + 1);
            const double dy = yd > yu ? 1.0 / double(yd - yu) : 0.0;
            const float* row = s.ptr<float>(y);
            const float* up = s.ptr<float>(yu);
            const float* dn = s.ptr<float>(yd);
            const float* ra = sa.ptr<float>(y);
            const float* rb = sb.ptr<float>(y);
            cv::Vec4d* out = all.ptr<cv::Vec4d>(y);
            for (int x = 0; x < W; ++x) {
                const int il = std::max(0, x - 1), ir = std::min(W - 1, x + 1);
                const int xl = il * 3, xr = ir * 3, xc = x * 3;
                const double dx = ir > il ? 1.0 / double(ir - il) : 0.0;
                // In double: differences of floats near FLT_MAX and squares of 1e20 or 1e-30
                // stay finite and non-zero (float would give Inf or 0).
                double g2 = 0, jxx = 0, jxy = 0, jyy = 0;
                for (int c = 0; c < 3; ++c) {
                    const double gx = (double(row[xr + c]) - row[xl + c]) * dx;
                    const double gy = (double(dn[xc + c]) - up[xc + c]) * dy;
                    const double gt = (double(rb[xc + c]) - ra[xc + c]) * dt;
                    g2 += gx * gx + gy * gy + gt * gt;
                    jxx += gx * gx;
                    jxy += gx * gy;
                    jyy += gy * gy;
                }
                out[x] = cv::Vec4d(std::sqrt(g2), jxx, jxy, jyy);
            }
        });
        blur(all, o.spatialSigma);
        return all;
    };
    std::vector<float> imp(std::size_t(W) * H), angle(imp.size()), coh(imp.size());
    temporalSweep(D, o.temporalSigma, produce, [&](int t, const cv::Mat& all) {
        tbb::parallel_for(0, H, [&](int y) {
            const cv::Vec4d* row = all.ptr<cv::Vec4d>(y);
            for (int x = 0; x < W; ++x) {
                const std::size_t i = std::size_t(y) * W + x;
                // Rounding must not make importance negative; a gradient beyond float (only
                // for fields near FLT_MAX) is held at FLT_MAX rather than written as Inf.
                imp[i] = float(std::clamp(row[x][0], 0.0, double(std::numeric_limits<float>::max())));
                const double a = row[x][1], b = row[x][2], c = row[x][3];
                const double trace = a + c;
                if (!(trace > flatTrace)) {
                    angle[i] = 0;
                    coh[i] = 0;
                    continue;
                }
                const double diff = std::sqrt((a - c) * (a - c) + 4 * b * b);
                // Dominant gradient direction, then the edge (stroke) direction across it.
                double theta = 0.5 * std::atan2(2 * b, a - c) + M_PI / 2;
                if (theta > M_PI / 2) theta -= M_PI;
                angle[i] = float(theta);
                coh[i] = float(std::clamp(diff / trace, 0.0, 1.0));
            }
        });
        if (impOut) impOut->add(imp.data());
        if (angleOut) {
            angleOut->add(angle.data());
            cohOut->add(coh.data());
        }
        reportProgress(progress, t + 1, D);
    });
    if (impOut) impOut->finishInto(cube);
    if (angleOut) {
        angleOut->finishInto(cube);
        cohOut->finishInto(cube);
    }
}

} // namespace

void computeImportance(Cube& cube, const FieldOptions& o, const ProgressFn& progress)
{
    computeFields(cube, true, false, o, progress);
}

void computeOrientation(Cube& cube, const FieldOptions& o, const ProgressFn& progress)
{
    computeFields(cube, false, true, o, progress);
}

void computeImportanceAndOrientation(Cube& cube, const FieldOptions& o, const ProgressFn& progress)
{
    computeFields(cube, true, true, o, progress);
}

} // namespace cubist::analysis
