// Writing .vti cubes for ParaView atomically.
#include "detail/loaders.h"
#include "detail/vtk_errors.h"

#include <cubist/core/atomic_file.h>
#include <cubist/core/error.h>
#include <cubist/volume/vdb.h>

#include <vtkCommand.h>
#include <vtkDataArray.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkSmartPointer.h>
#include <vtkXMLImageDataWriter.h>

namespace cubist::volume {

void saveVti(const Cube& cube, const std::string& path, const ProgressFn& progress)
{
    ensureNotAnInput(path, {cube.info.source});
    const auto& i = cube.info;
    if (i.voxelCount() <= 0) throw ValueError(path + ": cube is empty");
    AtomicFile out(path);
    vtkNew<vtkImageData> img;
    img->SetDimensions(i.width, i.height, i.depth);
    img->SetSpacing(i.spacing.x, i.spacing.y, i.spacing.z);
    img->SetOrigin(i.origin.x, i.origin.y, i.origin.z);
    const auto names = cube.fieldNames();
    std::int64_t done = 0;
    const std::int64_t total = std::int64_t(names.size()) * i.depth;
    for (const auto& name : names) {
        const bool vec = cube.fieldType(name) == FieldType::Vec3;
        vtkNew<vtkFloatArray> arr;
        arr->SetName(name.c_str());
        arr->SetNumberOfComponents(vec ? 3 : 1);
        arr->SetNumberOfTuples(i.voxelCount());
        float* dst = arr->GetPointer(0);
        if (vec) {
            auto g = vec3Grid(cube, name);
            auto acc = g->getConstAccessor();
            for (int z = 0; z < i.depth; ++z, ++done) {
                for (int y = 0; y < i.height; ++y)
                    for (int x = 0; x < i.width; ++x) {
                        const auto v = acc.getValue(openvdb::Coord(x, y, z));
                        float* d = dst + 3 * ((std::size_t(z) * i.height + y) * i.width + x);
                        d[0] = v[0];
                        d[1] = v[1];
                        d[2] = v[2];
                    }
                reportProgress(progress, done + 1, total);
            }
        } else {
            auto g = floatGrid(cube, name);
            auto acc = g->getConstAccessor();
            for (int z = 0; z < i.depth; ++z, ++done) {
                for (int y = 0; y < i.height; ++y)
                    for (int x = 0; x < i.width; ++x)
                        dst[(std::size_t(z) * i.height + y) * i.width + x] =
                            acc.getValue(openvdb::Coord(x, y, z));
                reportProgress(progress, done + 1, total);
            }
        }
        img->GetPointData()->AddArray(arr);
        if (name == names.front()) img->GetPointData()->SetActiveScalars(name.c_str());
    }
    vtkNew<vtkXMLImageDataWriter> w;
    w->SetFileName(out.tempPath().c_str());
    w->SetInputData(img);
    w->SetDataModeToAppended();
    w->EncodeAppendedDataOff();
    w->SetCompressorTypeToZLib();
    vtkNew<detail::ErrorCatcher> catcher;
    w->AddObserver(vtkCommand::ErrorEvent, catcher);
    if (w->Write() != 1 || !catcher->message.empty())
        throw IoError(path + ": cannot write .vti (" + detail::firstLine(catcher->message) + ")");
    out.commit();
}

} // namespace cubist::volume
