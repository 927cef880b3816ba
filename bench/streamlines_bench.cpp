// Against VTK's streamlines (issue 14, "Measures"): cubist's worms grown along the
// constant-density field of a scalar volume, beside VTK tracing the same field from the same
// seeds (vtkStreamTracer), and beside VTK's evenly spaced 2D streamlines of one slice
// (vtkEvenlySpacedStreamlines2D, Jobard-Lefer in 2D): time, and the curve spacing actually held.
// Not a Google Benchmark: the numbers are measures (and each one's time), printed as the
// README's tables. Volumes under ../shared/data that are absent are skipped, saying so.
//
// The field. The grower integrates dx/dt = v(x, t) through the sweep, one position a slice: the
// streamlines of the 3D field (vx, vy, 1) in index space (x, y, t), which is what the cube's
// "flow" grid holds. VTK traces that grid (its voxel values, as vtkImageData point vectors,
// trilinear inside cells as cubist samples it) from each worm's birth point (x, y, t0), forward
// until it leaves the volume: RK2 with a step of one length unit (about cubist's one slice) and
// RK4 with a quarter of that (the reference the agreement is measured against).
//
// Spacing held. At every slice, the distance from each curve's point to the nearest point of
// another curve on that slice; "min" is the least over all slices (exact below d_sep, else
// ">= d_sep"), "< d_test" the share of points nearer than the grower's test distance (test
// ratio x d_sep) to another curve. For VTK's 2D lines, between the vertices of different lines.
//
// VTK 9.1's vtkEvenlySpacedStreamlines2D has crashed at some sizes and separations (issue 14
// saw it at 160x120 with separation 8 and at 640x480): it runs in a child process (this
// program again, with --evenly2d), so a crash is a row that says so, not a lost table.
#include "common/bench_env.h"
#include "common/median_time.h"
#include "common/scalar_volumes.h"

#include <cubist/analysis/flow.h>
#include <cubist/core/error.h>
#include <cubist/growth/field.h>
#include <cubist/growth/grower.h>
#include <cubist/volume/io.h>

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkIntArray.h>
#include <vtkEvenlySpacedStreamlines2D.h>
#include <vtkFloatArray.h>
#include <vtkIdList.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkRungeKutta2.h>
#include <vtkRungeKutta4.h>
#include <vtkStreamTracer.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <spawn.h>
#include <string>
#include <sys/wait.h>
#include <unistd.h>
#include <unordered_map>
#include <vector>

extern char** environ;

using namespace cubist;

namespace {

using Line = std::vector<std::array<double, 2>>; // positions at slices t0, t0 + 1, ...
struct Curves {
    std::vector<int> t0;
    std::vector<Line> xy;
};

struct Spacing {
    double min = INFINITY; ///< exact below `far`; INFINITY when no two curves come nearer than `far`
    double belowShare = 0; ///< share of points nearer than the test distance to another curve
    std::size_t points = 0;
};

/// Points of one slice, each with the curve it belongs to.
struct Pt {
    std::size_t owner;
    double x, y;
};

/// Adds to `s` the nearest other curve's point of each point of `p` (one slice), through a grid
/// of cells of side `far`: distances below `far` are exact.
void addSlice(const std::vector<Pt>& p, double test, double far, Spacing& s, std::size_t& below)
{
    auto key = [](long long cx, long long cy) { return cx * 1000003LL + cy; };
    std::unordered_map<long long, std::vector<std::size_t>> grid;
    for (std::size_t j = 0; j < p.size(); ++j)
        grid[key((long long)std::floor(p[j].x / far), (long long)std::floor(p[j].y / far))].push_back(j);
    for (std::size_t j = 0; j < p.size(); ++j) {
        double best = INFINITY;
        const long long cx = (long long)std::floor(p[j].x / far), cy = (long long)std::floor(p[j].y / far);
        for (long long dx = -1; dx <= 1; ++dx)
            for (long long dy = -1; dy <= 1; ++dy) {
                const auto it = grid.find(key(cx + dx, cy + dy));
                if (it == grid.end()) continue;
                for (std::size_t q : it->second)
                    if (p[q].owner != p[j].owner) best = std::min(best, std::hypot(p[q].x - p[j].x, p[q].y - p[j].y));
            }
        if (best < test) ++below;
        if (best < far) s.min = std::min(s.min, best);
        ++s.points;
    }
}

/// The spacing of curves over every slice, exact below d_sep (`far`).
Spacing spacing(const Curves& c, int depth, double test, double far)
{
    Spacing s;
    std::size_t below = 0;
    for (int t = 0; t < depth; ++t) {
        std::vector<Pt> p;
        for (std::size_t i = 0; i < c.xy.size(); ++i) {
            const int k = t - c.t0[i];
            if (k < 0 || k >= int(c.xy[i].size())) continue;
            p.push_back({i, c.xy[i][std::size_t(k)][0], c.xy[i][std::size_t(k)][1]});
        }
        addSlice(p, test, far, s, below);
    }
    s.belowShare = s.points ? double(below) / double(s.points) : 0;
    return s;
}

/// "1.23 (0.41 d_sep)", or ">= d_sep" when no two curves came nearer.
std::string minText(double min, double sep)
{
    if (!std::isfinite(min)) return ">= d_sep";
    char b[64];
    std::snprintf(b, sizeof b, "%.2f (%.2f d_sep)", min, min / sep);
    return b;
}

using bench::medianMs;

/// The field's voxel values as VTK point vectors (index space: spacing 1, origin 0).
vtkSmartPointer<vtkImageData> toVtk(growth::VectorField& f)
{
    const auto [W, H, D] = f.extent();
    auto img = vtkSmartPointer<vtkImageData>::New();
    img->SetDimensions(W, H, D);
    vtkNew<vtkFloatArray> v;
    v->SetName("v");
    v->SetNumberOfComponents(3);
    v->SetNumberOfTuples(vtkIdType(W) * H * D);
    vtkIdType i = 0;
    for (int t = 0; t < D; ++t)
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x, ++i) {
                const Vec3 a = f.at({double(x), double(y), double(t)});
                const float tuple[3] = {float(a[0]), float(a[1]), float(a[2])};
                v->SetTypedTuple(i, tuple);
            }
    img->GetPointData()->SetVectors(v);
    return img;
}

/// VTK's streamlines of `img` from each curve's birth point, resampled at the integer slices
/// (linearly along each polyline, whose t rises monotonically as the field's dt is 1).
Curves traceVtk(vtkImageData* img, const Curves& seeds, bool rk4, double step, double* ms)
{
    vtkNew<vtkPoints> sp;
    for (std::size_t i = 0; i < seeds.xy.size(); ++i)
        sp->InsertNextPoint(seeds.xy[i][0][0], seeds.xy[i][0][1], double(seeds.t0[i]));
    vtkNew<vtkPolyData> source;
    source->SetPoints(sp);
    vtkNew<vtkRungeKutta2> rk2;
    vtkNew<vtkRungeKutta4> rk4i;
    vtkNew<vtkStreamTracer> tracer;
    tracer->SetInputData(img);
    tracer->SetSourceData(source);
    tracer->SetInputArrayToProcess(0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, "v");
    if (rk4) tracer->SetIntegrator(rk4i);
    else tracer->SetIntegrator(rk2);
    tracer->SetIntegrationDirectionToForward();
    tracer->SetIntegrationStepUnit(vtkStreamTracer::LENGTH_UNIT);
    tracer->SetInitialIntegrationStep(step);
    tracer->SetMaximumPropagation(1e9);
    tracer->SetMaximumNumberOfSteps(1000000);
    tracer->SetTerminalSpeed(1e-12);
    tracer->SetComputeVorticity(false);
    *ms = medianMs(3, [&] {
        tracer->Modified();
        tracer->Update();
    });
    vtkPolyData* out = tracer->GetOutput();
    Curves c;
    c.t0 = seeds.t0;
    c.xy.resize(seeds.xy.size());
    auto* seedIds = vtkIntArray::SafeDownCast(out->GetCellData()->GetArray("SeedIds"));
    if (!seedIds) bench::fail("vtkStreamTracer gave no SeedIds");
    vtkNew<vtkIdList> ids;
    for (vtkIdType cellId = 0; cellId < out->GetNumberOfCells(); ++cellId) {
        const std::size_t s = std::size_t(seedIds->GetValue(cellId));
        out->GetCellPoints(cellId, ids);
        Line& line = c.xy[s];
        const int t0 = seeds.t0[s];
        double prev[3];
        out->GetPoint(ids->GetId(0), prev);
        line.push_back({prev[0], prev[1]});
        int next = t0 + 1;
        for (vtkIdType k = 1; k < ids->GetNumberOfIds(); ++k) {
            double p[3];
            out->GetPoint(ids->GetId(k), p);
            while (next <= p[2] && p[2] > prev[2]) {
                const double a = (next - prev[2]) / (p[2] - prev[2]);
                line.push_back({prev[0] + a * (p[0] - prev[0]), prev[1] + a * (p[1] - prev[1])});
                ++next;
            }
            std::memcpy(prev, p, sizeof prev);
        }
    }
    return c;
}

/// Mean and largest distance between each worm and VTK's line from its seed, over the slices
/// both reach.
std::pair<double, double> agreement(const Curves& a, const Curves& b)
{
    double sum = 0, worst = 0;
    std::size_t n = 0;
    for (std::size_t i = 0; i < a.xy.size(); ++i)
        for (std::size_t k = 0; k < std::min(a.xy[i].size(), b.xy[i].size()); ++k) {
            const double d = std::hypot(a.xy[i][k][0] - b.xy[i][k][0], a.xy[i][k][1] - b.xy[i][k][1]);
            sum += d;
            worst = std::max(worst, d);
            ++n;
        }
    return {n ? sum / double(n) : 0, worst};
}

/// VTK's lines cut to the slices of the worm from the same seed (the worm's life).
Curves cutTo(const Curves& vtk, const Curves& worms)
{
    Curves c = vtk;
    for (std::size_t i = 0; i < c.xy.size(); ++i)
        if (c.xy[i].size() > worms.xy[i].size()) c.xy[i].resize(worms.xy[i].size());
    return c;
}

// ---- The child: VTK's evenly spaced 2D streamlines of one slice --------------------------

/// argv: --evenly2d FILE W H SEP X Y; FILE holds W * H * 2 floats (vx, vy); (X, Y) the first
/// seed. Prints "MS LINES MIN BELOW POINTS" (streamlines, not cells) on stdout.
int evenly2d(int argc, char** argv)
{
    if (argc != 8) return 2;
    const int W = std::atoi(argv[3]), H = std::atoi(argv[4]);
    const double sep = std::atof(argv[5]);
    std::vector<float> raw(std::size_t(W) * H * 2);
    std::ifstream in(argv[2], std::ios::binary);
    in.read(reinterpret_cast<char*>(raw.data()), std::streamsize(raw.size() * sizeof(float)));
    if (!in) return 3;
    vtkNew<vtkImageData> img;
    img->SetDimensions(W, H, 1);
    vtkNew<vtkFloatArray> v;
    v->SetName("v");
    v->SetNumberOfComponents(3);
    v->SetNumberOfTuples(vtkIdType(W) * H);
    for (vtkIdType i = 0; i < vtkIdType(W) * H; ++i) {
        const float t[3] = {raw[std::size_t(2 * i)], raw[std::size_t(2 * i + 1)], 0.f};
        v->SetTypedTuple(i, t);
    }
    img->GetPointData()->SetVectors(v);
    vtkNew<vtkRungeKutta2> rk2;
    vtkNew<vtkEvenlySpacedStreamlines2D> es;
    es->SetInputData(img);
    es->SetInputArrayToProcess(0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, "v");
    es->SetIntegrator(rk2);
    es->SetStartPosition(std::atof(argv[6]), std::atof(argv[7]), 0);
    es->SetSeparatingDistance(sep);
    es->SetSeparatingDistanceRatio(0.5);
    es->SetIntegrationStepUnit(vtkStreamTracer::CELL_LENGTH_UNIT);
    es->SetInitialIntegrationStep(0.5);
    es->SetMaximumNumberOfSteps(100000);
    es->SetTerminalSpeed(1e-12);
    const auto a = std::chrono::steady_clock::now();
    es->Update();
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count();
    vtkPolyData* out = es->GetOutput();
    // Every vertex, owned by its streamline. The filter writes a streamline's forward and
    // backward halves as two cells that start at its seed: cells with one first point are one
    // streamline.
    std::vector<Pt> p;
    vtkNew<vtkIdList> ids;
    const vtkIdType cells = out->GetNumberOfCells();
    std::vector<std::array<double, 2>> seedsSeen;
    for (vtkIdType cellId = 0; cellId < cells; ++cellId) {
        out->GetCellPoints(cellId, ids);
        if (ids->GetNumberOfIds() == 0) continue;
        double q[3];
        out->GetPoint(ids->GetId(0), q);
        std::size_t owner = seedsSeen.size();
        for (std::size_t i = 0; i < seedsSeen.size(); ++i)
            if (std::hypot(seedsSeen[i][0] - q[0], seedsSeen[i][1] - q[1]) < 1e-9) owner = i;
        if (owner == seedsSeen.size()) seedsSeen.push_back({q[0], q[1]});
        for (vtkIdType k = 0; k < ids->GetNumberOfIds(); ++k) {
            out->GetPoint(ids->GetId(k), q);
            p.push_back({owner, q[0], q[1]});
        }
    }
    const vtkIdType lines = vtkIdType(seedsSeen.size());
    if (std::getenv("CUBIST_BENCH_DUMP")) {
        auto* why = out->GetCellData()->GetArray("ReasonForTermination");
        for (vtkIdType cellId = 0; cellId < cells; ++cellId) {
            out->GetCellPoints(cellId, ids);
            double a[3], b[3];
            out->GetPoint(ids->GetId(0), a);
            out->GetPoint(ids->GetId(ids->GetNumberOfIds() - 1), b);
            std::fprintf(stderr, "line %lld: %lld points, (%.2f %.2f) .. (%.2f %.2f), reason %g\n", (long long)cellId,
                         (long long)ids->GetNumberOfIds(), a[0], a[1], b[0], b[1], why ? why->GetTuple1(cellId) : -1.0);
        }
    }
    Spacing s;
    std::size_t below = 0;
    addSlice(p, 0.5 * sep, sep, s, below);
    s.belowShare = s.points ? double(below) / double(s.points) : 0;
    std::printf("%.3f %lld %.6f %.6f %zu\n", ms, (long long)lines, std::isfinite(s.min) ? s.min : -1.0, s.belowShare, s.points);
    return 0;
}

/// Runs this program with --evenly2d on slice `t` of `f`; the row's text, or why there is none.
std::string runEvenly2d(const char* self, growth::VectorField& f, int t, double sep, int W, int H, std::array<double, 2> start)
{
    const std::string file = (std::filesystem::temp_directory_path() / ("cubist-evenly2d-" + std::to_string(::getpid()) + ".bin")).string();
    {
        std::vector<float> raw(std::size_t(W) * H * 2);
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const Vec3 a = f.at({double(x), double(y), double(t)});
                raw[2 * (std::size_t(y) * W + x)] = float(a[0]);
                raw[2 * (std::size_t(y) * W + x) + 1] = float(a[1]);
            }
        std::ofstream o(file, std::ios::binary);
        o.write(reinterpret_cast<const char*>(raw.data()), std::streamsize(raw.size() * sizeof(float)));
    }
    const std::string out = file + ".out";
    const std::string ws = std::to_string(W), hs = std::to_string(H), ss = std::to_string(sep),
                      xs = std::to_string(start[0]), ys = std::to_string(start[1]);
    const char* args[] = {self, "--evenly2d", file.c_str(), ws.c_str(), hs.c_str(), ss.c_str(), xs.c_str(), ys.c_str(), nullptr};
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    pid_t pid = 0;
    std::string result;
    if (posix_spawn(&pid, self, &fa, nullptr, const_cast<char**>(args), environ) != 0) result = "could not start";
    posix_spawn_file_actions_destroy(&fa);
    if (pid > 0) {
        int status = 0;
        ::waitpid(pid, &status, 0);
        if (WIFSIGNALED(status)) result = std::string("CRASHED (") + strsignal(WTERMSIG(status)) + ") | | |";
        else if (WEXITSTATUS(status) != 0) result = "failed (exit " + std::to_string(WEXITSTATUS(status)) + ") | | |";
        else {
            std::ifstream in(out);
            double ms = 0, min = 0, below = 0;
            std::size_t lines = 0, points = 0;
            in >> ms >> lines >> min >> below >> points;
            char buf[256];
            std::snprintf(buf, sizeof buf, "%.1f ms | %zu | %s | %.1f%%", ms, lines, minText(min < 0 ? INFINITY : min, sep).c_str(),
                          100 * below);
            result = buf;
        }
    }
    std::filesystem::remove(file);
    std::filesystem::remove(out);
    return result;
}

} // namespace

int main(int argc, char** argv)
{
    if (argc > 1 && std::string(argv[1]) == "--evenly2d") return evenly2d(argc, argv);
    const std::string src = CUBIST_SOURCE_DIR;
    const std::vector<bench::ScalarVolume> data = bench::scalarVolumes(src);
    char self[4096];
    const ssize_t n = ::readlink("/proc/self/exe", self, sizeof self - 1);
    if (n <= 0) bench::fail("cannot read /proc/self/exe");
    self[n] = 0;
    const double testRatio = growth::GrowOptions{}.testRatio;
    std::printf("Against VTK's streamlines along the constant-density field (eps 1e-3; level keeping off, so that both "
                "integrate the same field): cubist's worms (RK2, one slice a step, d_sep as given, test ratio %.1f) and "
                "vtkStreamTracer from the worms' birth points, forward to the volume's end (RK2 step 1, RK4 step 0.25, "
                "length units); times are medians of 3. Spacing: the nearest other curve's point on the same slice, its "
                "minimum over every point and slice, and the share of points nearer than d_test = %.1f d_sep. Agreement: "
                "each worm against the RK4 line from its seed over the worm's life, mean and largest distance (voxels); at step "
                "0.25, the worms grown a quarter slice a step (GrowOptions::step) against RK4 lines from their seeds.\n\n",
                testRatio, testRatio);
    std::printf("| volume | d_sep | curves | cubist: grow | min held | < d_test | VTK RK2: trace | VTK RK4: trace | "
                "VTK RK4, full length: min | < d_test | RK4 over the worms' lives: min | < d_test | agreement mean | max | "
                "at step 0.25: mean | max |\n"
                "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    struct Slice2d {
        std::string name;
        double sep;
        std::string vtk;
        Spacing worms;
    };
    std::vector<Slice2d> slices;
    for (const auto& d : data) {
        if (!std::filesystem::exists(d.path)) {
            std::printf("| %s | skipped: %s is absent | | | | | | | | | | | | | | |\n", d.name.c_str(), d.path.c_str());
            continue;
        }
        volume::LoadOptions lo;
        lo.fields = {d.field};
        volume::Cube cube = volume::loadCube(d.path, lo);
        analysis::FlowOptions iso;
        iso.method = analysis::FlowMethod::IsoDensity;
        iso.field = d.field;
        analysis::computeFlow(cube, iso);
        auto f = growth::gridField(cube, analysis::kFlowField);
        const auto [W, H, D] = f->extent();
        auto img = toVtk(*f);
        for (double sep : {6.0, 3.0}) {
            growth::GrowOptions o;
            o.separation = sep;
            std::vector<growth::Curve> grown;
            const double growMs = medianMs(3, [&] { grown = growth::growCurves(*f, o); });
            Curves worms;
            for (const auto& c : grown) {
                worms.t0.push_back(c.t0);
                worms.xy.push_back(c.xy);
            }
            const double test = testRatio * sep;
            const Spacing ws = spacing(worms, D, test, sep);
            double rk2Ms = 0, rk4Ms = 0;
            traceVtk(img, worms, false, 1.0, &rk2Ms);
            const Curves ref = traceVtk(img, worms, true, 0.25, &rk4Ms);
            const Spacing full = spacing(ref, D, test, sep);
            const Spacing cut = spacing(cutTo(ref, worms), D, test, sep);
            const auto [mean, worst] = agreement(worms, ref);
            // the same at a quarter slice a step: how much of the disagreement is cubist's RK2 step
            growth::GrowOptions fine = o;
            fine.step = 0.25;
            Curves worms4;
            for (const auto& c : growth::growCurves(*f, fine)) {
                worms4.t0.push_back(c.t0);
                worms4.xy.push_back(c.xy);
            }
            double unused = 0;
            const auto [mean4, worst4] = agreement(worms4, traceVtk(img, worms4, true, 0.25, &unused));
            std::printf("| %s | %g | %zu | %.1f ms | %s | %.2f%% | %.1f ms | %.1f ms | %s | %.1f%% | %s | %.2f%% | %.3f | %.3f | %.3f | %.3f |\n",
                        d.name.c_str(), sep, worms.xy.size(), growMs, minText(ws.min, sep).c_str(), 100 * ws.belowShare, rk2Ms,
                        rk4Ms, minText(full.min, sep).c_str(), 100 * full.belowShare, minText(cut.min, sep).c_str(),
                        100 * cut.belowShare, mean, worst, mean4, worst4);
            std::fflush(stdout);
            // one slice in 2D: the middle one, VTK's evenly spaced lines against the worms there
            const int tm = D / 2;
            Spacing mid;
            std::array<double, 2> start{1e300, 1e300};
            {
                std::vector<Pt> p;
                for (std::size_t i = 0; i < worms.xy.size(); ++i) {
                    const int k = tm - worms.t0[i];
                    if (k >= 0 && k < int(worms.xy[i].size())) p.push_back({i, worms.xy[i][std::size_t(k)][0], worms.xy[i][std::size_t(k)][1]});
                }
                // VTK's first seed: the worm point of that slice nearest the middle (the middle
                // itself may be still, where the filter draws nothing)
                for (const auto& q : p)
                    if (std::hypot(q.x - 0.5 * (W - 1), q.y - 0.5 * (H - 1)) <
                        std::hypot(start[0] - 0.5 * (W - 1), start[1] - 0.5 * (H - 1)))
                        start = {q.x, q.y};
                std::size_t below = 0;
                addSlice(p, test, sep, mid, below);
                mid.belowShare = mid.points ? double(below) / double(mid.points) : 0;
            }
            slices.push_back({d.name + " slice " + std::to_string(tm) + " (" + std::to_string(W) + "x" + std::to_string(H) + ")",
                              sep, runEvenly2d(self, *f, tm, sep, W, H, start), mid});
        }
    }
    std::printf("\nOne slice in 2D: VTK's evenly spaced streamlines (vtkEvenlySpacedStreamlines2D, Jobard-Lefer in 2D, "
                "separating distance d_sep, ratio 0.5, RK2 step 0.5 cell, run in a child process) of the slice's in-plane "
                "field, beside the points of cubist's worms on that slice; spacing between vertices of different lines\n\n");
    std::printf("| slice | d_sep | VTK: time | lines | min held | < d_test | cubist's worms there: points | min held | < d_test |\n"
                "|---|---|---|---|---|---|---|---|---|\n");
    for (const auto& s : slices)
        std::printf("| %s | %g | %s | %zu | %s | %.1f%% |\n", s.name.c_str(), s.sep, s.vtk.c_str(), s.worms.points,
                    minText(s.worms.min, s.sep).c_str(), 100 * s.worms.belowShare);
    return 0;
}
