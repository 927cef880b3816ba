// Scientific volumes through VTK's readers (.vti, legacy .vtk structured points, .mha/.mhd,
// .nrrd/.nhdr), and .vti output for ParaView.
#include "detail/loaders.h"
#include "detail/vtk_errors.h"

#include <cubist/core/atomic_file.h>
#include <cubist/core/error.h>
#include <cubist/volume/vdb.h>

#include <algorithm>
#include <filesystem>
#include <vtkCommand.h>
#include <vtkDataArray.h>
#include <vtkExecutive.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkMetaImageReader.h>
#include <vtkNew.h>
#include <vtkNrrdReader.h>
#include <vtkPointData.h>
#include <vtkSmartPointer.h>
#include <vtkStructuredPoints.h>
#include <vtkStructuredPointsReader.h>
#include <vtkXMLImageDataReader.h>
#include <vtkXMLImageDataWriter.h>

namespace cubist::volume {
namespace {

std::string lowerExt(const std::string& path)
{
    std::string e = std::filesystem::path(path).extension().string();
    std::transform(e.begin(), e.end(), e.begin(), ::tolower);
    return e;
}

} // namespace

namespace detail {

Cube loadVtkImage(const std::string& path, const LoadOptions& opts)
{
    initOpenVdb();
    if (!std::filesystem::exists(path)) throw IoError(path + ": no such file");
    if (opts.scale != 1.0)
        throw ValueError(path + ": --scale applies to videos and image sequences; volumes "
                                "load at their own resolution");
    const std::string ext = lowerExt(path);
    vtkSmartPointer<vtkAlgorithm> reader;
    if (ext == ".vti") {
        auto r = vtkSmartPointer<vtkXMLImageDataReader>::New();
        r->SetFileName(path.c_str());
        reader = r;
    } else if (ext == ".vtk") {
        auto r = vtkSmartPointer<vtkStructuredPointsReader>::New();
        r->SetFileName(path.c_str());
        r->ReadAllScalarsOn();
        r->ReadAllVectorsOn();
        reader = r;
    } else if (ext == ".mha" || ext == ".mhd") {
        auto r = vtkSmartPointer<vtkMetaImageReader>::New();
        r->SetFileName(path.c_str());
        reader = r;
    } else if (ext == ".nrrd" || ext == ".nhdr") {
        auto r = vtkSmartPointer<vtkNrrdReader>::New();
        r->SetFileName(path.c_str());
        reader = r;
    } else {
        throw ValueError(path + ": extension " + ext +
                         " is not a VTK image format (.vti .vtk .mha .mhd .nrrd .nhdr)");
    }
    vtkNew<detail::ErrorCatcher> catcher;
    reader->AddObserver(vtkCommand::ErrorEvent, catcher);
    reader->AddObserver(vtkCommand::WarningEvent, catcher);
    if (auto* ex = reader->GetExecutive()) ex->AddObserver(vtkCommand::ErrorEvent, catcher);
    reader->Update();
    vtkImageData* img = vtkImageData::SafeDownCast(reader->GetOutputDataObject(0));
    if (!catcher->message.empty() && (!img || img->GetNumberOfPoints() == 0))
        throw IoError(path + ": cannot read (" + detail::firstLine(catcher->message) + ")");
    if (!img || img->GetNumberOfPoints() == 0)
        throw IoError(path + ": holds no image data (expected structured points / image data)");
    int dims[3];
    img->GetDimensions(dims);
    double sp[3], org[3];
    img->GetSpacing(sp);
    img->GetOrigin(org);
    vtkPointData* pd = img->GetPointData();
    std::vector<vtkDataArray*> arrays;
    for (int a = 0; a < pd->GetNumberOfArrays(); ++a) {
        vtkDataArray* arr = pd->GetArray(a);
        if (!arr) continue;
        const std::string name = arr->GetName() ? arr->GetName() : "scalars";
        const bool wanted = opts.fields.empty() ||
                            std::find(opts.fields.begin(), opts.fields.end(), name) != opts.fields.end();
        if (!wanted) continue;
        const int nc = arr->GetNumberOfComponents();
        if (nc != 1 && nc != 3) {
            if (!opts.fields.empty())
                throw ValueError(path + ": array '" + name + "' has " + std::to_string(nc) +
                                 " components; expected 1 or 3");
            continue;
        }
        arrays.push_back(arr);
    }
    for (const auto& f : opts.fields) {
        bool found = false;
        for (auto* a : arrays) found |= (a->GetName() ? a->GetName() : "scalars") == f;
        if (!found) {
            std::string names;
            for (int a = 0; a < pd->GetNumberOfArrays(); ++a)
                names += std::string(names.empty() ? "" : ", ") +
                         (pd->GetArrayName(a) ? pd->GetArrayName(a) : "scalars");
            throw ValueError(path + ": no point array '" + f + "' (arrays: " + names + ")");
        }
    }
    if (arrays.empty())
        throw ValueError(path + ": no point array with 1 or 3 components (cell data is not read)");
    const auto [z0, z1] = selectFrames(opts.frames, dims[2], path);
    Cube cube;
    cube.info.kind = "volume";
    cube.info.width = dims[0];
    cube.info.height = dims[1];
    cube.info.depth = z1 - z0 + 1;
    cube.info.firstFrame = z0;
    cube.info.sourceFrames = dims[2];
    cube.info.source = path;
    cube.info.spacing = {sp[0], sp[1], sp[2]};
    cube.info.origin = {org[0], org[1], org[2] + z0 * sp[2]};
    if (sp[0] <= 0 || sp[1] <= 0 || sp[2] <= 0)
        throw ValueError(path + ": spacing " + std::to_string(sp[0]) + "," + std::to_string(sp[1]) +
                         "," + std::to_string(sp[2]) + " is not positive");
    auto xf = cubeTransform(cube.info);
    const std::size_t slice = std::size_t(dims[0]) * dims[1];
    for (auto* arr : arrays) {
        const int nc = arr->GetNumberOfComponents();
        SlabBuilder b(dims[0], dims[1], nc, arr->GetName() ? arr->GetName() : "scalars", path);
        std::vector<float> buf(slice * nc);
        for (int z = z0; z <= z1; ++z) {
            const vtkIdType base = vtkIdType(z) * vtkIdType(slice);
            for (std::size_t i = 0; i < slice; ++i)
                for (int c = 0; c < nc; ++c)
                    buf[i * nc + c] = float(arr->GetComponent(base + vtkIdType(i), c));
            b.addSlice(buf.data());
        }
        auto g = b.finish();
        g->setTransform(xf);
        setGrid(cube, g);
    }
    return cube;
}

} // namespace detail

} // namespace cubist::volume
