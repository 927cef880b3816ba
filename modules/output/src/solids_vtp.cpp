#include <cubist/core/atomic_file.h>
#include <cubist/core/error.h>
#include <cubist/core/text.h>
#include <cubist/output/solids_vtp.h>

#include "detail/checked_write.h"

#include <cmath>
#include <vtkCellArray.h>
#include <vtkCommand.h>
#include <vtkErrorCode.h>
#include <vtkExecutive.h>
#include <vtkDoubleArray.h>
#include <vtkIdTypeArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkCellData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkXMLPolyDataWriter.h>

namespace cubist::output {
namespace {
/// Swallows VTK's error and warning events (they would be printed on stderr otherwise),
/// noting that one came.
class VtkQuiet : public vtkCommand {
public:
    static VtkQuiet* New() { return new VtkQuiet; }
    void Execute(vtkObject*, unsigned long event, void*) override
    {
        if (event == vtkCommand::ErrorEvent) failed = true;
    }
    bool failed = false;
};

/// Inserts index-space point (x, y, t), placed in the dataset's world when `world` is given.
vtkIdType insertPoint(vtkPoints* points, const volume::CubeInfo* world, double x, double y, double t)
{
    if (!world) return points->InsertNextPoint(x, y, t);
    const Vec3 w = world->toWorld({x, y, t});
    return points->InsertNextPoint(w.x, w.y, w.z);
}

/// VTK XML PolyData (zlib, appended raw), written atomically. VTK builds it in memory (solids
/// are small) and the bytes are written here, so that a failed write is told in the system's
/// words: vtkXMLWriter's own error codes on a full disk depend on where it failed.
void writePolyData(vtkPolyData* pd, const std::string& path)
{
    AtomicFile out(path);
    vtkNew<vtkXMLPolyDataWriter> w;
    w->WriteToOutputStringOn();
    w->SetInputData(pd);
    w->SetDataModeToAppended();
    w->EncodeAppendedDataOff();
    w->SetCompressorTypeToZLib();
    vtkNew<VtkQuiet> quiet;
    for (vtkObject* o : {static_cast<vtkObject*>(w.Get()), static_cast<vtkObject*>(w->GetExecutive())}) {
        o->AddObserver(vtkCommand::ErrorEvent, quiet);
        o->AddObserver(vtkCommand::WarningEvent, quiet);
    }
    if (w->Write() != 1 || w->GetErrorCode() != vtkErrorCode::NoError || quiet->failed)
        throw IoError(printable(path) + ": cannot write .vtp (the VTK XML writer failed)");
    const std::string bytes = w->GetOutputString();
    detail::writeChecked(out.tempPath(), path, bytes.data(), bytes.size());
    out.commit();
}
} // namespace

void writeSolidsVtp(const std::vector<solids::Solid>& list, const std::string& path, const volume::CubeInfo* world)
{
    vtkNew<vtkPoints> points;
    points->SetDataTypeToDouble();
    vtkNew<vtkCellArray> lines;
    vtkNew<vtkIdTypeArray> ids;
    ids->SetName("solid_id");
    std::vector<std::string> names; // attribute tracks of the first worm, in order
    for (const auto& s : list)
        if (s.kind == solids::SolidKind::Worm) {
            for (const auto& [n, t] : s.tracks)
                if (n != "x" && n != "y") names.push_back(n);
            break;
        }
    std::vector<vtkNew<vtkDoubleArray>> attrs(names.size());
    for (std::size_t a = 0; a < names.size(); ++a) attrs[a]->SetName(names[a].c_str());
    for (const auto& s : list) {
        if (s.kind != solids::SolidKind::Worm) continue;
        const auto& x = s.track("x");
        const auto& y = s.track("y");
        const int n = std::max(1, int(std::floor(s.t1 - s.t0 + 1e-9)) + 1);
        lines->InsertNextCell(n);
        for (int i = 0; i < n; ++i) {
            const double t = s.t0 + i;
            lines->InsertCellPoint(insertPoint(points, world, x.at(t), y.at(t), t));
            for (std::size_t a = 0; a < names.size(); ++a)
                attrs[a]->InsertNextValue(s.hasTrack(names[a]) ? s.track(names[a]).at(t) : 0.0);
        }
        ids->InsertNextValue(vtkIdType(s.id));
    }
    // Kd-tree cuts as swept surfaces: the cut segment across its cell at every frame.
    vtkNew<vtkCellArray> quads;
    for (const auto& s : list) {
        if (s.kind != solids::SolidKind::KdCell || !s.hasTrack("cut")) continue;
        const int axis = int(std::log2(double(s.id))) % 2;
        const auto &x0 = s.track("x0"), &y0 = s.track("y0"), &x1 = s.track("x1"), &y1 = s.track("y1");
        const auto& cut = s.track("cut");
        vtkIdType prev[2] = {-1, -1};
        for (int t = int(s.t0); t <= int(s.t1); ++t) {
            const double c = cut.at(t);
            vtkIdType p[2];
            if (axis == 0) {
                p[0] = insertPoint(points, world, c, y0.at(t), t);
                p[1] = insertPoint(points, world, c, y1.at(t), t);
            } else {
                p[0] = insertPoint(points, world, x0.at(t), c, t);
                p[1] = insertPoint(points, world, x1.at(t), c, t);
            }
            for (auto& a : attrs) a->InsertNextValue(0.0), a->InsertNextValue(0.0);
            if (prev[0] >= 0) {
                const vtkIdType q[4] = {prev[0], prev[1], p[1], p[0]};
                quads->InsertNextCell(4, q);
                ids->InsertNextValue(vtkIdType(s.id));
            }
            prev[0] = p[0];
            prev[1] = p[1];
        }
    }
    vtkNew<vtkPolyData> pd;
    pd->SetPoints(points);
    pd->SetLines(lines);
    pd->SetPolys(quads);
    pd->GetCellData()->AddArray(ids);
    for (auto& a : attrs) pd->GetPointData()->AddArray(a);
    writePolyData(pd, path);
}

namespace {
/// The part of the line through c along unit d inside [0, W] x [0, H] (Liang-Barsky); false
/// when the line misses the frame.
bool clipLine(const solids::Point2& c, const solids::Point2& d, double W, double H, solids::Point2& a, solids::Point2& b)
{
    double lo = -1e300, hi = 1e300;
    const double p0[2] = {c[0], c[1]}, dd[2] = {d[0], d[1]}, mx[2] = {W, H};
    for (int k = 0; k < 2; ++k) {
        if (std::fabs(dd[k]) < 1e-15) {
            if (p0[k] < 0 || p0[k] > mx[k]) return false;
            continue;
        }
        double s0 = (0 - p0[k]) / dd[k], s1 = (mx[k] - p0[k]) / dd[k];
        if (s0 > s1) std::swap(s0, s1);
        lo = std::max(lo, s0);
        hi = std::min(hi, s1);
    }
    if (lo > hi) return false;
    a = {c[0] + lo * d[0], c[1] + lo * d[1]};
    b = {c[0] + hi * d[0], c[1] + hi * d[1]};
    return true;
}
} // namespace

void writeCuttingSurfacesVtp(const std::vector<solids::CuttingSurface>& lines, int W, int H, int D, const std::string& path,
                             const volume::CubeInfo* world)
{
    vtkNew<vtkPoints> points;
    points->SetDataTypeToDouble();
    vtkNew<vtkCellArray> quads;
    vtkNew<vtkIdTypeArray> ids;
    ids->SetName("line");
    for (std::size_t i = 0; i < lines.size(); ++i) {
        vtkIdType prev[2] = {-1, -1};
        for (int t = 0; t < D; ++t) {
            solids::Point2 c, d, a, b;
            lines[i].at(t, c, d);
            if (!clipLine(c, d, W, H, a, b)) {
                prev[0] = prev[1] = -1;
                continue;
            }
            const vtkIdType p[2] = {insertPoint(points, world, a[0], a[1], t), insertPoint(points, world, b[0], b[1], t)};
            if (prev[0] >= 0) {
                const vtkIdType q[4] = {prev[0], prev[1], p[1], p[0]};
                quads->InsertNextCell(4, q);
                ids->InsertNextValue(vtkIdType(i));
            }
            prev[0] = p[0];
            prev[1] = p[1];
        }
    }
    vtkNew<vtkPolyData> pd;
    pd->SetPoints(points);
    pd->SetPolys(quads);
    pd->GetCellData()->AddArray(ids);
    writePolyData(pd, path);
}

} // namespace cubist::output
