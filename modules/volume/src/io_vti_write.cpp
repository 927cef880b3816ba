// Writing .vti cubes for ParaView atomically.
#include "detail/checked_file.h"
#include "detail/loaders.h"
#include "detail/vtk_errors.h"

#include <cubist/core/atomic_file.h>
#include <cubist/core/error.h>
#include <cubist/core/text.h>
#include <cubist/volume/vdb.h>

#include <cerrno>
#include <cstring>
#include <ostream>
#include <vtkCommand.h>
#include <vtkErrorCode.h>
#include <vtkExecutive.h>
#include <vtkDataArray.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkPointData.h>
#include <vtkSmartPointer.h>
#include <vtkXMLImageDataWriter.h>

namespace cubist::volume {
namespace {

/// vtkXMLImageDataWriter onto our own stream: vtkXMLWriter::Write() returns 1 whatever
/// happened, and the error code it leaves after a full disk is whatever errno held when it
/// looked (ENOSPC or ENOENT), so the bytes go through a buffer that keeps the real reason.
class CheckedVtiWriter : public vtkXMLImageDataWriter {
public:
    static CheckedVtiWriter* New();
    vtkTypeMacro(CheckedVtiWriter, vtkXMLImageDataWriter);
    /// The stream to write to: vtkXMLWriter::OpenStream() rewinds a stream it was given
    /// instead of opening FileName (which must still be set, and is removed on a failure).
    void setStream(std::ostream* os) { this->Stream = os; }
};
vtkStandardNewMacro(CheckedVtiWriter);

} // namespace

void saveVti(const Cube& cube, const std::string& path, const ProgressFn& progress)
{
    ensureNotAnInput(path, {cube.info.source});
    const auto& i = cube.info;
    if (i.voxelCount() <= 0) throw ValueError(printable(path) + ": cube is empty");
    AtomicFile out(path);
    vtkNew<vtkImageData> img;
    img->SetDimensions(i.width, i.height, i.depth);
    img->SetSpacing(i.spacing.x, i.spacing.y, i.spacing.z);
    if (i.turned()) { // world = origin + D (spacing * index): D's column a is world axis axes[a]
        const Vec3 o = i.toWorld({0, 0, 0});
        img->SetOrigin(o.x, o.y, o.z);
        double d[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
        for (int a = 0; a < 3; ++a) d[3 * i.axes[a] + a] = 1;
        img->SetDirectionMatrix(d);
    } else {
        img->SetOrigin(i.origin.x, i.origin.y, i.origin.z);
    }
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
    detail::CheckedFileBuf buf(out.tempPath());
    std::ostream os(&buf);
    vtkNew<CheckedVtiWriter> w;
    w->setStream(&os);
    w->SetFileName(out.tempPath().c_str()); // required, and removed by VTK on a failure
    w->SetInputData(img);
    w->SetDataModeToAppended();
    w->EncodeAppendedDataOff();
    w->SetCompressorTypeToZLib();
    // Errors and warnings of the writer and of its executive are caught, never printed: the
    // executive reports a failed write on stderr itself unless observed.
    vtkNew<detail::ErrorCatcher> catcher, quiet;
    w->AddObserver(vtkCommand::ErrorEvent, catcher);
    w->AddObserver(vtkCommand::WarningEvent, quiet);
    w->GetExecutive()->AddObserver(vtkCommand::ErrorEvent, quiet);
    w->GetExecutive()->AddObserver(vtkCommand::WarningEvent, quiet);
    w->Write();
    w->setStream(nullptr);
    os.flush();
    const int err = buf.finish();
    if (err != 0) throw IoError(printable(path) + ": cannot write (" + std::strerror(err) + ")");
    if (!os || w->GetErrorCode() != vtkErrorCode::NoError || !catcher->message.empty())
        throw IoError(printable(path) + ": cannot write .vti (the VTK XML writer failed)");
    out.commit();
}

} // namespace cubist::volume
