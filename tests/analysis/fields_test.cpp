#include <cubist/analysis/fields.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/vdb.h>

#include "color_fixtures.h"
#include "detail/field_kernels.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <gtest/gtest.h>
#include <random>

using namespace cubist;
using namespace cubist::analysis;

namespace {
std::vector<float> frame(const volume::Cube& c, const std::string& f, int t)
{
    std::vector<float> v;
    volume::readFrame(c, f, t, v);
    return v;
}
double angleErrorDeg(double a, double b) // orientations are defined modulo 180 degrees
{
    double d = std::fmod(std::fabs(a - b), M_PI);
    return std::min(d, M_PI - d) * 180 / M_PI;
}
} // namespace

TEST(Importance, ConstantVideoIsExactlyZero)
{
    auto c = test::greyVideo(32, 24, 9, [](double, double, double) { return 0.42; });
    computeImportance(c);
    for (int t = 0; t < 9; ++t)
        for (float v : frame(c, kImportanceField, t)) ASSERT_EQ(v, 0.0f);
}

TEST(Importance, MovingEdgeConcentratesOnTheEdge)
{
    // A vertical edge at x = 20 + 2t: dark left, bright right.
    const int W = 64, H = 16, D = 12;
    auto edge = [](double x, double, double t) { return x >= 20 + 2 * t ? 0.9 : 0.1; };
    auto c = test::greyVideo(W, H, D, edge);
    FieldOptions o;
    computeImportance(c, o);
    double near = 0, total = 0;
    for (int t = 2; t < D - 2; ++t) {
        const auto f = frame(c, kImportanceField, t);
        const double e = 20 + 2 * t - 0.5;
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const double v = f[std::size_t(y) * W + x];
                ASSERT_GE(v, 0.0);
                total += v;
                // within 3 sigma of all the smoothing, plus the edge's motion over sigma_t
                if (std::fabs(x - e) <= 3 * (o.derivativeSigma + o.spatialSigma) + 2 * 3 * o.temporalSigma) near += v;
            }
    }
    EXPECT_GT(total, 0);
    EXPECT_GT(near / total, 0.99);
    // Far from the edge it is (numerically) zero.
    const auto f = frame(c, kImportanceField, 6);
    EXPECT_LT(f[8 * W + 60], 1e-6);
}

TEST(Orientation, RotatedGratingRecoversItsAngleWithinTwoDegrees)
{
    const int W = 96, H = 96;
    for (double deg : {0.0, 17.0, 45.0, 71.0, 90.0, 133.0, 165.0}) {
        const double a = deg * M_PI / 180;
        // Stripes whose gradient points along a; the stroke runs along the stripes, a + 90.
        auto c = test::greyVideo(W, H, 3, [&](double x, double y, double) {
            return 0.5 + 0.4 * std::sin(2 * M_PI * (x * std::cos(a) + y * std::sin(a)) / 9.0);
        });
        computeOrientation(c);
        const auto ang = frame(c, kOrientationField, 1);
        const auto coh = frame(c, kCoherenceField, 1);
        double worst = 0;
        for (int y = 16; y < H - 16; y += 3)
            for (int x = 16; x < W - 16; x += 3) {
                const std::size_t i = std::size_t(y) * W + x;
                worst = std::max(worst, angleErrorDeg(ang[i], a + M_PI / 2));
                EXPECT_GT(coh[i], 0.9f);
                ASSERT_GE(ang[i], -M_PI / 2 - 1e-6);
                ASSERT_LE(ang[i], M_PI / 2 + 1e-6);
            }
        EXPECT_LT(worst, 2.0) << deg << " degrees";
    }
}

TEST(Orientation, FlatImageSaysUndefinedNotNaN)
{
    auto c = test::greyVideo(20, 10, 2, [](double, double, double) { return 0.3; });
    computeOrientation(c);
    for (float v : frame(c, kCoherenceField, 0)) ASSERT_EQ(v, 0.0f);
    for (float v : frame(c, kOrientationField, 1)) ASSERT_EQ(v, 0.0f);
}

TEST(Fields, DegenerateCubesGiveFiniteResults)
{
    struct Dims { int w, h, d; };
    for (Dims s : {Dims{1, 1, 1}, Dims{17, 1, 5}, Dims{1, 13, 5}, Dims{9, 7, 1}}) {
        auto c = test::greyVideo(s.w, s.h, s.d, [](double x, double y, double t) { return 0.1 * x + 0.05 * y + 0.02 * t; });
        ASSERT_NO_THROW(computeImportance(c)) << s.w << "x" << s.h << "x" << s.d;
        ASSERT_NO_THROW(computeOrientation(c)) << s.w << "x" << s.h << "x" << s.d;
        for (int t = 0; t < s.d; ++t)
            for (const char* f : {kImportanceField, kOrientationField, kCoherenceField})
                for (float v : frame(c, f, t)) ASSERT_TRUE(std::isfinite(v)) << f;
        if (s.w * s.h * s.d > 1) { // the ramp varies wherever there is a neighbour
            for (float v : frame(c, kImportanceField, 0)) EXPECT_GT(v, 0.0f);
        }
    }
}

TEST(Fields, OrientationNeedsAColourFieldImportanceTakesAFloatOne)
{
    // Importance is defined for any float field too (issue 14: scalarImportance's frames);
    // orientation needs colour, and a field the cube lacks is refused.
    auto c = test::greyVideo(8, 8, 2, [](double, double, double) { return 1; });
    computeImportance(c);
    FieldOptions o;
    o.field = kImportanceField;
    EXPECT_THROW(computeOrientation(c, o), ValueError);
    EXPECT_THROW(computeImportanceAndOrientation(c, o), ValueError);
    computeImportance(c, o); // the importance of the (constant 0) importance: 0
    for (float v : frame(c, kImportanceField, 1)) EXPECT_EQ(v, 0.0f);
    o.field = "nothing";
    EXPECT_THROW(computeImportance(c, o), ValueError);
}

TEST(Fields, ConstantBlocksAreTilesAsFieldWriterPrunedThem)
{
    // A ramp in x, the same in every row and frame: the gradient is along x alone, so every
    // voxel's coherence is the same 1 and its orientation the same angle: each 8x8x8 block is
    // one value, stored as a tile (pruned), not as a leaf; the importance varies near the faces
    // and keeps leaves there, none of them constant. (Fails where the writer skips the prune.)
    auto c = test::greyVideo(24, 16, 16, [](double x, double, double) { return 0.02 * x; });
    computeImportanceAndOrientation(c);
    for (const char* name : {kOrientationField, kCoherenceField}) {
        auto g = openvdb::gridPtrCast<openvdb::FloatGrid>(volume::findGrid(c, name));
        ASSERT_TRUE(g) << name;
        EXPECT_EQ(g->tree().leafCount(), 0u) << name;
        EXPECT_EQ(g->tree().activeVoxelCount(), openvdb::Index64(24 * 16 * 16)) << name;
        const float first = g->tree().getValue(openvdb::Coord(0, 0, 0));
        EXPECT_NE(first, 0.0f) << name;
        for (int t = 0; t < 16; ++t)
            for (float v : frame(c, name, t)) ASSERT_EQ(v, first) << name;
    }
    auto imp = openvdb::gridPtrCast<openvdb::FloatGrid>(volume::findGrid(c, kImportanceField));
    for (auto leaf = imp->tree().cbeginLeaf(); leaf; ++leaf) {
        float v;
        bool on;
        EXPECT_FALSE(leaf->isConstant(v, on)) << "a constant leaf left unpruned at " << leaf->origin();
    }
}

namespace {
/// Every leaf (origin, values, mask), tile and the range of grid `name`, as bytes to compare.
std::vector<unsigned char> gridBytes(const volume::Cube& c, const char* name)
{
    std::vector<unsigned char> out;
    auto put = [&out](const void* p, std::size_t n) {
        const auto* b = static_cast<const unsigned char*>(p);
        out.insert(out.end(), b, b + n);
    };
    auto g = openvdb::gridPtrCast<openvdb::FloatGrid>(volume::findGrid(c, name));
    for (auto leaf = g->tree().cbeginLeaf(); leaf; ++leaf) {
        const openvdb::Coord o = leaf->origin();
        put(&o, sizeof o);
        put(leaf->buffer().data(), sizeof(float) * leaf->SIZE);
        for (openvdb::Index i = 0; i < 8; ++i) {
            const std::uint64_t w = leaf->getValueMask().template getWord<std::uint64_t>(i);
            put(&w, sizeof w);
        }
    }
    for (auto it = g->tree().cbeginValueOn(); it; ++it)
        if (it.isTileValue()) {
            const float v = *it;
            const openvdb::CoordBBox b = it.getBoundingBox();
            put(&v, sizeof v);
            put(&b, sizeof b);
        }
    for (const char* k : {"value_min", "value_max"}) {
        const double v = g->metaValue<double>(k);
        put(&v, sizeof v);
    }
    return out;
}
} // namespace

TEST(Fields, LeavesFromAStockGiveTheSameGrids)
{
    // The stock's leaves hold another video's values and masks (a textured one, every voxel
    // active); the second video is smaller and odd-sized (edge blocks filled voxel by voxel) and
    // half flat (blocks with no active voxel): every bit taken from the stock is written again.
    auto first = test::colourVideo(40, 32, 24, [](int x, int y, int t) -> std::array<double, 3> {
        return {0.5 + 0.4 * std::sin(0.7 * x + 0.3 * t), 0.5 + 0.4 * std::cos(0.5 * y - 0.2 * t), 0.3 + 0.01 * x};
    });
    computeImportanceAndOrientation(first);
    FieldLeafStock stock;
    stock.recycle(std::move(first));
    const std::size_t held = stock.size();
    ASSERT_GT(held, 30u);
    auto video = [](int x, int y, int t) { return x + 2 * t < 20 ? 0.2 : 0.2 + 0.03 * ((x * 7 + y * 3 + t) % 11); };
    auto fresh = test::greyVideo(37, 23, 17, video);
    auto again = test::greyVideo(37, 23, 17, video);
    computeImportanceAndOrientation(fresh);
    computeImportanceAndOrientation(again, {}, {}, &stock);
    EXPECT_LT(stock.size(), held); // leaves were taken
    for (const char* name : {kImportanceField, kOrientationField, kCoherenceField})
        EXPECT_TRUE(gridBytes(fresh, name) == gridBytes(again, name)) << name;
    // A grid that another cube still holds is not taken.
    auto shared = test::greyVideo(16, 16, 8, video);
    computeImportance(shared);
    volume::Cube copy = shared; // shares the grid list
    FieldLeafStock other;
    other.recycle(std::move(copy));
    EXPECT_EQ(other.size(), 0u);
    EXPECT_GT(openvdb::gridPtrCast<openvdb::FloatGrid>(volume::findGrid(shared, kImportanceField))->tree().leafCount(),
              0u);
}

// --- The vectorised end of the sweep (detail::finishPixels) against its definition ----------

namespace {
bool sameBits(const std::vector<float>& a, const std::vector<float>& b)
{
    return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0);
}
} // namespace

TEST(FieldKernels, FastAtan2IsWithinItsBoundOfStdAtan2)
{
    // Magnitudes from 1e-300 to 1e300, every sign, ratios near 1 and near the 0.66 switch.
    std::mt19937_64 rng(2002);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    double worst = 0;
    for (int i = 0; i < 2000000; ++i) {
        double x = std::pow(10.0, -300 + 600 * u(rng)), y;
        switch (i % 4) {
        case 0: y = std::pow(10.0, -300 + 600 * u(rng)); break;
        case 1: y = x * std::pow(10.0, -8 + 16 * u(rng)); break;
        case 2: y = x * (1 + 1e-6 * (u(rng) - 0.5)); break;
        default: y = x * (0.66 + 1e-6 * (u(rng) - 0.5)); break;
        }
        if (i & 4) std::swap(x, y);
        if (i & 8) x = -x;
        if (i & 16) y = -y;
        worst = std::max(worst, std::fabs(detail::fastAtan2(y, x) - std::atan2(y, x)));
    }
    EXPECT_LT(worst, 1e-15); // measured 4.4e-16: a few units in the last place of pi
    EXPECT_LT(worst, detail::kFastAtan2Error / 1000);
}

TEST(FieldKernels, FinishPixelsIsBitIdenticalToTheDefinition)
{
    std::mt19937_64 rng(1030);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::vector<double> acc;
    auto push = [&](double g, double a, double b, double c) { acc.insert(acc.end(), {g, a, b, c}); };
    for (int i = 0; i < 200000; ++i) { // random tensors at scales from 1e-30 to 1e30
        const double s = std::pow(10.0, 30 * u(rng));
        const double a = s * std::fabs(u(rng)), c = s * std::fabs(u(rng));
        push(s * u(rng), a, std::sqrt(a * c) * u(rng), c);
    }
    // Angles at the midpoint between two floats, where the fast atan2 and std::atan2 round to
    // different floats (found by stepping Jxy one double at a time): the fast value must not
    // decide those. Then angles near the wrap at pi/2 and near 0.
    auto theta = [](double at) { return 0.5 * at + M_PI / 2 > M_PI / 2 ? 0.5 * at - M_PI / 2 : 0.5 * at + M_PI / 2; };
    int split = 0;
    for (int i = 0; i < 20000; ++i) {
        const float f = float(theta(M_PI * u(rng)));
        const double mid = 0.5 * (double(f) + double(std::nextafter(f, 2.0f)));
        const double back = mid < 0 ? 2 * (mid + M_PI / 2) : 2 * (mid - M_PI / 2); // atan2's value there
        const double a = 1 + std::cos(back), c = 1;
        double b = 0.5 * std::sin(back);
        for (int k = 0; k < 64; ++k, b = std::nextafter(b, 2.0))
            if (float(theta(detail::fastAtan2(2 * b, a - c))) != float(theta(std::atan2(2 * b, a - c)))) {
                push(1, a, b, c);
                ++split;
                break;
            }
        push(1, 1 - 1e-9 * (i + 1), (i % 2 ? 1e-300 : -1e-300) * (i % 7), 1); // y tiny or 0, x < 0
        push(1, 1 + 1e-9 * (i + 1), (i % 2 ? 1e-17 : -0.0), 1);              // y tiny or -0, x > 0
    }
    ASSERT_GT(split, 1000); // measured 7017: the fallback is exercised
    // Equal diagonals, flats, signed zeros, traces at the threshold, NaN and huge importance.
    push(0, 1, 0, 1);
    push(-0.0, 1, -0.0, 1);
    push(-1, 0.5, 0.25, 0.5);
    push(std::nan(""), 1, 0.5, 2);
    push(1e300, 1e-300, 0, 1e-300);
    push(3e38, 1e-10, 1e-11, 1e-10);
    push(5, 0, 0, 0);
    push(5, 1e-10, 1, 0);
    push(5, 0.5e-10, 1, 0.5e-10);
    push(5, std::nextafter(0.5e-10, 1.0), 1, 0.5e-10);
    push(5, 1e300, 1e300, 1e300);
    push(5, 1, -1, 1);
    for (const std::size_t n : {acc.size() / 4, acc.size() / 4 - 1, std::size_t(3), std::size_t(0)})
        for (int which = 0; which < 3; ++which) { // both, importance alone, orientation alone
            std::vector<float> imp(n, 7), ang(n, 7), coh(n, 7), imp2(n, 7), ang2(n, 7), coh2(n, 7);
            const bool wi = which != 2, wo = which != 1;
            detail::finishPixels(acc.data(), n, 1e-10, wi ? imp.data() : nullptr, wo ? ang.data() : nullptr,
                                 wo ? coh.data() : nullptr);
            detail::finishPixelsReference(acc.data(), n, 1e-10, wi ? imp2.data() : nullptr,
                                          wo ? ang2.data() : nullptr, wo ? coh2.data() : nullptr);
            EXPECT_TRUE(sameBits(imp, imp2)) << n << " pixels, outputs " << which;
            EXPECT_TRUE(sameBits(ang, ang2)) << n << " pixels, outputs " << which;
            EXPECT_TRUE(sameBits(coh, coh2)) << n << " pixels, outputs " << which;
        }
}

TEST(FieldKernels, FinishWindowIsTheTemporalSumThenTheDefinition)
{
    // Windows of 1 to 7 frames of [g, Jxx, Jxy, Jyy] rows at scales from 1e-30 to 1e30, weights
    // that do not sum exactly to 1, rows of 0 to 37 pixels at an offset: finishWindow must give
    // the bits of the sum formed 0 + w0 s0, then + wq sq in order (each product rounded), then
    // the definition.
    std::mt19937_64 rng(1031);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const std::size_t pixels = 41, off = 4 * 3;
    std::vector<std::vector<double>> frames(7, std::vector<double>(4 * pixels));
    for (auto& f : frames)
        for (std::size_t p = 0; p < pixels; ++p) {
            const double s = std::pow(10.0, 30 * u(rng));
            const double a = s * std::fabs(u(rng)), c = s * std::fabs(u(rng));
            const double v[4] = {s * std::fabs(u(rng)), a, std::sqrt(a * c) * u(rng), c};
            std::copy(v, v + 4, f.begin() + std::ptrdiff_t(4 * p));
        }
    frames[2][off + 4 * 5 + 1] = frames[2][off + 4 * 5 + 3] = 0; // a flat pixel in one frame
    for (std::size_t nsrc = 1; nsrc <= frames.size(); ++nsrc) {
        std::vector<const double*> src;
        std::vector<double> w;
        for (std::size_t q = 0; q < nsrc; ++q) {
            src.push_back(frames[(q * 3) % frames.size()].data());
            w.push_back(0.1 + 0.37 * std::fabs(u(rng)));
        }
        for (const std::size_t n : {std::size_t(37), std::size_t(36), std::size_t(5), std::size_t(1), std::size_t(0)}) {
            std::vector<double> sum(4 * n), scratch(4 * n + 4), scratch2(4 * n + 4);
            for (std::size_t i = 0; i < 4 * n; ++i) {
                volatile double s = 0.0 + w[0] * src[0][off + i]; // volatile: rounded as written
                for (std::size_t q = 1; q < nsrc; ++q) {
                    volatile double prod = w[q] * src[q][off + i];
                    s = s + prod;
                }
                sum[i] = s;
            }
            detail::temporalSum(scratch2.data(), src.data(), w.data(), nsrc, off, 4 * n);
            // (an empty row's data() may be null, which memcmp must not be given)
            EXPECT_TRUE(n == 0 || std::memcmp(scratch2.data(), sum.data(), sum.size() * sizeof(double)) == 0) << nsrc << " frames";
            std::vector<float> imp(n, 7), ang(n, 7), coh(n, 7), imp2(n, 7), ang2(n, 7), coh2(n, 7);
            detail::finishWindow(src.data(), w.data(), nsrc, off, n, 1e-10, imp.data(), ang.data(), coh.data(),
                                 scratch.data());
            detail::finishPixelsReference(sum.data(), n, 1e-10, imp2.data(), ang2.data(), coh2.data());
            EXPECT_TRUE(sameBits(imp, imp2)) << nsrc << " frames, " << n << " pixels";
            EXPECT_TRUE(sameBits(ang, ang2)) << nsrc << " frames, " << n << " pixels";
            EXPECT_TRUE(sameBits(coh, coh2)) << nsrc << " frames, " << n << " pixels";
            std::vector<float> imp3(n, 7);
            detail::finishWindow(src.data(), w.data(), nsrc, off, n, 1e-10, imp3.data(), nullptr, nullptr,
                                 scratch.data());
            EXPECT_TRUE(sameBits(imp3, imp2)) << nsrc << " frames, " << n << " pixels, importance alone";
        }
    }
}
