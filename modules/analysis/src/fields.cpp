#include <cubist/analysis/fields.h>
#include <cubist/core/error.h>
#include <cubist/volume/frames.h>

#include <cmath>
#include <functional>
#include <map>
#include <opencv2/imgproc.hpp>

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

/// Frames produced in order k = 0..D-1 by `produce`, smoothed over time with Gaussian weights
/// renormalised at the cube's ends, handed to `consume` in order. Holds 2R+1 frames.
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
        cv::Mat acc = cv::Mat::zeros(window.begin()->second.size(), window.begin()->second.type());
        double wsum = 0;
        for (const auto& [k, m] : window) {
            const double wk = w[k - j + R];
            cv::scaleAdd(m, wk, acc, acc);
            wsum += wk;
        }
        acc *= 1.0 / wsum;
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
    const cv::Mat& get(int k)
    {
        auto it = mCache.find(k);
        if (it != mCache.end()) return it->second;
        std::vector<float> buf;
        volume::readFrame(mCube, mField, k, buf);
        cv::Mat m = cv::Mat(mCube.info.height, mCube.info.width, CV_32FC3, buf.data()).clone();
        blur(m, mSigma);
        // Frames are asked for in increasing order; keep the last three.
        while (mCache.size() >= 3) mCache.erase(mCache.begin());
        return mCache.emplace(k, std::move(m)).first->second;
    }

private:
    const Cube& mCube;
    std::string mField;
    double mSigma;
    std::map<int, cv::Mat> mCache;
};

void spatialGradients(const cv::Mat& s, cv::Mat& gx, cv::Mat& gy)
{
    // Central differences (1/2)[-1 0 1] with replicated borders.
    cv::Sobel(s, gx, CV_32F, 1, 0, 1, 0.5, 0, cv::BORDER_REPLICATE);
    cv::Sobel(s, gy, CV_32F, 0, 1, 1, 0.5, 0, cv::BORDER_REPLICATE);
}

void checkCube(const Cube& c)
{
    if (c.info.width < 1 || c.info.height < 1 || c.info.depth < 1)
        throw ValueError(c.info.source + ": cube is empty");
}

} // namespace

void computeImportance(Cube& cube, const FieldOptions& o, const ProgressFn& progress)
{
    checkCube(cube);
    const int D = cube.info.depth;
    SmoothedFrames frames(cube, o);
    volume::FieldWriter out(cube.info, 1, kImportanceField);
    auto produce = [&](int k) {
        cv::Mat gx, gy, gt;
        const cv::Mat s = frames.get(k);
        spatialGradients(s, gx, gy);
        if (D == 1) {
            gt = cv::Mat::zeros(s.size(), s.type());
        } else {
            const int a = std::max(0, k - 1), b = std::min(D - 1, k + 1);
            const cv::Mat sa = frames.get(a).clone(), sb = frames.get(b);
            cv::subtract(sb, sa, gt);
            gt *= 1.0 / (b - a);
        }
        cv::Mat sq = gx.mul(gx) + gy.mul(gy) + gt.mul(gt);
        cv::Mat m;
        cv::transform(sq, m, cv::Matx13f(1, 1, 1)); // sum over channels
        cv::sqrt(m, m);
        blur(m, o.spatialSigma);
        return m;
    };
    temporalSweep(D, o.temporalSigma, produce, [&](int j, const cv::Mat& m) {
        cv::Mat c = cv::max(m, 0.0f); // rounding must not make importance negative
        out.add(c.ptr<float>());
        reportProgress(progress, j + 1, D);
    });
    out.finishInto(cube);
}

void computeOrientation(Cube& cube, const FieldOptions& o, const ProgressFn& progress)
{
    checkCube(cube);
    const int D = cube.info.depth;
    SmoothedFrames frames(cube, o);
    volume::FieldWriter angleOut(cube.info, 1, kOrientationField);
    volume::FieldWriter coherenceOut(cube.info, 1, kCoherenceField);
    auto produce = [&](int k) {
        cv::Mat gx, gy;
        spatialGradients(frames.get(k), gx, gy);
        // Tensor components summed over colour channels: Jxx, Jxy, Jyy as one CV_32FC3.
        cv::Mat jxx, jxy, jyy;
        cv::transform(gx.mul(gx), jxx, cv::Matx13f(1, 1, 1));
        cv::transform(gx.mul(gy), jxy, cv::Matx13f(1, 1, 1));
        cv::transform(gy.mul(gy), jyy, cv::Matx13f(1, 1, 1));
        cv::Mat j;
        cv::merge(std::vector<cv::Mat>{jxx, jxy, jyy}, j);
        blur(j, o.spatialSigma);
        return j;
    };
    const int W = cube.info.width, H = cube.info.height;
    std::vector<float> angle(std::size_t(W) * H), coh(std::size_t(W) * H);
    temporalSweep(D, o.temporalSigma, produce, [&](int t, const cv::Mat& j) {
        for (int y = 0; y < H; ++y) {
            const cv::Vec3f* row = j.ptr<cv::Vec3f>(y);
            for (int x = 0; x < W; ++x) {
                const double a = row[x][0], b = row[x][1], c = row[x][2];
                const double trace = a + c;
                const std::size_t i = std::size_t(y) * W + x;
                if (!(trace > 1e-10)) {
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
        }
        angleOut.add(angle.data());
        coherenceOut.add(coh.data());
        reportProgress(progress, t + 1, D);
    });
    angleOut.finishInto(cube);
    coherenceOut.finishInto(cube);
}

} // namespace cubist::analysis
