// Scientific volumes through VTK's readers (.vti, legacy .vtk structured points, .mha/.mhd,
// .nrrd/.nhdr), and .vti output for ParaView.
#include "detail/loaders.h"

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

/// Collects the first error a VTK algorithm reports instead of letting it print.
class ErrorCatcher : public vtkCommand {
public:
    static ErrorCatcher* New() { return new ErrorCatcher; }
    void Execute(vtkObject*, unsigned long, void* data) override
    {
        if (message.empty() && data) message = static_cast<const char*>(data);
    }
    std::string message;
};

std::string lowerExt(const std::string& path)
{
    std::string e = std::filesystem::path(path).extension().string();
    std::transform(e.begin(), e.end(), e.begin(), ::tolower);
    return e;
}

std::string firstLine(std::string s)
{
    s.erase(std::remove(s.begin(), s.end(), '\r'), s.end());
    std::replace(s.begin(), s.end(), '\n', ' ');
    return s.size() > 200 ? s.substr(0, 200) + "..." : s;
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
    vtkNew<ErrorCatcher> catcher;
    reader->AddObserver(vtkCommand::ErrorEvent, catcher);
    reader->AddObserver(vtkCommand::WarningEvent, catcher);
    if (auto* ex = reader->GetExecutive()) ex->AddObserver(vtkCommand::ErrorEvent, catcher);
    reader->Update();
    vtkImageData* img = vtkImageData::SafeDownCast(reader->GetOutputDataObject(0));
    if (!catcher->message.empty() && (!img || img->GetNumberOfPoints() == 0))
        throw IoError(path + ": cannot read (" + firstLine(catcher->message) + ")");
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
    vtkNew<ErrorCatcher> catcher;
    w->AddObserver(vtkCommand::ErrorEvent, catcher);
    if (w->Write() != 1 || !catcher->message.empty())
        throw IoError(path + ": cannot write .vti (" + firstLine(catcher->message) + ")");
    out.commit();
}

} // namespace cubist::volume
