#include <cubist/core/atomic_file.h>
#include <cubist/core/error.h>
#include <cubist/output/solids_vtp.h>

#include <cmath>
#include <vtkCellArray.h>
#include <vtkDoubleArray.h>
#include <vtkIdTypeArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkCellData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkXMLPolyDataWriter.h>

namespace cubist::output {

void writeSolidsVtp(const std::vector<solids::Solid>& list, const std::string& path)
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
            lines->InsertCellPoint(points->InsertNextPoint(x.at(t), y.at(t), t));
            for (std::size_t a = 0; a < names.size(); ++a)
                attrs[a]->InsertNextValue(s.hasTrack(names[a]) ? s.track(names[a]).at(t) : 0.0);
        }
        ids->InsertNextValue(vtkIdType(s.id));
    }
    vtkNew<vtkPolyData> pd;
    pd->SetPoints(points);
    pd->SetLines(lines);
    pd->GetCellData()->AddArray(ids);
    for (auto& a : attrs) pd->GetPointData()->AddArray(a);
    AtomicFile out(path);
    vtkNew<vtkXMLPolyDataWriter> w;
    w->SetFileName(out.tempPath().c_str());
    w->SetInputData(pd);
    w->SetDataModeToAppended();
    w->EncodeAppendedDataOff();
    w->SetCompressorTypeToZLib();
    if (w->Write() != 1) throw IoError(path + ": cannot write .vtp");
    out.commit();
}

} // namespace cubist::output
