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

} // namespace cubist::volume
