#include <cubist/analysis/flow.h>
#include <cubist/core/error.h>
#include <cubist/core/memory.h>
#include <cubist/core/srgb.h>
#include <cubist/core/text.h>
#include <cubist/volume/vdb.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <openvdb/tools/Prune.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace cubist::analysis {

FlowMethod parseFlowMethod(const std::string& s)
{
    if (s == "dis") return FlowMethod::Dis;
    if (s == "farneback") return FlowMethod::Farneback;
    throw ValueError("FlowOptions::method '" + s + "': expected dis or farneback");
}

const char* toString(FlowMethod m) { return m == FlowMethod::Dis ? "dis" : "farneback"; }

FlowConfidence parseFlowConfidence(const std::string& s)
{
    if (s == "none") return FlowConfidence::None;
    if (s == "change") return FlowConfidence::Change;
    if (s == "change+structure") return FlowConfidence::ChangeAndStructure;
    throw ValueError("FlowOptions::confidence '" + printable(s) + "': expected none, change or change+structure");
}

const char* toString(FlowConfidence c)
{
    switch (c) {
    case FlowConfidence::None: return "none";
    case FlowConfidence::Change: return "change";
    case FlowConfidence::ChangeAndStructure: return "change+structure";
    }
    return "?";
}

namespace {

/// Frames smaller than this in x or y are padded to it (edges repeated) before the flow is
/// computed, and the flow is cropped back: DIS needs a patch (8 pixels) and a pyramid level
/// of at least 12 pixels, Farneback a polynomial neighbourhood.
constexpr int kMinFlowSide = 16;
/// DIS keeps refinement state for ten pyramid levels (0..9).
constexpr int kDisMaxScale = 9;
/// The change confidence's box: the static background is the frame difference
/// box-filtered over 15x15.
constexpr int kChangeBox = 15;
/// The noise estimate's windows and the fraction of them (the flattest) it reads.
constexpr int kNoiseWindow = 16;
constexpr double kNoiseQuantile = 0.1;
/// Structure: the 15x15 mean of |grad|^2 (central differences, levels^2) against sigma^2:
/// 0 below 2 sigma^2, 1 above 4 (white noise alone gives sigma^2).
constexpr double kStructureLow = 2, kStructureHigh = 4;
/// Frames read and flows stored together: one leaf (8 voxels) deep.
constexpr int kSlab = 8;

/// Linear values at which the nearest 8-bit sRGB code steps from c to c + 1, and for each of
/// 16384 equal buckets of [0, 1) the code at its lower end: the codes step at least 3e-4
/// apart, so the bucket gives the code within one step (as encodeSrgb does, but exact for
/// values within float rounding of a midpoint) without a pow or a binary search per pixel.
struct SrgbEncoder {
    static constexpr int kBuckets = 16384;
    std::array<float, 255> steps{};
    std::array<std::uint8_t, kBuckets> start{};
    SrgbEncoder()
    {
        for (int c = 0; c < 255; ++c) steps[c] = float(srgbToLinear((c + 0.5) / 255.0));
        for (int i = 0; i < kBuckets; ++i)
            start[i] = std::uint8_t(std::upper_bound(steps.begin(), steps.end(), float(i) / kBuckets) - steps.begin());
    }
    /// The number of steps at or below v: the nearest code (NaN and v >= 1 give 255).
    std::uint8_t operator()(float v) const
    {
        if (!(v < 1.0f)) return 255;
        int c = start[v > 0.0f ? std::size_t(v * kBuckets) : 0];
        while (c < 255 && steps[c] <= v) ++c;
        return std::uint8_t(c);
    }
};
const SrgbEncoder& srgbEncoder()
{
    static const SrgbEncoder e;
    return e;
}

/// The coarsest pyramid level OpenCV's DIS builds for a w x h frame (its own formula, the
/// min term with its integer division), or -1 where it would build none.
int disCoarsestScale(int w, int h, int patch)
{
    const int lo = std::min(w, h) / patch, hi = std::max(w, h);
    if (lo < 1) return -1;
    const int a = int(std::log(hi / (4.0 * patch)) / std::log(2.0) + 0.5);
    const int b = int(std::log(double(lo)) / std::log(2.0));
    return std::min(a, b);
}

/// Reads frames of a colour (Vec3) or scalar field as 8-bit sRGB-encoded luma, straight from
/// the grid's leaves (no dense float frame), into PW x PH images whose pixels beyond W x H
/// repeat the last column and row.
class GreyReader {
public:
    GreyReader(const volume::Cube& cube, const std::string& field, int PW, int PH)
        : mW(cube.info.width), mH(cube.info.height), mD(cube.info.depth), mPW(PW), mPH(PH)
    {
        const auto g = volume::findGrid(cube, field);
        mVec = openvdb::gridConstPtrCast<openvdb::Vec3fGrid>(g);
        mFloat = openvdb::gridConstPtrCast<openvdb::FloatGrid>(g);
        if (!mVec && !mFloat)
            throw ValueError(printable(cube.info.source) + ": field '" + printable(field) + "' is " + g->valueType() +
                             "; expected a float or vec3 field");
    }

    /// Frames t0 .. t0 + n - 1 (t0 a multiple of 8, n <= 8) into out[0 .. n-1].
    void read(int t0, int n, cv::Mat* out) const
    {
        for (int i = 0; i < n; ++i) out[i].create(mPH, mPW, CV_8UC1);
        if (mVec) readTyped(*mVec, t0, n, out);
        else readTyped(*mFloat, t0, n, out);
        if (mPW == mW && mPH == mH) return;
        for (int i = 0; i < n; ++i) {
            cv::Mat& g = out[i];
            for (int y = 0; y < mH; ++y) {
                std::uint8_t* row = g.ptr<std::uint8_t>(y);
                std::fill(row + mW, row + mPW, row[mW - 1]);
            }
            for (int y = mH; y < mPH; ++y) g.row(mH - 1).copyTo(g.row(y));
        }
    }

private:
    int mW, mH, mD, mPW, mPH;
    openvdb::Vec3fGrid::ConstPtr mVec;
    openvdb::FloatGrid::ConstPtr mFloat;

    static float luma(const openvdb::Vec3f& p) { return 0.2126f * p[0] + 0.7152f * p[1] + 0.0722f * p[2]; }
    static float luma(float v) { return v; }

    template <typename GridT>
    void readTyped(const GridT& grid, int t0, int n, cv::Mat* out) const
    {
        using LeafT = typename GridT::TreeType::LeafNodeType;
        const auto& enc = srgbEncoder();
        const int bx = (mW + 7) / 8, by = (mH + 7) / 8;
        tbb::parallel_for(tbb::blocked_range<int>(0, bx * by, 8), [&](const tbb::blocked_range<int>& r) {
            auto acc = grid.getConstAccessor();
            for (int b = r.begin(); b != r.end(); ++b) {
                const int x0 = (b % bx) * 8, y0 = (b / bx) * 8;
                const int xe = std::min(x0 + 8, mW), ye = std::min(y0 + 8, mH);
                const LeafT* leaf = acc.probeConstLeaf(openvdb::Coord(x0, y0, t0));
                // A leaf holds its voxels (z fastest: offset x * 64 + y * 8 + z); elsewhere a
                // tile or the background does.
                if (const auto* data = leaf ? leaf->buffer().data() : nullptr) {
                    for (int y = y0; y < ye; ++y) {
                        std::uint8_t* rows[kSlab];
                        for (int z = 0; z < n; ++z) rows[z] = out[z].ptr<std::uint8_t>(y);
                        for (int x = x0; x < xe; ++x) {
                            const auto* v = data + (((x - x0) << 6) | ((y - y0) << 3)); // 8 voxels in z
                            for (int z = 0; z < n; ++z) rows[z][x] = enc(luma(v[z]));
                        }
                    }
                } else {
                    for (int z = 0; z < n; ++z)
                        for (int y = y0; y < ye; ++y) {
                            std::uint8_t* row = out[z].ptr<std::uint8_t>(y);
                            for (int x = x0; x < xe; ++x) row[x] = enc(luma(acc.getValue(openvdb::Coord(x, y, t0 + z))));
                        }
                }
            }
        });
    }
};

/// Immerkaer's noise estimate of the W x H part of an 8-bit frame: sqrt(pi/2) / 6 times the
/// mean |Laplacian-difference| (1 -2 1 / -2 4 -2 / 1 -2 1) over each 16x16 window's interior
/// pixels, at the window that kNoiseQuantile of the windows are flatter than; at least
/// kMinNoiseLevel.
double noiseLevel(const cv::Mat& g, int W, int H)
{
    if (W < 3 || H < 3) return kMinNoiseLevel;
    const int nx = (W + kNoiseWindow - 1) / kNoiseWindow, ny = (H + kNoiseWindow - 1) / kNoiseWindow;
    std::vector<double> level(std::size_t(nx) * ny, -1.0);
    tbb::parallel_for(0, ny, [&](int wy) {
        const int y0 = std::max(1, wy * kNoiseWindow), y1 = std::min(H - 1, (wy + 1) * kNoiseWindow);
        for (int wx = 0; wx < nx; ++wx) {
            const int x0 = std::max(1, wx * kNoiseWindow), x1 = std::min(W - 1, (wx + 1) * kNoiseWindow);
            if (x0 >= x1 || y0 >= y1) continue;
            long sum = 0;
            for (int y = y0; y < y1; ++y) {
                const std::uint8_t *u = g.ptr<std::uint8_t>(y - 1), *m = g.ptr<std::uint8_t>(y),
                                   *d = g.ptr<std::uint8_t>(y + 1);
                for (int x = x0; x < x1; ++x) {
                    const int v = int(u[x - 1]) - 2 * u[x] + u[x + 1] - 2 * (int(m[x - 1]) - 2 * m[x] + m[x + 1]) +
                                  int(d[x - 1]) - 2 * d[x] + d[x + 1];
                    sum += v < 0 ? -v : v;
                }
            }
            level[std::size_t(wy) * nx + wx] = double(sum) / (double(x1 - x0) * (y1 - y0));
        }
    });
    level.erase(std::remove(level.begin(), level.end(), -1.0), level.end());
    if (level.empty()) return kMinNoiseLevel;
    const auto q = level.begin() + std::ptrdiff_t(kNoiseQuantile * double(level.size()));
    std::nth_element(level.begin(), q, level.end());
    return std::max(kMinNoiseLevel, *q * std::sqrt(M_PI / 2) / 6);
}

/// The confidence of the flow from a to b (8-bit, PW x PH) at the W x H pixels, for noise
/// sigma: one float per pixel into conf (row-major W x H).
void confidenceMap(const cv::Mat& a, const cv::Mat& b, int W, int H, double sigma, const FlowOptions& o,
                   cv::Mat& diff, cv::Mat& sum, float* conf)
{
    if (o.confidence == FlowConfidence::None) {
        std::fill(conf, conf + std::size_t(W) * H, 1.0f);
        return;
    }
    // The 15x15 sum of |b - a| over the window's pixels inside the W x H frame (at most
    // 225 * 255: exact in 16 bits), compared as a mean over those pixels: at the frame's edges
    // the window is clipped, as in the static-background measure (replicating the edge
    // would weigh one pixel's noise up to 64 times).
    cv::absdiff(a(cv::Rect(0, 0, W, H)), b(cv::Rect(0, 0, W, H)), diff);
    cv::boxFilter(diff, sum, CV_16U, cv::Size(kChangeBox, kChangeBox), cv::Point(-1, -1), false, cv::BORDER_CONSTANT);
    const int half = kChangeBox / 2;
    auto inside = [half](int i, int n) { return std::min(i + half, n - 1) - std::max(i - half, 0) + 1; };
    const float lo = float(o.changeLow * sigma), span = float((o.changeHigh - o.changeLow) * sigma);
    tbb::parallel_for(0, H, [&](int y) {
        const std::uint16_t* s = sum.ptr<std::uint16_t>(y);
        float* c = conf + std::size_t(y) * W;
        const int ny = inside(y, H);
        for (int x = 0; x < W; ++x) {
            const float v = float(s[x]) / float(ny * inside(x, W)) - lo;
            c[x] = v <= 0 ? 0.0f : (v >= span ? 1.0f : v / span);
        }
    });
    if (o.confidence != FlowConfidence::ChangeAndStructure) return;
    // The structure tensor's trace: 15x15 mean of (I_x^2 + I_y^2) of frame a, central
    // differences (one-sided at the edges), in levels^2.
    cv::Mat energy(a.rows, a.cols, CV_32F);
    tbb::parallel_for(0, a.rows, [&](int y) {
        const std::uint8_t *m = a.ptr<std::uint8_t>(y), *u = a.ptr<std::uint8_t>(std::max(0, y - 1)),
                           *d = a.ptr<std::uint8_t>(std::min(a.rows - 1, y + 1));
        const float sy = y == 0 || y == a.rows - 1 ? 1.0f : 0.5f;
        float* e = energy.ptr<float>(y);
        for (int x = 0; x < a.cols; ++x) {
            const int xl = std::max(0, x - 1), xr = std::min(a.cols - 1, x + 1);
            const float gx = (float(m[xr]) - m[xl]) * (xr - xl == 2 ? 0.5f : 1.0f);
            const float gy = (float(d[x]) - u[x]) * (a.rows < 2 ? 0.0f : sy);
            e[x] = gx * gx + gy * gy;
        }
    });
    cv::boxFilter(energy, energy, CV_32F, cv::Size(kChangeBox, kChangeBox), cv::Point(-1, -1), true, cv::BORDER_REPLICATE);
    const float s2 = float(sigma * sigma), slo = float(kStructureLow) * s2, sspan = float(kStructureHigh - kStructureLow) * s2;
    tbb::parallel_for(0, H, [&](int y) {
        const float* e = energy.ptr<float>(y);
        float* c = conf + std::size_t(y) * W;
        for (int x = 0; x < W; ++x) {
            const float v = e[x] - slo;
            c[x] *= v <= 0 ? 0.0f : (v >= sspan ? 1.0f : v / sspan);
        }
    });
}

/// Stores flows frame by frame as a Vec3 grid (dx, dy, 1), as FieldWriter would after
/// pruning, but without building a leaf where a whole 8x8x8 block holds one value: a block
/// gets its leaf only when a frame differs from the block's first value (earlier frames are
/// then filled in), and a block that never does becomes a tile, so that the static background,
/// once its confidence is 0, is never allocated voxel by voxel. Frames are written straight
/// into the leaves (no slab of dense flows). Voxels inside the cube are active;
/// value_min/value_max cover every component of every voxel.
class FlowGridWriter {
public:
    using LeafT = openvdb::Vec3fTree::LeafNodeType;

    FlowGridWriter(int W, int H, int D)
        : mW(W), mH(H), mD(D), mBx((W + 7) / 8), mBy((H + 7) / 8), mBlocks(std::size_t(mBx) * mBy),
          mGrid(openvdb::Vec3fGrid::create(openvdb::Vec3f(0.0f)))
    {
        mGrid->setName(kFlowField);
    }

    /// Frame t (t = 0, 1, ... in order): a CV_32FC2 flow of at least W x H.
    void add(int t, const cv::Mat& flow)
    {
        const int z = t % kSlab, t0 = t - z, n = std::min(kSlab, mD - t0);
        tbb::parallel_for(tbb::blocked_range<int>(0, mBx * mBy, 8), [&](const tbb::blocked_range<int>& r) {
            for (int b = r.begin(); b != r.end(); ++b) {
                const int x0 = (b % mBx) * 8, y0 = (b / mBx) * 8;
                const int xe = std::min(x0 + 8, mW), ye = std::min(y0 + 8, mH);
                Block& blk = mBlocks[b];
                if (z == 0) {
                    blk = Block{};
                    blk.first = flow.at<cv::Vec2f>(y0, x0);
                    blk.lo = std::min({blk.first[0], blk.first[1], 1.0f});
                    blk.hi = std::max({blk.first[0], blk.first[1], 1.0f});
                }
                if (!blk.leaf) {
                    bool same = true;
                    for (int y = y0; y < ye && same; ++y) {
                        const cv::Vec2f* row = flow.ptr<cv::Vec2f>(y);
                        for (int x = x0; x < xe; ++x)
                            if (row[x][0] != blk.first[0] || row[x][1] != blk.first[1]) {
                                same = false;
                                break;
                            }
                    }
                    if (same) continue;
                    makeLeaf(blk, x0, y0, xe, ye, t0, n, z); // frames before z: the first value
                }
                openvdb::Vec3f* data = blk.leaf->buffer().data();
                float lo = blk.lo, hi = blk.hi;
                for (int y = y0; y < ye; ++y) {
                    const cv::Vec2f* row = flow.ptr<cv::Vec2f>(y);
                    for (int x = x0; x < xe; ++x) {
                        const float dx = row[x][0], dy = row[x][1];
                        data[((x - x0) << 6) | ((y - y0) << 3) | z] = openvdb::Vec3f(dx, dy, 1.0f);
                        lo = std::min(lo, std::min(dx, dy));
                        hi = std::max(hi, std::max(dx, dy));
                    }
                }
                blk.lo = lo;
                blk.hi = hi;
            }
        });
        if (z == n - 1) finishSlab(t0, n);
    }

    void finishInto(volume::Cube& cube)
    {
        openvdb::tools::prune(mGrid->tree());
        mGrid->insertMeta("value_min", openvdb::DoubleMetadata(mMin));
        mGrid->insertMeta("value_max", openvdb::DoubleMetadata(mMax));
        mGrid->setTransform(volume::cubeTransform(cube.info));
        volume::setGrid(cube, mGrid);
    }

private:
    struct Block {
        LeafT* leaf = nullptr;
        cv::Vec2f first;
        float lo = 0, hi = 0;
    };
    int mW, mH, mD, mBx, mBy;
    std::vector<Block> mBlocks;
    openvdb::Vec3fGrid::Ptr mGrid;
    double mMin = std::numeric_limits<double>::infinity(), mMax = -std::numeric_limits<double>::infinity();

    /// A leaf for the block whose frames t0 .. t0 + z - 1 held its first value; the voxels of
    /// the slab's n frames inside the cube active, the rest inactive background.
    void makeLeaf(Block& blk, int x0, int y0, int xe, int ye, int t0, int n, int z) const
    {
        const bool full = n == kSlab && xe - x0 == 8 && ye - y0 == 8;
        blk.leaf = new LeafT(openvdb::Coord(x0, y0, t0), openvdb::Vec3f(0.0f), full);
        openvdb::Vec3f* data = blk.leaf->buffer().data();
        const openvdb::Vec3f v(blk.first[0], blk.first[1], 1.0f);
        for (int x = x0; x < xe; ++x)
            for (int y = y0; y < ye; ++y) {
                const int off = ((x - x0) << 6) | ((y - y0) << 3);
                for (int k = 0; k < z; ++k) data[off | k] = v;
                if (!full)
                    for (int k = 0; k < n; ++k) blk.leaf->setActiveState(off | k, true);
            }
    }

    void finishSlab(int t0, int n)
    {
        auto& tree = mGrid->tree();
        for (int b = 0; b < mBx * mBy; ++b) {
            Block& blk = mBlocks[b];
            const int x0 = (b % mBx) * 8, y0 = (b / mBx) * 8;
            const int xe = std::min(x0 + 8, mW), ye = std::min(y0 + 8, mH);
            mMin = std::min(mMin, double(blk.lo));
            mMax = std::max(mMax, double(blk.hi));
            if (!blk.leaf && n == kSlab && xe - x0 == 8 && ye - y0 == 8) {
                // One value in all 512 voxels, all inside the cube: a tile.
                tree.addTile(1, openvdb::Coord(x0, y0, t0), openvdb::Vec3f(blk.first[0], blk.first[1], 1.0f), true);
                continue;
            }
            if (!blk.leaf) makeLeaf(blk, x0, y0, xe, ye, t0, n, n); // one value, at the cube's edge
            tree.addLeaf(blk.leaf);
            blk.leaf = nullptr;
        }
    }
};

struct Checked {
    std::string field;
    int PW = 0, PH = 0;
    std::string what; ///< names the computation in errors
};

Checked check(const volume::Cube& cube, const FlowOptions& o)
{
    Checked c;
    c.field = o.field.empty() ? cube.defaultField() : o.field;
    const int W = cube.info.width, H = cube.info.height, D = cube.info.depth;
    if (W < 1 || H < 1 || D < 1) throw ValueError(printable(cube.info.source) + ": cube is empty");
    if (o.disPreset < 0 || o.disPreset > 2)
        throw ValueError("DIS preset " + std::to_string(o.disPreset) + ": expected 0, 1 or 2");
    if (!(o.changeLow >= 0 && o.changeHigh > o.changeLow && o.changeHigh <= 1000))
        throw ValueError("FlowOptions::changeLow " + std::to_string(o.changeLow) + ", FlowOptions::changeHigh " +
                         std::to_string(o.changeHigh) + " (noise sigmas): expected 0 <= low < high <= 1000");
    if (!(o.noiseLevel >= 0 && o.noiseLevel <= 255))
        throw ValueError("FlowOptions::noiseLevel " + std::to_string(o.noiseLevel) +
                         ": expected 0 (estimate) to 255 levels");
    // Every frame size gives a flow: small sides are padded, and DIS's finest pyramid level is
    // never coarser than the coarsest one the size allows (OpenCV 4.6 crashes, or re-chooses
    // its scales and fails, when the preset's finest level is coarser).
    c.PW = std::max(W, kMinFlowSide);
    c.PH = std::max(H, kMinFlowSide);
    c.what = printable(cube.info.source) + ": optical flow (" + toString(o.method) +
             (o.method == FlowMethod::Dis ? " preset " + std::to_string(o.disPreset) : "") + ") on " +
             std::to_string(W) + "x" + std::to_string(H) + " frames";
    return c;
}

} // namespace

void computeFlow(volume::Cube& cube, const FlowOptions& o, const ProgressFn& progress)
{
    const Checked ck = check(cube, o);
    const int W = cube.info.width, H = cube.info.height, D = cube.info.depth, PW = ck.PW, PH = ck.PH;
    const std::string& what = ck.what;
    cv::Ptr<cv::DISOpticalFlow> dis;
    try {
        if (o.method == FlowMethod::Dis) {
            dis = cv::DISOpticalFlow::create(o.disPreset);
            const int coarsest = disCoarsestScale(PW, PH, dis->getPatchSize());
            if (coarsest < 0) throw ValueError(what + ": no pyramid level fits (internal error)");
            if (coarsest > kDisMaxScale)
                throw ValueError(what + ": frames too large for DIS (its pyramid holds at most " +
                                 std::to_string(kDisMaxScale + 1) + " levels; use FlowOptions::method farneback)");
            dis->setFinestScale(std::min(dis->getFinestScale(), coarsest));
        }
    } catch (const cv::Exception&) {
        throw ValueError(what + ": OpenCV could not set up DIS");
    }
    // Held at once: two slabs of grey frames, three flows, the confidence and its sums.
    checkMemory(double(PW) * PH * (2 * kSlab * 1 + 3 * 8 + 4 + 3), what);
    const GreyReader reader(cube, ck.field, PW, PH);
    // Frame k's grey image and noise live in slot k % 16: the slab being used and the next.
    std::vector<cv::Mat> grey(2 * kSlab);
    std::vector<double> noise(2 * kSlab, o.noiseLevel);
    int slabsRead = 0;
    auto ensureRead = [&](int k) {
        while (slabsRead * kSlab <= k) {
            const int t0 = slabsRead * kSlab, n = std::min(kSlab, D - t0);
            cv::Mat* slot = &grey[(t0 % (2 * kSlab))];
            reader.read(t0, n, slot);
            if (o.confidence != FlowConfidence::None && o.noiseLevel == 0)
                for (int i = 0; i < n; ++i) noise[(t0 + i) % (2 * kSlab)] = noiseLevel(slot[i], W, H);
            ++slabsRead;
        }
    };
    // The method's own flow of the last pair (DIS starts from it: the flow it is given to
    // fill, when of the frames' size, is its initial guess) and the flow stored for it.
    cv::Mat raw, flow;
    std::vector<float> conf(std::size_t(W) * H);
    cv::Mat diff, sums;
    FlowGridWriter out(W, H, D);
    // Along a side of one pixel there is no motion to see.
    const bool moveX = W > 1, moveY = H > 1;
    for (int k = 0; k < D; ++k) {
        if (k + 1 < D) {
            ensureRead(k + 1);
            const cv::Mat &prev = grey[k % (2 * kSlab)], &next = grey[(k + 1) % (2 * kSlab)];
            try {
                if (dis) dis->calc(prev, next, raw);
                else cv::calcOpticalFlowFarneback(prev, next, raw, 0.5, 3, 15, 3, 5, 1.2, 0);
            } catch (const cv::Exception&) {
                throw ValueError(what + ": OpenCV failed between frames " + std::to_string(k) + " and " +
                                 std::to_string(k + 1));
            }
            if (raw.rows != PH || raw.cols != PW || raw.type() != CV_32FC2)
                throw ValueError(what + ": OpenCV returned no flow between frames " + std::to_string(k) + " and " +
                                 std::to_string(k + 1));
            const double sigma = 0.5 * (noise[k % (2 * kSlab)] + noise[(k + 1) % (2 * kSlab)]);
            confidenceMap(prev, next, W, H, sigma, o, diff, sums, conf.data());
            flow.create(H, W, CV_32FC2);
            tbb::parallel_for(0, H, [&](int y) {
                const cv::Vec2f* in = raw.ptr<cv::Vec2f>(y);
                cv::Vec2f* row = flow.ptr<cv::Vec2f>(y);
                const float* c = conf.data() + std::size_t(y) * W;
                for (int x = 0; x < W; ++x) {
                    // Where the confidence is 0 the flow is exactly +0 (not -0): such blocks are tiles.
                    const float dx = moveX && std::isfinite(in[x][0]) && c[x] > 0 ? in[x][0] * c[x] : 0.0f;
                    const float dy = moveY && std::isfinite(in[x][1]) && c[x] > 0 ? in[x][1] * c[x] : 0.0f;
                    row[x] = cv::Vec2f(dx + 0.0f, dy + 0.0f);
                }
            });
        } else if (D == 1) {
            flow = cv::Mat::zeros(H, W, CV_32FC2); // one frame: no motion
        } // else the last frame keeps the previous pair's flow
        out.add(k, flow);
        reportProgress(progress, k + 1, D);
    }
    out.finishInto(cube);
}

std::vector<float> flowConfidence(const volume::Cube& cube, int t, const FlowOptions& o)
{
    const Checked ck = check(cube, o);
    const int W = cube.info.width, H = cube.info.height, D = cube.info.depth;
    if (t < 0 || t + 1 >= D)
        throw ValueError(ck.what + ": no frame pair at " + std::to_string(t) + " (expected 0:" + std::to_string(D - 2) +
                         ")");
    const GreyReader reader(cube, ck.field, ck.PW, ck.PH);
    std::vector<cv::Mat> grey(2 * kSlab);
    const int t0 = t - t % kSlab;
    reader.read(t0, std::min(kSlab, D - t0), grey.data());
    if (t + 1 - t0 >= kSlab) reader.read(t0 + kSlab, std::min(kSlab, D - t0 - kSlab), grey.data() + kSlab);
    const cv::Mat &a = grey[t - t0], &b = grey[t + 1 - t0];
    const double sigma = o.noiseLevel > 0 ? o.noiseLevel : 0.5 * (noiseLevel(a, W, H) + noiseLevel(b, W, H));
    std::vector<float> conf(std::size_t(W) * H);
    cv::Mat diff, sums;
    confidenceMap(a, b, W, H, sigma, o, diff, sums, conf.data());
    return conf;
}

double frameNoiseLevel(const volume::Cube& cube, int t, const std::string& field)
{
    FlowOptions o;
    o.field = field;
    const Checked ck = check(cube, o);
    if (t < 0 || t >= cube.info.depth)
        throw ValueError(printable(cube.info.source) + ": frame " + std::to_string(t) + " is outside 0:" +
                         std::to_string(cube.info.depth - 1));
    const GreyReader reader(cube, ck.field, ck.PW, ck.PH);
    std::vector<cv::Mat> grey(kSlab);
    const int t0 = t - t % kSlab;
    reader.read(t0, std::min(kSlab, cube.info.depth - t0), grey.data());
    return noiseLevel(grey[t - t0], cube.info.width, cube.info.height);
}

} // namespace cubist::analysis
