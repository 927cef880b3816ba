// Scientific volumes through VTK's readers (.vti, legacy .vtk structured points, .mha/.mhd,
// .nrrd/.nhdr), and .vti output for ParaView.
#include "detail/loaders.h"
#include "detail/quiet.h"
#include "detail/vtk_image.h"
#include "detail/vtk_errors.h"

#include <cubist/core/atomic_file.h>
#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/core/memory.h>
#include <cubist/volume/precheck.h>
#include <cubist/volume/vdb.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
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

/// The first `cap` bytes of a regular file (a header), or fewer when the file is shorter.
std::string readHead(const std::string& path, std::size_t cap)
{
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(printable(path) + ": cannot open the file");
    std::string text(cap, '\0');
    in.read(text.data(), std::streamsize(cap));
    text.resize(std::size_t(std::max<std::streamsize>(in.gcount(), 0)));
    return text;
}

std::uint64_t regularFileSize(const std::string& path, const std::string& what, const std::string& of)
{
    std::error_code ec;
    if (!std::filesystem::exists(path, ec))
        throw IoError(printable(path) + ": no such file (the " + what + " of " + printable(of) + ")");
    requireRegularFile(path, what);
    const auto n = std::filesystem::file_size(path, ec);
    if (ec) throw IoError(printable(path) + ": cannot read its size (" + ec.message() + ")");
    return n;
}

std::string beside(const std::string& header, const std::string& name)
{
    const std::filesystem::path p(name);
    return p.is_absolute() ? name : (std::filesystem::path(header).parent_path() / p).string();
}

std::string dimsText(const std::vector<std::int64_t>& d)
{
    std::string s;
    for (std::size_t i = 0; i < d.size(); ++i) s += (i ? "x" : "") + std::to_string(d[i]);
    return s;
}

/// What a VTK image header declares, checked against the file (and its data file) before VTK
/// reads it: the sizes and the bytes VTK's own arrays will take per voxel.
struct Declared {
    std::vector<std::int64_t> dims;
    double voxels = 0;
    double vtkBytesPerVoxel = 0;
};

Declared precheck(const std::string& path, const std::string& ext)
{
    std::error_code ec;
    const std::uint64_t fileSize = std::filesystem::file_size(path, ec);
    if (ec) throw IoError(printable(path) + ": cannot read its size (" + ec.message() + ")");
    const std::string head = readHead(path, kMaxHeaderBytes);
    Declared d;
    if (ext == ".mha" || ext == ".mhd") {
        const MetaImageHeader h = parseMetaImageHeader(head, path);
        if (h.local()) {
            checkMetaImageData(h, path, fileSize - std::min<std::uint64_t>(fileSize, h.headerBytes), path);
        } else {
            const std::string data = beside(path, h.dataFile);
            checkMetaImageData(h, path, regularFileSize(data, "MetaImage data", path), data);
        }
        d.dims.assign(h.dims.begin(), h.dims.begin() + h.ndims);
        d.voxels = h.voxels();
        d.vtkBytesPerVoxel = double(h.elementBytes) * h.channels;
    } else if (ext == ".vtk") {
        const LegacyVtkHeader h = checkLegacyVtkHeader(head, path, fileSize);
        d.dims.assign(h.dims.begin(), h.dims.end());
        d.voxels = h.voxels();
        d.vtkBytesPerVoxel = 12; // arrays not declared yet: a 3-component float
    } else if (ext == ".nrrd" || ext == ".nhdr") {
        const NrrdHeader h = parseNrrdHeader(head, path);
        if (h.dataFile.empty()) {
            checkNrrdData(h, path, fileSize - std::min<std::uint64_t>(fileSize, h.headerBytes), path);
        } else {
            const std::string data = beside(path, h.dataFile);
            checkNrrdData(h, path, regularFileSize(data, "NRRD data", path), data);
        }
        d.dims = h.sizes;
        d.voxels = h.samples();
        d.vtkBytesPerVoxel = h.typeBytes;
    } else {
        const auto dims = checkVtiHeader(head, path);
        d.dims.assign(dims.begin(), dims.end());
        d.voxels = double(dims[0]) * double(dims[1]) * double(dims[2]);
        d.vtkBytesPerVoxel = 12;
    }
    return d;
}

} // namespace

namespace detail {

Cube imageToCube(vtkImageData* img, const std::string& path, const LoadOptions& opts,
                 const std::vector<std::string>& always, const std::vector<std::string>& skip)
{
    const std::string file = printable(path);
    int dims[3];
    img->GetDimensions(dims);
    const vtkIdType points = img->GetNumberOfPoints();
    for (int a = 0; a < img->GetPointData()->GetNumberOfArrays(); ++a)
        if (vtkDataArray* arr = img->GetPointData()->GetArray(a); arr && arr->GetNumberOfTuples() != points)
            throw IoError(file + ": array '" + printable(arr->GetName() ? arr->GetName() : "scalars") + "' holds " +
                          std::to_string(arr->GetNumberOfTuples()) + " values for the " + std::to_string(dims[0]) +
                          "x" + std::to_string(dims[1]) + "x" + std::to_string(dims[2]) + " = " +
                          std::to_string(points) + " points declared");
    double sp[3], org[3];
    img->GetSpacing(sp);
    img->GetOrigin(org);
    vtkPointData* pd = img->GetPointData();
    auto listed = [](const std::vector<std::string>& v, const std::string& n) {
        return std::find(v.begin(), v.end(), n) != v.end();
    };
    std::vector<vtkDataArray*> arrays;
    for (int a = 0; a < pd->GetNumberOfArrays(); ++a) {
        vtkDataArray* arr = pd->GetArray(a);
        if (!arr) continue;
        const std::string name = arr->GetName() ? arr->GetName() : "scalars";
        if (listed(skip, name)) continue;
        const bool wanted = opts.fields.empty() || listed(opts.fields, name) || listed(always, name);
        if (!wanted) continue;
        const int nc = arr->GetNumberOfComponents();
        if (nc != 1 && nc != 3) {
            if (!opts.fields.empty())
                throw ValueError(file + ": array '" + printable(name) + "' has " + std::to_string(nc) +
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
                if (!listed(skip, pd->GetArrayName(a) ? pd->GetArrayName(a) : "scalars"))
                    names += std::string(names.empty() ? "" : ", ") +
                             (pd->GetArrayName(a) ? pd->GetArrayName(a) : "scalars");
            throw ValueError(file + ": no point array '" + printable(f) + "' (arrays: " + printable(names) + ")");
        }
    }
    bool data = false; // an array beyond the ones always kept (a validity mask)
    for (auto* a : arrays) data |= !listed(always, a->GetName() ? a->GetName() : "scalars");
    if (!data)
        throw ValueError(file + ": no point array with 1 or 3 components (cell data is not read)");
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
        throw ValueError(file + ": spacing " + std::to_string(sp[0]) + "," + std::to_string(sp[1]) +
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

Cube loadVtkImage(const std::string& path, const LoadOptions& opts)
{
    initOpenVdb();
    silenceLibraryLogs();
    const std::string file = printable(path);
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw IoError(file + ": no such file");
    requireRegularFile(path, "volume");
    if (opts.scale != 1.0)
        throw ValueError(file + ": LoadOptions::scale applies to videos and image sequences; volumes "
                                "load at their own resolution");
    const std::string ext = lowerExt(path);
    if (ext != ".vti" && ext != ".vtk" && ext != ".mha" && ext != ".mhd" && ext != ".nrrd" && ext != ".nhdr")
        throw ValueError(file + ": extension " + printable(ext) +
                         " is not a VTK image format (.vti .vtk .mha .mhd .nrrd .nhdr)");
    // The header is believed only once it is checked against the bytes there: VTK's readers
    // trust it (MetaImage with NDims = 9 aborts inside VTK, a 1000^3 header over 64 bytes
    // gives a 1000^3 volume).
    const Declared declared = precheck(path, ext);
    // VTK's arrays, then our grid (a float per component) and the slab being built
    checkMemory(declared.voxels * (declared.vtkBytesPerVoxel + 12) +
                    double(declared.dims[0]) * (declared.dims.size() > 1 ? double(declared.dims[1]) : 1.0) * 12 * 8,
                file + ": a " + dimsText(declared.dims) + " volume");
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
    } else {
        auto r = vtkSmartPointer<vtkNrrdReader>::New();
        r->SetFileName(path.c_str());
        reader = r;
    }
    vtkNew<detail::ErrorCatcher> catcher;
    reader->AddObserver(vtkCommand::ErrorEvent, catcher);
    reader->AddObserver(vtkCommand::WarningEvent, catcher);
    if (auto* ex = reader->GetExecutive()) ex->AddObserver(vtkCommand::ErrorEvent, catcher);
    {
        MuteStreams quiet; // MetaIO prints to std::cerr itself
        reader->Update();
    }
    vtkImageData* img = vtkImageData::SafeDownCast(reader->GetOutputDataObject(0));
    // VTK's own words stay out of the message: a reader that reports an error or a warning
    // (a short read, a declared size that does not match) has not read what the file says.
    if (!catcher->message.empty())
        throw IoError(file + ": cannot read it as " + ext +
                      " (corrupt, truncated, or its data does not match its header)");
    if (!img || img->GetNumberOfPoints() == 0)
        throw IoError(file + ": holds no image data (expected structured points / image data)");
    int dims[3];
    img->GetDimensions(dims);
    const vtkIdType points = img->GetNumberOfPoints();
    if (double(points) > declared.voxels)
        throw IoError(file + ": holds " + std::to_string(points) + " points, more than the " +
                      dimsText(declared.dims) + " its header declares");
    return imageToCube(img, path, opts);
}

} // namespace detail

} // namespace cubist::volume
