// SLC volumes, VTK rectilinear and structured grids (.vtr, .vts, legacy .vtk) and binary PLOT3D
// through VTK's readers. Grids are resampled onto an image (vtkResampleToImage, linear), whose
// validity mask (vtkValidPointMask) is kept as a field, and the user is told so. Every file is
// walked by the checks of precheck.h before VTK reads it.
#include "detail/loaders.h"
#include "detail/quiet.h"
#include "detail/vtk_errors.h"
#include "detail/vtk_image.h"

#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/core/memory.h>
#include <cubist/volume/precheck.h>
#include <cubist/volume/vdb.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <vtkBoundingBox.h>
#include <vtkCommand.h>
#include <vtkCompositeDataIterator.h>
#include <vtkCompositeDataSet.h>
#include <vtkDataArray.h>
#include <vtkExecutive.h>
#include <vtkImageData.h>
#include <vtkMultiBlockDataSet.h>
#include <vtkMultiBlockPLOT3DReader.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkRectilinearGrid.h>
#include <vtkRectilinearGridReader.h>
#include <vtkResampleToImage.h>
#include <vtkSLCReader.h>
#include <vtkSmartPointer.h>
#include <vtkStructuredGrid.h>
#include <vtkStructuredGridReader.h>
#include <vtkXMLRectilinearGridReader.h>
#include <vtkXMLStructuredGridReader.h>

namespace cubist::volume::detail {
namespace {

namespace fs = std::filesystem;

constexpr const char* kMask = "vtkValidPointMask";
constexpr const char* kGhost = "vtkGhostType";

std::string lowerExt(const std::string& path)
{
    std::string e = fs::path(path).extension().string();
    std::transform(e.begin(), e.end(), e.begin(), ::tolower);
    return e;
}

std::string dimsText(const std::array<std::int64_t, 3>& d)
{
    return std::to_string(d[0]) + "x" + std::to_string(d[1]) + "x" + std::to_string(d[2]);
}

/// A regular file's size; the checks before (exists, regular) name `what`.
std::uint64_t inputSize(const std::string& path, const std::string& what)
{
    std::error_code ec;
    if (!fs::exists(path, ec)) throw IoError(printable(path) + ": no such file");
    requireRegularFile(path, what);
    const auto n = fs::file_size(path, ec);
    if (ec) throw IoError(printable(path) + ": cannot read its size (" + ec.message() + ")");
    return n;
}

/// Reads a file at any offset, for the checks of precheck.h.
class FileBytes {
public:
    explicit FileBytes(const std::string& path) : mIn(path, std::ios::binary)
    {
        if (!mIn) throw IoError(printable(path) + ": cannot open the file");
    }
    ByteReadFn fn()
    {
        return [this](std::uint64_t off, unsigned char* buf, std::size_t len) -> std::size_t {
            mIn.clear();
            mIn.seekg(std::streamoff(off));
            mIn.read(reinterpret_cast<char*>(buf), std::streamsize(len));
            return std::size_t(std::max<std::streamsize>(mIn.gcount(), 0));
        };
    }

private:
    std::ifstream mIn;
};

/// Runs a VTK algorithm with its errors (and, for readers, warnings) caught, never printed.
/// Returns the first message; empty when it reported none.
std::string runQuietly(vtkAlgorithm* alg, bool warningsToo)
{
    vtkNew<ErrorCatcher> catcher;
    alg->AddObserver(vtkCommand::ErrorEvent, catcher);
    if (warningsToo) alg->AddObserver(vtkCommand::WarningEvent, catcher);
    if (auto* ex = alg->GetExecutive()) ex->AddObserver(vtkCommand::ErrorEvent, catcher);
    {
        MuteStreams quiet;
        alg->Update();
    }
    return catcher->message;
}

void checkScale(const std::string& path, const LoadOptions& opts)
{
    if (opts.scale != 1.0)
        throw ValueError(printable(path) + ": LoadOptions::scale applies to videos and image sequences; volumes "
                                           "load at their own resolution");
}

/// Bytes per point of the point arrays a dataset holds (in VTK's own types).
double arrayBytesPerPoint(vtkDataSet* ds)
{
    double b = 0;
    if (!ds) return b;
    vtkPointData* pd = ds->GetPointData();
    for (int a = 0; a < pd->GetNumberOfArrays(); ++a)
        if (vtkDataArray* arr = pd->GetArray(a))
            b += double(arr->GetNumberOfComponents()) * double(arr->GetDataTypeSize());
    return b;
}

/// Every point of `pts` finite; throws naming the first that is not.
void checkFinitePoints(vtkPoints* pts, const std::string& path, const std::string& what)
{
    if (!pts) throw IoError(printable(path) + ": " + what + " has no points");
    for (vtkIdType i = 0; i < pts->GetNumberOfPoints(); ++i) {
        double p[3];
        pts->GetPoint(i, p);
        if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
            throw ValueError(printable(path) + ": point " + std::to_string(i) + " of " + what +
                             " is not finite (expected finite coordinates)");
    }
}

/// Samples `data` (a grid, or several blocks) onto an image and makes it the cube: the
/// image's points at LoadOptions::resample (default: `own`), over the grid's bounds; flat axes
/// take one point. The note says what was done and how much of the image lies outside.
Cube resampleToCube(vtkDataObject* data, vtkDataSet* first, const std::string& what, std::array<std::int64_t, 3> own,
                    const std::string& path, const LoadOptions& opts)
{
    const std::string file = printable(path);
    vtkBoundingBox box;
    if (auto* ds = vtkDataSet::SafeDownCast(data)) {
        box.AddBounds(ds->GetBounds());
    } else if (auto* cds = vtkCompositeDataSet::SafeDownCast(data)) {
        vtkSmartPointer<vtkCompositeDataIterator> it;
        it.TakeReference(cds->NewIterator());
        for (it->InitTraversal(); !it->IsDoneWithTraversal(); it->GoToNextItem())
            if (auto* b = vtkDataSet::SafeDownCast(it->GetCurrentDataObject())) box.AddBounds(b->GetBounds());
    }
    if (!box.IsValid()) throw IoError(file + ": " + what + " has no points to resample");
    double bounds[6];
    box.GetBounds(bounds);
    const bool given = opts.resample != std::array<int, 3>{0, 0, 0};
    const std::string asked = std::to_string(opts.resample[0]) + "x" + std::to_string(opts.resample[1]) + "x" +
                              std::to_string(opts.resample[2]);
    std::array<std::int64_t, 3> n = own;
    static const char* axis[3] = {"x", "y", "z"};
    for (int a = 0; a < 3; ++a) {
        if (given) {
            if (opts.resample[std::size_t(a)] < 1 || opts.resample[std::size_t(a)] > kMaxVolumeSide)
                throw ValueError(file + ": LoadOptions::resample " + asked + ": each size must be 1 to " +
                                 std::to_string(kMaxVolumeSide) + " image points");
            n[std::size_t(a)] = opts.resample[std::size_t(a)];
        }
        if (!(bounds[2 * a + 1] > bounds[2 * a])) { // a flat grid: one image point along that axis
            if (given && n[std::size_t(a)] != 1)
                throw ValueError(file + ": LoadOptions::resample " + asked + " asks for " + std::to_string(n[std::size_t(a)]) +
                                 " points along " + axis[a] + ", but " + what + " is flat along " + axis[a] +
                                 " (expected 1 there)");
            n[std::size_t(a)] = 1;
        }
    }
    const std::string target = dimsText(n);
    const double points = double(n[0]) * double(n[1]) * double(n[2]);
    // VTK's arrays of the image (each array's type, the mask and ghost bytes), then our grids
    // (a float per component) and the slab being built
    double comps = 0;
    if (first)
        for (int a = 0; a < first->GetPointData()->GetNumberOfArrays(); ++a)
            if (vtkDataArray* arr = first->GetPointData()->GetArray(a)) comps += arr->GetNumberOfComponents();
    checkMemory(points * (arrayBytesPerPoint(first) + 2 + 4 * (comps + 1)) + double(n[0]) * double(n[1]) * 12 * 8,
                file + ": resampling " + what + " onto " + target + " image points");
    vtkNew<vtkResampleToImage> rs;
    rs->SetInputDataObject(data);
    // VTK's own sampling box: the grid's bounds moved inward by 1e-6 of their extent, so that
    // the image's outer points fall inside the grid's boundary cells (on the exact bounds, the
    // points of a curved boundary face are often found in no cell and masked)
    rs->UseInputBoundsOn();
    rs->SetSamplingDimensions(int(n[0]), int(n[1]), int(n[2]));
    if (!runQuietly(rs, false).empty())
        throw IoError(file + ": resampling " + what + " onto " + target + " image points failed (degenerate cells?)");
    vtkImageData* img = rs->GetOutput();
    if (!img || img->GetNumberOfPoints() != vtkIdType(points))
        throw IoError(file + ": resampling " + what + " onto " + target + " image points gave no image");
    double sp[3];
    img->GetSpacing(sp);
    for (int a = 0; a < 3; ++a)
        if (n[std::size_t(a)] == 1) sp[a] = 1; // a flat axis: any positive spacing
    img->SetSpacing(sp);
    vtkDataArray* mask = img->GetPointData()->GetArray(kMask);
    if (!mask) throw IoError(file + ": resampling " + what + " gave no " + kMask);
    vtkIdType outside = 0;
    for (vtkIdType i = 0; i < mask->GetNumberOfTuples(); ++i) outside += mask->GetComponent(i, 0) == 0;
    if (outside == vtkIdType(points))
        throw ValueError(file + ": no point of the " + target + " image lies inside " + what + " (degenerate grid?)");
    if (opts.note) {
        char pct[32];
        std::snprintf(pct, sizeof pct, "%.1f%%", 100.0 * double(outside) / points);
        opts.note(file + ": resampled " + what + " onto " + target + " image points (vtkResampleToImage, linear; " +
                  (outside ? "points outside the domain are masked: " + std::to_string(outside) + " of " +
                                 std::to_string(vtkIdType(points)) + ", " + pct + ", are 0 in every field and in " + kMask
                           : std::string("every point lies inside the domain; ") + kMask + " is 1 everywhere") +
                  ")");
    }
    return imageToCube(img, path, opts, {kMask}, {kGhost});
}

} // namespace

Cube loadSlc(const std::string& path, const LoadOptions& opts)
{
    initOpenVdb();
    silenceLibraryLogs();
    const std::string file = printable(path);
    const std::uint64_t size = inputSize(path, "SLC volume");
    checkScale(path, opts);
    SlcHeader h;
    {
        FileBytes bytes(path);
        h = checkSlcFile(bytes.fn(), size, path);
    }
    const std::string dims = dimsText(h.dims);
    // VTK's bytes, then our grid (a float a voxel) and the slab being built
    checkMemory(h.voxels() * (1 + 4) + double(h.dims[0]) * double(h.dims[1]) * 4 * 8, file + ": a " + dims + " SLC volume");
    vtkNew<vtkSLCReader> r;
    r->SetFileName(path.c_str());
    if (!runQuietly(r, true).empty() || r->GetError())
        throw IoError(file + ": cannot read it as SLC (corrupt or truncated)");
    vtkImageData* img = r->GetOutput();
    int d[3] = {0, 0, 0};
    if (img) img->GetDimensions(d);
    if (!img || d[0] != h.dims[0] || d[1] != h.dims[1] || d[2] != h.dims[2])
        throw IoError(file + ": VTK read no " + dims + " volume from it (corrupt?)");
    return imageToCube(img, path, opts);
}

Cube loadVtkGrid(const std::string& path, const LoadOptions& opts)
{
    initOpenVdb();
    silenceLibraryLogs();
    const std::string file = printable(path);
    const std::uint64_t size = inputSize(path, "VTK grid");
    checkScale(path, opts);
    const std::string ext = lowerExt(path);
    std::array<std::int64_t, 3> dims{};
    bool rect = false;
    double vtkBytes = 0;
    std::string format; // for messages: "legacy VTK STRUCTURED_GRID", "VTK XML RectilinearGrid"
    {
        FileBytes bytes(path);
        if (ext == ".vtk") {
            const LegacyVtkGridHeader h = checkLegacyVtkGrid(bytes.fn(), size, path);
            dims = h.dims;
            rect = h.dataset == "RECTILINEAR_GRID";
            vtkBytes = h.vtkBytes;
            format = "legacy VTK " + h.dataset;
        } else {
            const XmlGridHeader h = checkXmlGrid(bytes.fn(), size, path);
            rect = h.type == "RectilinearGrid";
            if (rect != (ext == ".vtr"))
                throw ValueError(file + ": holds a VTK XML " + h.type + ", but its extension " + ext + " says " +
                                 (ext == ".vtr" ? "RectilinearGrid" : "StructuredGrid") + " (expected the two to agree)");
            dims = h.dims;
            vtkBytes = h.vtkBytes;
            format = "VTK XML " + h.type;
        }
    }
    const std::string what = std::string(rect ? "a rectilinear " : "a curvilinear ") + dimsText(dims) + " grid";
    checkMemory(vtkBytes, file + ": " + what);
    vtkSmartPointer<vtkAlgorithm> reader;
    if (ext == ".vtk" && rect) {
        auto r = vtkSmartPointer<vtkRectilinearGridReader>::New();
        r->SetFileName(path.c_str());
        r->ReadAllScalarsOn();
        r->ReadAllVectorsOn();
        r->ReadAllNormalsOn();
        r->ReadAllTensorsOn();
        r->ReadAllFieldsOn();
        reader = r;
    } else if (ext == ".vtk") {
        auto r = vtkSmartPointer<vtkStructuredGridReader>::New();
        r->SetFileName(path.c_str());
        r->ReadAllScalarsOn();
        r->ReadAllVectorsOn();
        r->ReadAllNormalsOn();
        r->ReadAllTensorsOn();
        r->ReadAllFieldsOn();
        reader = r;
    } else if (rect) {
        auto r = vtkSmartPointer<vtkXMLRectilinearGridReader>::New();
        r->SetFileName(path.c_str());
        reader = r;
    } else {
        auto r = vtkSmartPointer<vtkXMLStructuredGridReader>::New();
        r->SetFileName(path.c_str());
        reader = r;
    }
    if (!runQuietly(reader, true).empty())
        throw IoError(file + ": cannot read it as " + format + " (corrupt, truncated, or its data does not match its header)");
    vtkDataSet* grid = vtkDataSet::SafeDownCast(reader->GetOutputDataObject(0));
    int d[3] = {0, 0, 0};
    if (auto* rg = vtkRectilinearGrid::SafeDownCast(grid)) rg->GetDimensions(d);
    else if (auto* sg = vtkStructuredGrid::SafeDownCast(grid)) sg->GetDimensions(d);
    if (!grid || d[0] != dims[0] || d[1] != dims[1] || d[2] != dims[2])
        throw IoError(file + ": VTK read no " + dimsText(dims) + " grid from it (corrupt?)");
    const vtkIdType points = grid->GetNumberOfPoints();
    if (auto* rg = vtkRectilinearGrid::SafeDownCast(grid)) {
        static const char* axis[3] = {"x", "y", "z"};
        vtkDataArray* c[3] = {rg->GetXCoordinates(), rg->GetYCoordinates(), rg->GetZCoordinates()};
        for (int a = 0; a < 3; ++a) {
            if (!c[a] || c[a]->GetNumberOfTuples() != dims[std::size_t(a)])
                throw IoError(file + ": holds " + std::to_string(c[a] ? c[a]->GetNumberOfTuples() : 0) + " " + axis[a] +
                              " coordinates for its " + std::to_string(dims[std::size_t(a)]) + " points along " + axis[a]);
            for (vtkIdType i = 0; i < c[a]->GetNumberOfTuples(); ++i) {
                const double v = c[a]->GetComponent(i, 0);
                if (!std::isfinite(v))
                    throw ValueError(file + ": " + axis[a] + " coordinate " + std::to_string(i) + " is not finite");
                if (i > 0 && !(v > c[a]->GetComponent(i - 1, 0)))
                    throw ValueError(file + ": " + axis[a] + " coordinates " + std::to_string(i - 1) + " and " + std::to_string(i) +
                                     " are " + std::to_string(c[a]->GetComponent(i - 1, 0)) + " and " + std::to_string(v) +
                                     " (expected increasing coordinates)");
            }
        }
    } else {
        checkFinitePoints(vtkStructuredGrid::SafeDownCast(grid)->GetPoints(), path, what);
    }
    for (int a = 0; a < grid->GetPointData()->GetNumberOfArrays(); ++a)
        if (vtkDataArray* arr = grid->GetPointData()->GetArray(a); arr && arr->GetNumberOfTuples() != points)
            throw IoError(file + ": array '" + printable(arr->GetName() ? arr->GetName() : "scalars") + "' holds " +
                          std::to_string(arr->GetNumberOfTuples()) + " values for the " + std::to_string(points) +
                          " points of its " + dimsText(dims) + " grid");
    return resampleToCube(grid, grid, what, dims, path, opts);
}

Cube loadPlot3d(const std::string& path, const LoadOptions& opts)
{
    initOpenVdb();
    silenceLibraryLogs();
    const std::string file = printable(path);
    if (plot3dSolutionName(path))
        throw ValueError(file + ": a PLOT3D solution (q) file, by its name; name its grid (xyz) file instead, with this "
                                "file beside it or as LoadOptions::plot3dQ");
    const std::uint64_t size = inputSize(path, "PLOT3D grid");
    checkScale(path, opts);
    Plot3dLayout layout;
    {
        FileBytes bytes(path);
        layout = checkPlot3dGrid(bytes.fn(), size, path);
    }
    const std::string q = opts.plot3dQ.empty() ? plot3dSolutionFor(path) : opts.plot3dQ;
    if (q.empty()) {
        const std::string name = fs::path(path).filename().string();
        std::string low = name;
        std::transform(low.begin(), low.end(), low.begin(), ::tolower);
        const auto at = low.rfind("xyz");
        const std::string byName = at != std::string::npos ? name.substr(0, at) + "q" + name.substr(at + 3) : std::string();
        const std::string byStem = fs::path(path).stem().string() + ".q";
        const std::string looked = byName.empty() || byName == byStem ? byStem : byName + " or " + byStem;
        throw IoError(file + ": no PLOT3D solution (q) file beside it (looked for " + printable(looked) +
                      "; name it with LoadOptions::plot3dQ)");
    }
    std::error_code ec;
    if (!fs::exists(q, ec)) throw IoError(printable(q) + ": no such file (the PLOT3D solution of " + file + ")");
    const std::uint64_t qSize = inputSize(q, "PLOT3D solution");
    {
        FileBytes bytes(q);
        checkPlot3dSolution(layout, bytes.fn(), qSize, q, path);
    }
    // VTK's arrays as floats of the file's precision: coordinates, the five q values, the
    // derived temperature, pressure and velocity, IBLANK; then the resampled image's
    const double points = layout.points();
    const std::string what = layout.blocks.size() == 1
                                 ? "a curvilinear " + dimsText(layout.blocks[0]) + " grid"
                                 : "a curvilinear grid of " + std::to_string(layout.blocks.size()) + " blocks (" +
                                       std::to_string(std::int64_t(points)) + " points)";
    checkMemory(points * (3 + 5 + 5 + 1) * layout.precision, file + ": " + what + " (PLOT3D)");
    vtkNew<vtkMultiBlockPLOT3DReader> r;
    r->SetXYZFileName(path.c_str());
    r->SetQFileName(q.c_str());
    r->AutoDetectFormatOn();
    r->AddFunction(120); // temperature
    r->AddFunction(110); // pressure
    r->AddFunction(200); // velocity
    if (!runQuietly(r, true).empty())
        throw IoError(file + ": cannot read it as PLOT3D with " + printable(q) + " (corrupt, truncated, or not a pair)");
    vtkMultiBlockDataSet* mb = r->GetOutput();
    if (!mb || mb->GetNumberOfBlocks() != layout.blocks.size())
        throw IoError(file + ": VTK read " + std::to_string(mb ? mb->GetNumberOfBlocks() : 0) + " blocks from it (expected " +
                      std::to_string(layout.blocks.size()) + ")");
    std::array<std::int64_t, 3> own{1, 1, 1};
    for (unsigned b = 0; b < mb->GetNumberOfBlocks(); ++b) {
        auto* sg = vtkStructuredGrid::SafeDownCast(mb->GetBlock(b));
        int d[3] = {0, 0, 0};
        if (sg) sg->GetDimensions(d);
        const auto& want = layout.blocks[b];
        if (!sg || d[0] != want[0] || d[1] != want[1] || d[2] != want[2])
            throw IoError(file + ": VTK read no " + dimsText(want) + " grid as block " + std::to_string(b) + " (corrupt?)");
        checkFinitePoints(sg->GetPoints(), path, "block " + std::to_string(b));
        for (int a = 0; a < 3; ++a) own[std::size_t(a)] = std::max<std::int64_t>(own[std::size_t(a)], d[a]);
    }
    vtkDataObject* data = mb->GetNumberOfBlocks() == 1 ? mb->GetBlock(0) : static_cast<vtkDataObject*>(mb);
    return resampleToCube(data, vtkDataSet::SafeDownCast(mb->GetBlock(0)), what, own, path, opts);
}

} // namespace cubist::volume::detail
