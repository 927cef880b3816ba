// Iso-density adherence (issue 14, "Measures"): worms grown along the constant-density field
// of a scalar volume, along plain optical flow of its slices, and along a constant (no-flow)
// field, on the blunt-fin, hydrogen and CT volumes; and the trade of the regulariser eps.
// Not a Google Benchmark: the numbers are a quality measure (plus each field's time), printed
// as the README's tables. Volumes under ../shared/data that are absent are skipped, saying so.
//
// Adherence of one worm: the mean over its frames after the first of |rho(curve) - rho(start)|,
// over the field's range (max - min), with rho sampled trilinearly at the grown points (not
// the fitted tracks). A table row gives the mean and median over the worms.
#include "common/median_time.h"
#include "common/scalar_volumes.h"

#include <cubist/analysis/flow.h>
#include <cubist/core/error.h>
#include <cubist/growth/grower.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/io.h>
#include <cubist/volume/slice.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

using namespace cubist;

namespace {

struct Result {
    double mean = 0, median = 0, speed = 0, left = 0, ms = 0;
    std::size_t worms = 0;
};

double fieldRange(const volume::Cube& c, const std::string& field)
{
    for (const auto& f : c.fields())
        if (f.name == field) return f.max - f.min;
    return 1;
}

/// Adherence of worms grown along the cube's "flow" (or `constant`), measured on `truth`.
Result grow(volume::Cube& cube, const volume::Cube& truth, const std::string& field, bool constant, double sep,
            bool keepLevel = false)
{
    std::unique_ptr<growth::VectorField> f =
        constant ? growth::constantField({0, 0, 1}, cube.info.width, cube.info.height, cube.info.depth)
                 : growth::gridField(cube, analysis::kFlowField);
    growth::GrowOptions o;
    o.separation = sep;
    if (keepLevel) {
        o.level = &cube;
        o.levelField = field;
    }
    growth::GrowStats st;
    const auto curves = growth::growCurves(*f, o, &st);
    volume::FieldSampler rho(truth, field, volume::Interp::Linear);
    const double range = fieldRange(truth, field);
    std::vector<double> per;
    double speed = 0;
    std::size_t steps = 0;
    for (const auto& c : curves) {
        const double r0 = rho.at({c.xy[0][0], c.xy[0][1], double(c.t0)})[0];
        double sum = 0;
        for (std::size_t i = 1; i < c.xy.size(); ++i) {
            sum += std::fabs(rho.at({c.xy[i][0], c.xy[i][1], double(c.t0 + int(i))})[0] - r0);
            speed += std::hypot(c.xy[i][0] - c.xy[i - 1][0], c.xy[i][1] - c.xy[i - 1][1]);
            ++steps;
        }
        if (c.xy.size() > 1) per.push_back(sum / double(c.xy.size() - 1) / range);
    }
    Result r;
    r.worms = per.size();
    if (!per.empty()) {
        for (double p : per) r.mean += p;
        r.mean /= double(per.size());
        std::nth_element(per.begin(), per.begin() + std::ptrdiff_t(per.size() / 2), per.end());
        r.median = per[per.size() / 2];
    }
    r.speed = steps ? speed / double(steps) : 0;
    r.left = st.born ? double(st.leftVolume) / double(st.born) : 0;
    return r;
}

using bench::medianMs;

/// The cube with Gaussian noise of sigma (in the field's units) added to `field` (seeded).
volume::Cube noisy(const volume::Cube& c, const std::string& field, double sigma)
{
    volume::Cube out;
    out.info = c.info;
    volume::FieldWriter w(c.info, 1, field);
    std::mt19937 rng(14);
    std::normal_distribution<double> n(0, sigma);
    std::vector<float> s;
    for (int z = 0; z < c.info.depth; ++z) {
        volume::readFrame(c, field, z, s);
        for (auto& v : s) v = float(v + n(rng));
        w.add(s.data());
    }
    w.finishInto(out);
    return out;
}

void row(const char* data, const std::string& method, const Result& r)
{
    std::printf("| %s | %s | %.4f | %.4f | %zu | %.3f | %.0f%% | %.1f |\n", data, method.c_str(), r.mean, r.median, r.worms,
                r.speed, 100 * r.left, r.ms);
}

} // namespace

int main()
{
    const std::string src = CUBIST_SOURCE_DIR;
    const std::vector<bench::ScalarVolume> data = bench::scalarVolumes(src);
    const double sep = 3;
    std::printf("Adherence: mean |rho(curve) - rho(start)| / range along each worm (mean, median over worms); "
                "d_sep %g, RK2, sweep z; speed in voxels a slice; time of the field, median of 3 (ms)\n\n", sep);
    std::printf("| volume | field | drift mean | drift median | worms | speed | left | ms |\n|---|---|---|---|---|---|---|---|\n");
    std::vector<std::pair<std::string, volume::Cube>> loaded;
    std::vector<std::string> names;
    for (const auto& d : data) {
        if (!std::filesystem::exists(d.path)) {
            std::printf("| %s | skipped: %s is absent | | | | | | |\n", d.name.c_str(), d.path.c_str());
            continue;
        }
        volume::LoadOptions lo;
        lo.fields = {d.field};
        volume::Cube cube = volume::loadCube(d.path, lo);
        analysis::FlowOptions iso;
        iso.method = analysis::FlowMethod::IsoDensity;
        iso.field = d.field;
        Result r;
        double ms = medianMs(3, [&] { analysis::computeFlow(cube, iso); });
        r = grow(cube, cube, d.field, false, sep);
        r.ms = ms;
        row(d.name.c_str(), "constant density (eps 1e-3)", r);
        const double keepMs = medianMs(3, [&] { grow(cube, cube, d.field, false, sep, true); }) -
                              medianMs(3, [&] { grow(cube, cube, d.field, false, sep, false); });
        r = grow(cube, cube, d.field, false, sep, true);
        r.ms = ms + keepMs;
        row(d.name.c_str(), "constant density (eps 1e-3), level kept (the default)", r);
        for (auto conf : {analysis::FlowConfidence::None, analysis::FlowConfidence::Change}) {
            analysis::FlowOptions dis;
            dis.field = d.field;
            dis.confidence = conf;
            ms = medianMs(3, [&] { analysis::computeFlow(cube, dis); });
            r = grow(cube, cube, d.field, false, sep);
            r.ms = ms;
            row(d.name.c_str(), std::string("optical flow of the slices (DIS, confidence ") + analysis::toString(conf) + ")", r);
        }
        r = grow(cube, cube, d.field, true, sep);
        row(d.name.c_str(), "constant (0, 0, 1)", r);
        loaded.emplace_back(d.field, std::move(cube));
        names.push_back(d.name);
    }
    // The regulariser: smaller eps follows the level sets more closely where the gradient is
    // small, and follows noise there too: the same volumes with Gaussian noise of 1% of the
    // range added, drift measured on the clean field.
    std::printf("\nThe eps trade (drift mean over worms; speed in voxels a slice; left: share of the worms born that "
                "left the volume); noisy: Gaussian noise of 1%% of the range added, drift on the clean field\n\n");
    std::printf("| volume | eps | drift | speed | left | noisy: drift | speed | left | level kept: drift | noisy |\n"
                "|---|---|---|---|---|---|---|---|---|---|\n");
    for (std::size_t i = 0; i < loaded.size(); ++i) {
        auto& [field, cube] = loaded[i];
        volume::Cube noise = noisy(cube, field, 0.01 * fieldRange(cube, field));
        for (double eps : {0.0, 1e-4, 1e-3, 1e-2, 3e-2, 1e-1}) {
            analysis::FlowOptions iso;
            iso.method = analysis::FlowMethod::IsoDensity;
            iso.field = field;
            iso.eps = eps;
            analysis::computeFlow(cube, iso);
            const Result clean = grow(cube, cube, field, false, sep);
            analysis::computeFlow(noise, iso);
            const Result dirty = grow(noise, cube, field, false, sep);
            const Result dirtyKept = grow(noise, cube, field, false, sep, true);
            analysis::computeFlow(cube, iso);
            const Result cleanKept = grow(cube, cube, field, false, sep, true);
            std::printf("| %s | %g | %.4f | %.3f | %.0f%% | %.4f | %.3f | %.0f%% | %.4f | %.4f |\n", names[i].c_str(), eps,
                        clean.mean, clean.speed, 100 * clean.left, dirty.mean, dirty.speed, 100 * dirty.left, cleanKept.mean,
                        dirtyKept.mean);
        }
    }
    // Speed at 256^3 (issue 14, "Measures": growth within 5 s): the blunt-fin PLOT3D resampled
    // onto 256^3 image points (VTK, as `cubist ingest --resample 256x256x256` does), Density only.
    std::printf("\nSpeed at 256^3: blunt-fin resampled onto 256x256x256 (Density), constant-density field and worms grown "
                "along it with the level kept (the default), RK2, medians of 3 (s); worms: those kept\n\n");
    std::printf("| stage | d_sep | time | worms | target |\n|---|---|---|---|---|\n");
    {
        volume::LoadOptions lo;
        lo.fields = {"Density"};
        lo.resample = {256, 256, 256};
        const auto t0 = std::chrono::steady_clock::now();
        volume::Cube cube = volume::loadCube(data[0].path, lo);
        const double loadS = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::printf("| resample the PLOT3D grid onto 256^3 (once) | | %.2f s | | |\n", loadS);
        analysis::FlowOptions iso;
        iso.method = analysis::FlowMethod::IsoDensity;
        iso.field = "Density";
        const double flowS = medianMs(3, [&] { analysis::computeFlow(cube, iso); }) / 1000;
        std::printf("| constant-density field | | %.2f s | | |\n", flowS);
        for (double d : {8.0, 6.0, 3.0}) {
            std::size_t worms = 0;
            const double growS = medianMs(3, [&] {
                                     auto f = growth::gridField(cube, analysis::kFlowField);
                                     growth::GrowOptions o;
                                     o.separation = d;
                                     o.level = &cube;
                                     o.levelField = "Density";
                                     worms = growth::growCurves(*f, o).size();
                                 }) / 1000;
            std::printf("| grow worms (level kept) | %g | %.2f s | %zu | within 5 s: %s |\n", d, growS, worms,
                        growS <= 5 ? "met" : "MISSED");
            std::printf("| field + growth | %g | %.2f s | | within 5 s: %s |\n", d, flowS + growS,
                        flowS + growS <= 5 ? "met" : "MISSED");
        }
    }
    return 0;
}
