#pragma once
// What a file's header declares, checked before a third-party reader (VTK, OpenVDB) believes
// it: counts and sizes capped and matched against the bytes the file really holds, so that a
// header that lies gives one error line instead of a crash, a runaway allocation or a wrong
// volume. The checks are pure (no file access, no global state): the loaders call them on the
// bytes they read, and the fuzzers on arbitrary bytes. Each throws ValueError naming `name`
// (the file), the value declared and what was expected.
#include <cubist/volume/io.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace cubist::volume {

/// Voxels along one axis (frames included) that any header or metadata may declare.
constexpr std::int64_t kMaxVolumeSide = std::int64_t(1) << 20;
/// Largest text header read: MetaImage, NRRD, legacy VTK (and the start of a .vti).
constexpr std::size_t kMaxHeaderBytes = std::size_t(1) << 20;
/// Components of one voxel a volume header may declare.
constexpr int kMaxChannels = 16;

// ---- MetaImage (.mhd, .mha) ----

struct MetaImageHeader {
    int ndims = 0;
    std::array<std::int64_t, 3> dims{1, 1, 1};
    std::string elementType; ///< MET_UCHAR, MET_FLOAT, ...
    int elementBytes = 0;
    int channels = 1;
    std::int64_t headerSize = 0; ///< bytes skipped in a data file; -1: the data ends the file
    std::string dataFile;        ///< "LOCAL" or a file name (relative to the header's folder)
    std::size_t headerBytes = 0; ///< the header text, through the ElementDataFile line
    bool binary = true, compressed = false;
    std::uint64_t compressedBytes = 0; ///< CompressedDataSize, 0 when not given
    double voxels() const { return double(dims[0]) * double(dims[1]) * double(dims[2]); }
    /// voxels x channels x element bytes, in double so that no product of sizes can wrap.
    double dataBytes() const { return voxels() * channels * elementBytes; }
    bool local() const { return dataFile == "LOCAL"; }
};

/// Parses a MetaImage header: `text` is the header, or the start of a .mha (anything after the
/// ElementDataFile line is data and ignored). Checks NDims in 1..3, as many DimSize values,
/// each in 1..kMaxVolumeSide, a known ElementType, ElementNumberOfChannels in 1..kMaxChannels,
/// HeaderSize -1 or positive, the element spacing, size and offset counts, and a single data
/// file (LIST and file patterns are refused).
MetaImageHeader parseMetaImageHeader(const std::string& text, const std::string& name);

/// Checks that the data the header declares is what `dataName` holds: `available` is the
/// bytes after the header for LOCAL data, else the data file's size. Uncompressed binary data
/// must match exactly (after HeaderSize bytes); compressed or ASCII data must be plausible.
void checkMetaImageData(const MetaImageHeader&, const std::string& name, std::uint64_t available,
                        const std::string& dataName);

/// parseMetaImageHeader then checkMetaImageData (dataName: `name`).
MetaImageHeader checkMetaImageHeader(const std::string& headerText, const std::string& name,
                                     std::uint64_t dataBytesAvailable);

// ---- legacy VTK (.vtk structured points) ----

struct LegacyVtkHeader {
    std::array<std::int64_t, 3> dims{0, 0, 0};
    std::int64_t points = -1; ///< POINT_DATA count, -1 when the header has none
    bool binary = false;
    double voxels() const { return double(dims[0]) * double(dims[1]) * double(dims[2]); }
};

/// The header of a legacy VTK file (the start of it: the lines up to POINT_DATA): DATASET
/// STRUCTURED_POINTS, DIMENSIONS in 1..kMaxVolumeSide, POINT_DATA equal to their product and
/// no more points than the file has bytes.
LegacyVtkHeader checkLegacyVtkHeader(const std::string& text, const std::string& name, std::uint64_t fileSize);

// ---- NRRD (.nrrd, .nhdr) ----

struct NrrdHeader {
    std::vector<std::int64_t> sizes;
    std::string type;       ///< as written ("float", "unsigned char", ...)
    int typeBytes = 0;
    std::string encoding;   ///< "raw" or "ascii" (others are refused)
    std::string dataFile;   ///< empty: attached (the data follows the header)
    std::size_t headerBytes = 0; ///< through the blank line that ends an attached header
    double samples() const;
};

/// The header of a NRRD file: NRRD magic, dimension 1..4, as many sizes each in
/// 1..kMaxVolumeSide, a known type, raw or ascii encoding.
NrrdHeader parseNrrdHeader(const std::string& text, const std::string& name);
/// `available`: bytes after an attached header, or the detached data file's size.
void checkNrrdData(const NrrdHeader&, const std::string& name, std::uint64_t available, const std::string& dataName);

// ---- VTK XML image data (.vti) ----

/// The WholeExtent of a .vti (from the start of the file): three axes each of 1..kMaxVolumeSide
/// points. Returns the point counts.
std::array<std::int64_t, 3> checkVtiHeader(const std::string& text, const std::string& name);

// ---- raw samples ----

/// Bytes of one sample of a raw type ("float32", "uint16be", ...); throws ValueError naming
/// `name` for an unknown type.
int rawTypeBytes(const std::string& type, const std::string& name);

/// A raw layout against the file: three sizes in 1..kMaxVolumeSide, a known type, a header of
/// 0 or more bytes, and header + product x sample bytes equal to `fileSize` (the message says
/// what the file holds and what the layout needs). Checked arithmetic: nothing wraps.
void checkRawLayout(const RawLayout&, std::uint64_t fileSize, const std::string& name);

// ---- OpenVDB (.vdb) ----

struct VdbHeaderInfo {
    std::uint32_t fileVersion = 0, libraryMajor = 0, libraryMinor = 0;
    std::int64_t gridCount = 0;
    std::vector<std::string> gridNames, gridTypes;
};

/// Reads `len` bytes at `offset` of the file into `buf`; returns how many it could (fewer at
/// the end of the file).
using VdbReadFn = std::function<std::size_t(std::uint64_t offset, unsigned char* buf, std::size_t len)>;

/// Walks a .vdb's structure as OpenVDB would read it, bounding every count and length by the
/// bytes the file holds: magic 0x56444220, a file format version OpenVDB reads, the
/// library version, the grid-offsets flag, the UUID, the file metadata (count, each name,
/// type name and value size), the grid count, and each grid's descriptor (names, the offsets
/// of its data within the file, in order) and its own metadata and transform type. Pure with
/// `read` reading from memory; the loader gives a reader of the file.
VdbHeaderInfo checkVdbHeader(const VdbReadFn& read, std::uint64_t fileSize, const std::string& name);

/// The same over the first `n` bytes of a file of `fileSize` bytes; parts of the file at or
/// beyond `n` (when n < fileSize) are taken as unread, not as missing: their descriptors are
/// not checked. With n == fileSize every part is checked.
VdbHeaderInfo checkVdbHeader(const unsigned char* bytes, std::size_t n, std::uint64_t fileSize,
                             const std::string& name);

// ---- byte access for the checks that walk a whole file ----

/// Reads `len` bytes at `offset` into `buf`; returns how many it could (fewer at the end).
/// The same as VdbReadFn: the walks below read through it, the loaders from the file.
using ByteReadFn = VdbReadFn;

/// A ByteReadFn over `n` bytes in memory (for tests and fuzzers).
ByteReadFn memoryReader(const unsigned char* bytes, std::size_t n);

// ---- SLC (.slc) ----

struct SlcHeader {
    std::array<std::int64_t, 3> dims{0, 0, 0};
    int bits = 0;
    std::array<double, 3> spacing{1, 1, 1};
    int compression = 0; ///< 0: none, 1: run-length encoded slices
    std::int64_t iconWidth = 0, iconHeight = 0;
    std::uint64_t dataOffset = 0; ///< the first slice's first byte
    double voxels() const { return double(dims[0]) * double(dims[1]) * double(dims[2]); }
};

/// The whole of an SLC file as VTK's vtkSLCReader reads it (it trusts every field and decodes
/// run-length data without bounds): magic 11111, three sizes each of 1..kMaxVolumeSide with a
/// slice of fewer than 2^31 voxels, 8 bits per voxel (the only depth it reads), positive
/// finite spacing, compression 0 or 1, an icon of 1x1 or more that the file holds, then every
/// slice: raw slices need their bytes; each run-length slice needs its declared bytes, runs
/// that stay inside them and end with a zero count, and exactly one slice of voxels decoded.
SlcHeader checkSlcFile(const ByteReadFn& read, std::uint64_t fileSize, const std::string& name);

// ---- legacy VTK rectilinear and structured grids (.vtk) ----

/// The DATASET type a legacy VTK file's start names, upper case ("STRUCTURED_POINTS",
/// "RECTILINEAR_GRID", ...); empty when `head` is not a legacy VTK header with a DATASET line.
std::string legacyVtkDataset(const std::string& head);

struct LegacyVtkGridHeader {
    std::string dataset; ///< RECTILINEAR_GRID or STRUCTURED_GRID
    std::array<std::int64_t, 3> dims{0, 0, 0};
    bool binary = false;
    double points() const { return double(dims[0]) * double(dims[1]) * double(dims[2]); }
    /// Bytes VTK's arrays take for what the file declares (coordinates or points, every
    /// attribute and field array), as counted by the walk.
    double vtkBytes = 0;
};

/// Walks a legacy RECTILINEAR_GRID or STRUCTURED_GRID file as VTK's readers read it, every
/// count checked before VTK allocates by it: DIMENSIONS each of 1..kMaxVolumeSide,
/// X_/Y_/Z_COORDINATES counts equal to them (POINTS equal to their product), POINT_DATA and
/// CELL_DATA equal to the points and cells, every attribute (SCALARS with 1 to 4 components,
/// VECTORS, NORMALS, TENSORS, TEXTURE_COORDINATES, COLOR_SCALARS, LOOKUP_TABLE, FIELD arrays,
/// GLOBAL_IDS, PEDIGREE_IDS, METADATA) of a numeric type with the values it declares really
/// there (binary: the bytes; ASCII: that many numbers).
LegacyVtkGridHeader checkLegacyVtkGrid(const ByteReadFn& read, std::uint64_t fileSize, const std::string& name);

// ---- VTK XML rectilinear and structured grids (.vtr, .vts) ----

struct XmlGridHeader {
    std::string type; ///< RectilinearGrid or StructuredGrid
    std::array<std::int64_t, 3> dims{0, 0, 0}; ///< points of the WholeExtent
    double vtkBytes = 0; ///< bytes VTK's arrays take for every DataArray declared
    double points() const { return double(dims[0]) * double(dims[1]) * double(dims[2]); }
};

/// Walks a VTK XML RectilinearGrid or StructuredGrid file: its WholeExtent and each Piece's
/// Extent (inside it) of 1..kMaxVolumeSide points per axis, then every DataArray of a numeric
/// type with 1 to kMaxChannels components: the values it holds (ASCII numbers, or the byte
/// count of its inline or appended binary block, compressed or not) must be exactly what its
/// place needs: each coordinate array the points along its axis, Points three per point,
/// PointData one tuple per point, CellData one per cell. VTK's own reader pads or drops the
/// difference without a word.
XmlGridHeader checkXmlGrid(const ByteReadFn& read, std::uint64_t fileSize, const std::string& name);

// ---- PLOT3D (binary grid and solution files) ----

struct Plot3dLayout {
    bool bigEndian = false;
    bool byteCounts = false; ///< Fortran record markers around each record
    bool multiGrid = false;
    int dimensions = 3;      ///< 2 or 3
    int precision = 4;       ///< bytes of a real: 4 or 8
    bool iblank = false;
    std::vector<std::array<std::int64_t, 3>> blocks; ///< point counts of each block (2D: z = 1)
    double points() const;
    /// "big-endian, no record markers, one block, 3D, 4-byte reals, no IBLANK"
    std::string describe() const;
};

/// The layout of a binary PLOT3D grid (xyz) file as vtkMultiBlockPLOT3DReader's automatic
/// detection finds it, found here first with every count bounded (the reader sizes vectors by
/// the block count it reads): binary, byte order, record markers, blocks (1 to 65536), 2D/3D,
/// precision and IBLANK, each block of 1..kMaxVolumeSide points per axis, and the file at
/// least as long as the layout needs (exactly, without record markers, as the detection asks).
Plot3dLayout checkPlot3dGrid(const ByteReadFn& read, std::uint64_t fileSize, const std::string& name);

/// A solution (q) file against its grid's layout: the same block count and point counts, and
/// enough bytes for the four reals of each block's header and its (dimensions + 2) values a point.
void checkPlot3dSolution(const Plot3dLayout& grid, const ByteReadFn& read, std::uint64_t fileSize,
                         const std::string& qName, const std::string& gridName);

} // namespace cubist::volume
