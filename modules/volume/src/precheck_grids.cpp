// Pure checks of SLC files, legacy and XML VTK grids and PLOT3D files (see precheck.h): each
// walks the file through a ByteReadFn as the VTK reader will read it, every count bounded by
// the bytes really there before VTK allocates by it. No allocation in proportion to a count.
#include <cubist/volume/precheck.h>

#include "detail/strict_int.h"

#include <cubist/core/error.h>
#include <cubist/core/text.h>

#include <algorithm>
#include <cctype>
#include <climits>
#include <cmath>
#include <cstring>
#include <map>
#include <optional>

namespace cubist::volume {
namespace {

const std::string kSides = "1 to " + std::to_string(kMaxVolumeSide);

std::string lower(std::string s)
{
    for (auto& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

std::string num(double v)
{
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.0f", v);
    return buf;
}

std::string dimsText(const std::array<std::int64_t, 3>& d, int n = 3)
{
    std::string s;
    for (int i = 0; i < n; ++i) s += (i ? "x" : "") + std::to_string(d[std::size_t(i)]);
    return s;
}

using detail::toInt;

/// A number as VTK's ASCII readers take it (stream extraction): starts like a number.
bool numberLike(const std::string& t)
{
    if (t.empty()) return false;
    const char c = t[0];
    return (c >= '0' && c <= '9') || c == '-' || c == '+' || c == '.';
}

/// Buffered reading of a file through a ByteReadFn, with the position in the file.
class Cursor {
public:
    Cursor(const ByteReadFn& read, std::uint64_t size, const std::string& name)
        : mRead(read), mSize(size), mFile(printable(name))
    {
    }
    std::uint64_t pos = 0;
    std::uint64_t size() const { return mSize; }
    std::uint64_t left() const { return pos < mSize ? mSize - pos : 0; }
    const std::string& file() const { return mFile; }
    [[noreturn]] void fail(const std::string& msg) const { throw ValueError(mFile + ": " + msg); }

    int peek()
    {
        if (pos >= mSize) return -1;
        if (pos < mStart || pos >= mStart + mLen) {
            mStart = pos;
            mBuf.resize(1 << 16);
            const std::size_t want = std::size_t(std::min<std::uint64_t>(mBuf.size(), mSize - pos));
            mLen = mRead(pos, mBuf.data(), want);
            if (mLen == 0) return -1;
        }
        return mBuf[std::size_t(pos - mStart)];
    }
    int get()
    {
        const int c = peek();
        if (c >= 0) ++pos;
        return c;
    }
    static bool space(int c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; }
    void skipSpace()
    {
        while (space(peek())) ++pos;
    }
    /// The next run of non-space characters (at most `cap`: longer is an error), empty at the end.
    std::string token(std::size_t cap = 256)
    {
        skipSpace();
        std::string t;
        for (int c = peek(); c >= 0 && !space(c); c = peek()) {
            if (t.size() == cap) fail("a word of more than " + std::to_string(cap) + " characters at byte " + std::to_string(pos));
            t.push_back(char(c));
            ++pos;
        }
        return t;
    }
    /// The rest of the line (without its newline, CR stripped), the newline consumed.
    std::string line(std::size_t cap)
    {
        std::string t;
        for (int c = get(); c >= 0 && c != '\n'; c = get())
            if (t.size() < cap) t.push_back(char(c));
        if (!t.empty() && t.back() == '\r') t.pop_back();
        return t;
    }
    void skip(std::uint64_t n, const std::string& what)
    {
        if (n > left())
            fail("truncated: " + what + " needs " + num(double(n)) + " bytes at byte " + std::to_string(pos) +
                 ", but the file ends at " + std::to_string(mSize));
        pos += n;
    }
    /// Bytes at `at` (fewer at the end of the file).
    std::size_t readAt(std::uint64_t at, unsigned char* out, std::size_t n)
    {
        if (at >= mSize) return 0;
        n = std::size_t(std::min<std::uint64_t>(n, mSize - at));
        return mRead(at, out, n);
    }

private:
    const ByteReadFn& mRead;
    std::uint64_t mSize;
    std::string mFile;
    std::vector<unsigned char> mBuf;
    std::uint64_t mStart = 0;
    std::size_t mLen = 0;
};

} // namespace

ByteReadFn memoryReader(const unsigned char* bytes, std::size_t n)
{
    return [bytes, n](std::uint64_t off, unsigned char* buf, std::size_t len) -> std::size_t {
        if (off >= n) return 0;
        const std::size_t k = std::size_t(std::min<std::uint64_t>(len, n - off));
        std::memcpy(buf, bytes + off, k);
        return k;
    };
}

// ---- SLC ----

SlcHeader checkSlcFile(const ByteReadFn& read, std::uint64_t fileSize, const std::string& name)
{
    Cursor c(read, fileSize, name);
    // fscanf's %d and %lf, as vtkSLCReader reads the header
    auto readInt = [&](const std::string& what) {
        c.skipSpace();
        const std::uint64_t at = c.pos;
        std::string t;
        if (c.peek() == '+' || c.peek() == '-') t.push_back(char(c.get()));
        while (c.peek() >= '0' && c.peek() <= '9' && t.size() < 20) t.push_back(char(c.get()));
        std::int64_t v = 0;
        if (!toInt(t, v) || v < INT_MIN || v > INT_MAX)
            c.fail("no " + what + " at byte " + std::to_string(at) +
                   (t.empty() ? std::string() : " ('" + printable(t) + "' is not an int)") +
                   " (expected an SLC header; truncated or not an SLC file?)");
        return v;
    };
    auto readReal = [&](const std::string& what) {
        c.skipSpace();
        const std::uint64_t at = c.pos;
        std::string t;
        for (int ch = c.peek(); t.size() < 64 && ch >= 0 && (std::isdigit(ch) || std::strchr("+-.eE", ch)); ch = c.peek())
            t.push_back(char(c.get()));
        char* end = nullptr;
        const double v = t.empty() ? 0 : std::strtod(t.c_str(), &end);
        if (t.empty() || end != t.c_str() + t.size() || !std::isfinite(v))
            c.fail("no " + what + " at byte " + std::to_string(at) + " (expected a finite number)");
        return v;
    };
    SlcHeader h;
    {
        c.skipSpace();
        const std::uint64_t at = c.pos;
        std::string t;
        while (c.peek() >= '0' && c.peek() <= '9' && t.size() < 20) t.push_back(char(c.get()));
        if (t != "11111" || at > 64)
            c.fail("no SLC magic number 11111 at its start (expected an SLC file)");
    }
    static const char* axis[3] = {"x", "y", "z"};
    for (int a = 0; a < 3; ++a) {
        const std::int64_t v = readInt(std::string("size along ") + axis[a]);
        if (v < 1 || v > kMaxVolumeSide)
            c.fail("size " + std::to_string(v) + " along " + axis[a] + " (expected " + kSides + " voxels)");
        h.dims[std::size_t(a)] = v;
    }
    const std::int64_t bits = readInt("bits per voxel");
    if (bits != 8)
        c.fail("bits per voxel " + std::to_string(bits) + " (expected 8: VTK's SLC reader reads 8-bit voxels only)");
    h.bits = 8;
    for (int a = 0; a < 3; ++a) {
        const double s = readReal(std::string("voxel spacing along ") + axis[a]);
        if (!(s > 0)) c.fail(std::string("voxel spacing along ") + axis[a] + " is " + printable(std::to_string(s)) + " (expected a positive spacing)");
        h.spacing[std::size_t(a)] = s;
    }
    readInt("unit type");
    readInt("data origin");
    readInt("data modification");
    const std::int64_t comp = readInt("compression");
    if (comp != 0 && comp != 1)
        c.fail("compression " + std::to_string(comp) + " (expected 0, none, or 1, run-length encoded)");
    h.compression = int(comp);
    const std::string dims = dimsText(h.dims);
    const double plane = double(h.dims[0]) * double(h.dims[1]);
    if (plane > double(INT_MAX))
        c.fail("a " + std::to_string(h.dims[0]) + "x" + std::to_string(h.dims[1]) + " slice is " + num(plane) +
               " voxels (expected fewer than 2^31: VTK's SLC reader counts a slice in an int)");
    h.iconWidth = readInt("icon width");
    h.iconHeight = readInt("icon height");
    if (h.iconWidth < 1 || h.iconHeight < 1 || h.iconWidth > kMaxVolumeSide || h.iconHeight > kMaxVolumeSide)
        c.fail("icon size " + std::to_string(h.iconWidth) + "x" + std::to_string(h.iconHeight) +
               " (expected 1x1 or more: VTK's SLC reader needs an icon; at most " + std::to_string(kMaxVolumeSide) + " a side)");
    c.skipSpace();
    if (c.get() != 'X') c.fail("no 'X' after the icon size at byte " + std::to_string(c.pos) + " (expected an SLC header)");
    const double icon = 3.0 * double(h.iconWidth) * double(h.iconHeight);
    if (icon > double(c.left()))
        c.fail("truncated: its " + std::to_string(h.iconWidth) + "x" + std::to_string(h.iconHeight) + " icon needs " +
               num(icon) + " bytes, but " + std::to_string(c.left()) + " are left");
    c.pos += std::uint64_t(icon);
    h.dataOffset = c.pos;
    const std::int64_t slice = h.dims[0] * h.dims[1];
    if (h.compression == 0) {
        const double need = h.voxels();
        if (need > double(c.left()))
            c.fail("truncated: declares " + dims + " = " + num(need) + " voxels of one byte after its icon, but the file holds " +
                   std::to_string(c.left()) + " bytes there");
        return h;
    }
    for (std::int64_t z = 0; z < h.dims[2]; ++z) {
        const std::string where = "run-length slice " + std::to_string(z) + " of " + std::to_string(h.dims[2]);
        const std::int64_t size = readInt("byte count of " + where);
        c.skipSpace();
        if (c.get() != 'X') c.fail("no 'X' after the byte count of " + where + " (expected 'N X' before each slice)");
        if (size < 1 || std::uint64_t(size) > c.left())
            c.fail(where + " declares " + std::to_string(size) + " bytes, but " + std::to_string(c.left()) +
                   " are left (truncated or corrupt)");
        const std::uint64_t end = c.pos + std::uint64_t(size);
        std::int64_t decoded = 0;
        for (;;) {
            if (c.pos >= end)
                c.fail(where + ": its " + std::to_string(size) + " bytes end without the zero count that ends a slice");
            const int b = c.get();
            const int run = b & 0x7f;
            if (run == 0) break;
            const std::uint64_t take = (b & 0x80) ? std::uint64_t(run) : 1;
            if (c.pos + take > end)
                c.fail(where + ": a run at byte " + std::to_string(c.pos - 1) + " reads past its " + std::to_string(size) + " bytes");
            c.pos += take;
            decoded += run;
            if (decoded > slice)
                c.fail(where + " decodes to more than the " + std::to_string(h.dims[0]) + "x" + std::to_string(h.dims[1]) +
                       " = " + std::to_string(slice) + " voxels of a slice");
        }
        if (decoded != slice)
            c.fail(where + " decodes to " + std::to_string(decoded) + " voxels (expected " + std::to_string(h.dims[0]) + "x" +
                   std::to_string(h.dims[1]) + " = " + std::to_string(slice) + ")");
        c.pos = end;
    }
    return h;
}

// ---- legacy VTK grids ----

std::string legacyVtkDataset(const std::string& head)
{
    if (head.compare(0, 14, "# vtk DataFile") != 0) return {};
    std::size_t pos = 0;
    for (int line = 0; line < 3; ++line) {
        pos = head.find('\n', pos);
        if (pos == std::string::npos) return {};
        ++pos;
    }
    const std::string rest = head.substr(pos, 512);
    std::size_t i = rest.find_first_not_of(" \t\r\n");
    if (i == std::string::npos || lower(rest.substr(i, 7)) != "dataset") return {};
    i = rest.find_first_not_of(" \t", i + 7);
    if (i == std::string::npos) return {};
    std::size_t j = i;
    while (j < rest.size() && !std::isspace(static_cast<unsigned char>(rest[j]))) ++j;
    std::string t = rest.substr(i, j - i);
    for (auto& ch : t) ch = char(std::toupper(static_cast<unsigned char>(ch)));
    return t;
}

namespace {

int legacyTypeBytes(const std::string& type)
{
    static const std::map<std::string, int> m = {
        {"unsigned_char", 1}, {"char", 1},  {"signed_char", 1}, {"short", 2},        {"unsigned_short", 2},
        {"int", 4},           {"unsigned_int", 4}, {"long", 8}, {"unsigned_long", 8}, {"vtktypeint64", 8},
        {"vtktypeuint64", 8}, {"float", 4}, {"double", 8},      {"vtkidtype", 8}};
    const auto it = m.find(lower(type));
    return it == m.end() ? 0 : it->second;
}

class LegacyWalk {
public:
    LegacyWalk(Cursor& c, bool binary) : c(c), binary(binary) {}
    Cursor& c;
    bool binary;
    double vtkBytes = 0;

    std::int64_t count(const std::string& what)
    {
        const std::uint64_t at = c.pos;
        const std::string t = c.token();
        std::int64_t v = 0;
        if (!toInt(t, v) || v < 0)
            c.fail(what + " '" + printable(t) + "' at byte " + std::to_string(at) + " is not a count (expected an integer >= 0)");
        return v;
    }
    int typeBytes(const std::string& type, const std::string& what)
    {
        const int b = legacyTypeBytes(type);
        if (!b)
            c.fail(what + " has type '" + printable(type.substr(0, 40)) +
                   "' (expected a numeric type: unsigned_char, char, short, int, long, float, double, ...)");
        return b;
    }
    /// Skips `values` values of `bytes` each as VTK reads them: binary after the rest of the
    /// line, ASCII as that many numbers.
    void values(double values, int bytes, const std::string& what)
    {
        vtkBytes += values * bytes;
        if (values == 0) return;
        if (binary) {
            if (values * bytes > double(c.left()))
                c.fail("truncated: " + what + " declares " + num(values) + " values of " + std::to_string(bytes) +
                       " bytes (" + num(values * bytes) + " bytes), but " + std::to_string(c.left()) +
                       " bytes are left at byte " + std::to_string(c.pos));
            c.line(256); // VTK reads the rest of the header line first
            c.skip(std::uint64_t(values) * std::uint64_t(bytes), what);
            return;
        }
        if (values > (double(c.left()) + 1) / 2)
            c.fail(what + " declares " + num(values) + " values, more than the " + std::to_string(c.left()) +
                   " bytes left at byte " + std::to_string(c.pos) + " can hold as text");
        for (std::int64_t i = 0; i < std::int64_t(values); ++i) {
            const std::uint64_t at = c.pos;
            const std::string t = c.token(128);
            if (!numberLike(t))
                c.fail(what + " declares " + num(values) + " values, but holds " + std::to_string(i) + " before " +
                       (t.empty() ? std::string("the end of the file") : "'" + printable(t.substr(0, 40)) + "' at byte " + std::to_string(at)));
        }
    }
    /// One array "NAME TYPE" (or with its components given by the caller) of `tuples` tuples.
    void array(const std::string& what, const std::string& type, double tuples, int comps)
    {
        values(tuples * comps, typeBytes(type, what), what);
    }
    /// METADATA: lines up to an empty one (COMPONENT_NAMES, INFORMATION and its keys).
    void metadata()
    {
        c.line(1 << 16);
        for (;;) {
            if (c.peek() < 0) return;
            std::string l = c.line(1 << 16);
            if (l.find_first_not_of(" \t\r") == std::string::npos) return;
        }
    }
    /// FIELD name k, then k arrays "name comps tuples type" (NULL_ARRAY for none).
    void field(const std::string& where)
    {
        const std::string fname = c.token();
        const std::int64_t k = count("FIELD " + printable(fname) + " array count");
        if (double(k) > double(c.left()) / 4)
            c.fail("FIELD " + printable(fname) + " declares " + std::to_string(k) + " arrays, more than the " +
                   std::to_string(c.left()) + " bytes left can hold");
        for (std::int64_t i = 0; i < k; ++i) {
            const std::string aname = c.token();
            if (aname.empty()) c.fail("truncated: FIELD " + printable(fname) + " ends after " + std::to_string(i) + " of its " + std::to_string(k) + " arrays");
            if (aname == "NULL_ARRAY") continue;
            const std::string what = where + " field array '" + printable(aname.substr(0, 64)) + "'";
            const std::int64_t comps = count(what + " component count");
            const std::int64_t tuples = count(what + " tuple count");
            const std::string type = c.token();
            array(what, type, double(tuples), int(std::min<std::int64_t>(comps, INT_MAX)));
            skipMetadataAfter();
        }
    }
    /// VTK looks for METADATA after each array.
    void skipMetadataAfter()
    {
        const std::uint64_t at = c.pos;
        if (lower(c.token()) == "metadata") metadata();
        else c.pos = at;
    }
};

} // namespace

LegacyVtkGridHeader checkLegacyVtkGrid(const ByteReadFn& read, std::uint64_t fileSize, const std::string& name)
{
    Cursor c(read, fileSize, name);
    LegacyVtkGridHeader h;
    if (c.line(256).compare(0, 14, "# vtk DataFile") != 0)
        c.fail("no '# vtk DataFile' first line (expected a legacy VTK file)");
    if (c.peek() < 0) c.fail("ends after its first line (expected a title, ASCII or BINARY, and a DATASET)");
    c.line(1 << 16);
    std::string fmt = lower(c.line(256));
    fmt.erase(0, std::min(fmt.size(), fmt.find_first_not_of(" \t")));
    fmt.erase(fmt.find_last_not_of(" \t") + 1);
    if (fmt != "ascii" && fmt != "binary")
        c.fail("third line '" + printable(fmt.substr(0, 40)) + "' is not ASCII or BINARY");
    h.binary = fmt == "binary";
    if (lower(c.token()) != "dataset") c.fail("no DATASET line after the format line");
    std::string ds = c.token();
    for (auto& ch : ds) ch = char(std::toupper(static_cast<unsigned char>(ch)));
    if (ds != "RECTILINEAR_GRID" && ds != "STRUCTURED_GRID")
        c.fail("DATASET " + printable(ds.substr(0, 40)) + " (expected RECTILINEAR_GRID or STRUCTURED_GRID)");
    h.dataset = ds;
    const bool rect = ds == "RECTILINEAR_GRID";
    LegacyWalk w(c, h.binary);
    bool haveDims = false, havePoints = false;
    bool haveCoord[3] = {false, false, false};
    std::string key;
    // the geometry, up to the first POINT_DATA or CELL_DATA
    for (;;) {
        const std::uint64_t at = c.pos;
        key = lower(c.token());
        if (key.empty() || key == "point_data" || key == "cell_data") break;
        if (key == "field") {
            w.field("dataset");
        } else if (key == "metadata") {
            w.metadata();
        } else if (key == "dimensions") {
            for (int a = 0; a < 3; ++a) {
                const std::string t = c.token();
                std::int64_t v = 0;
                if (!toInt(t, v) || v < 1 || v > kMaxVolumeSide)
                    c.fail("DIMENSIONS: size '" + printable(t) + "' is not an integer from " + kSides);
                h.dims[std::size_t(a)] = v;
            }
            haveDims = true;
        } else if (rect && (key == "x_coordinates" || key == "y_coordinates" || key == "z_coordinates")) {
            const int a = key[0] - 'x';
            std::string upper = key;
            for (auto& ch : upper) ch = char(std::toupper(static_cast<unsigned char>(ch)));
            if (!haveDims) c.fail(upper + " before DIMENSIONS (expected DIMENSIONS first)");
            const std::int64_t n = w.count(upper + " count");
            if (n != h.dims[std::size_t(a)])
                c.fail(upper + " " + std::to_string(n) + " for DIMENSIONS " + dimsText(h.dims) + " (expected " +
                       std::to_string(h.dims[std::size_t(a)]) + " coordinates)");
            const std::string type = c.token();
            w.array(upper, type, double(n), 1);
            w.skipMetadataAfter();
            haveCoord[a] = true;
        } else if (!rect && key == "points") {
            if (!haveDims) c.fail("POINTS before DIMENSIONS (expected DIMENSIONS first)");
            const std::int64_t n = w.count("POINTS count");
            if (double(n) != h.points())
                c.fail("POINTS " + std::to_string(n) + " for DIMENSIONS " + dimsText(h.dims) + " (expected " + num(h.points()) + " points)");
            const std::string type = c.token();
            w.array("POINTS", type, double(n), 3);
            w.skipMetadataAfter();
            havePoints = true;
        } else {
            c.fail("unexpected '" + printable(key.substr(0, 40)) + "' at byte " + std::to_string(at) + " in the " + ds +
                   " header (expected DIMENSIONS, " + (rect ? "X_COORDINATES, Y_COORDINATES, Z_COORDINATES" : "POINTS") +
                   ", FIELD, POINT_DATA)");
        }
    }
    if (!haveDims) c.fail("no DIMENSIONS (expected DIMENSIONS nx ny nz)");
    if (rect) {
        for (int a = 0; a < 3; ++a)
            if (!haveCoord[a]) c.fail(std::string("no ") + char('X' + a) + "_COORDINATES (expected one for each axis)");
    } else if (!havePoints) {
        c.fail("no POINTS (expected POINTS " + num(h.points()) + " with a type)");
    }
    const double cells = double(std::max<std::int64_t>(h.dims[0] - 1, 1)) * double(std::max<std::int64_t>(h.dims[1] - 1, 1)) *
                         double(std::max<std::int64_t>(h.dims[2] - 1, 1));
    // the attributes: every count is the points' (or cells'), every array's values there
    double n = 0;
    std::string section;
    while (!key.empty()) {
        const std::uint64_t at = c.pos;
        if (key == "point_data" || key == "cell_data") {
            const bool points = key == "point_data";
            section = points ? "POINT_DATA" : "CELL_DATA";
            const std::int64_t k = w.count(section + " count");
            n = points ? h.points() : cells;
            if (double(k) != n)
                c.fail(section + " " + std::to_string(k) + " for DIMENSIONS " + dimsText(h.dims) + " (expected " + num(n) +
                       (points ? " points)" : " cells)"));
        } else if (key == "metadata") {
            w.metadata();
        } else if (key == "field") {
            w.field(section);
        } else {
            const std::string aname = c.token();
            std::string upper = key;
            for (auto& ch : upper) ch = char(std::toupper(static_cast<unsigned char>(ch)));
            const std::string what = section + " " + upper + " '" + printable(aname.substr(0, 64)) + "'";
            if (aname.empty()) c.fail("truncated: " + key + " without a name at byte " + std::to_string(at));
            if (key == "scalars") {
                const std::string type = c.token();
                std::string next = c.token();
                int comps = 1;
                if (lower(next) != "lookup_table") {
                    std::int64_t k = 0;
                    if (!toInt(next, k) || k < 1 || k > kMaxChannels)
                        c.fail(what + " has " + printable(next.substr(0, 40)) + " components (expected 1 to " +
                               std::to_string(kMaxChannels) + ")");
                    comps = int(k);
                    next = c.token();
                }
                if (lower(next) != "lookup_table") c.fail(what + " has no LOOKUP_TABLE line (expected LOOKUP_TABLE name)");
                c.token();
                w.array(what, type, n, comps);
            } else if (key == "vectors" || key == "normals") {
                w.array(what, c.token(), n, 3);
            } else if (key == "tensors" || key == "tensors6") {
                w.array(what, c.token(), n, key == "tensors" ? 9 : 6);
            } else if (key == "global_ids" || key == "pedigree_ids" || key == "edge_flags") {
                w.array(what, c.token(), n, 1);
            } else if (key == "texture_coordinates") {
                const std::int64_t dim = w.count(what + " dimension");
                if (dim < 1 || dim > 3) c.fail(what + " has dimension " + std::to_string(dim) + " (expected 1 to 3)");
                w.array(what, c.token(), n, int(dim));
            } else if (key == "color_scalars") {
                const std::int64_t k = w.count(what + " component count");
                if (k < 1 || k > kMaxChannels)
                    c.fail(what + " has " + std::to_string(k) + " components (expected 1 to " + std::to_string(kMaxChannels) + ")");
                w.values(n * double(k), h.binary ? 1 : 4, what);
            } else if (key == "lookup_table") {
                const std::int64_t k = w.count(what + " size");
                w.values(double(k) * 4, h.binary ? 1 : 4, what);
            } else {
                c.fail("unexpected '" + printable(key.substr(0, 40)) + "' at byte " + std::to_string(at) + " in its " + section +
                       " (expected SCALARS, VECTORS, NORMALS, TENSORS, TEXTURE_COORDINATES, FIELD, ...)");
            }
            w.skipMetadataAfter();
        }
        key = lower(c.token());
    }
    h.vtkBytes = w.vtkBytes;
    return h;
}

// ---- VTK XML grids ----

namespace {

int xmlTypeBytes(const std::string& t)
{
    static const std::map<std::string, int> m = {{"Int8", 1},  {"UInt8", 1},  {"Int16", 2},   {"UInt16", 2},
                                                 {"Int32", 4}, {"UInt32", 4}, {"Int64", 8},   {"UInt64", 8},
                                                 {"Float32", 4}, {"Float64", 8}, {"Char", 1}, {"UChar", 1}};
    const auto it = m.find(t);
    return it == m.end() ? 0 : it->second;
}

struct Tag {
    std::string name;
    std::map<std::string, std::string> attrs;
    bool closing = false, selfClosing = false;
    std::uint64_t at = 0;
};

/// The next element tag; false at the end of the file. Comments, processing instructions and
/// text between tags are skipped.
bool nextTag(Cursor& c, Tag& t)
{
    for (;;) {
        int ch;
        while ((ch = c.peek()) >= 0 && ch != '<') ++c.pos;
        if (ch < 0) return false;
        t = Tag{};
        t.at = c.pos++;
        if (c.peek() == '?' || c.peek() == '!') { // <?xml ...?>, <!DOCTYPE ...>, <!-- ... -->
            ++c.pos;
            const bool comment = c.peek() == '-';
            int prev2 = 0, prev = 0;
            while ((ch = c.get()) >= 0) {
                if (ch == '>' && (!comment || (prev == '-' && prev2 == '-'))) break;
                prev2 = prev;
                prev = ch;
            }
            continue;
        }
        if (c.peek() == '/') {
            t.closing = true;
            ++c.pos;
        }
        std::string text;
        char quote = 0;
        while ((ch = c.get()) >= 0) {
            if (quote) {
                if (ch == quote) quote = 0;
            } else if (ch == '"' || ch == '\'') {
                quote = char(ch);
            } else if (ch == '>') {
                break;
            }
            if (text.size() >= (1u << 16)) c.fail("an XML tag longer than 64 KiB at byte " + std::to_string(t.at));
            text.push_back(char(ch));
        }
        if (ch < 0) c.fail("truncated: an XML tag at byte " + std::to_string(t.at) + " does not end");
        if (!text.empty() && text.back() == '/') {
            t.selfClosing = true;
            text.pop_back();
        }
        std::size_t i = 0;
        while (i < text.size() && !Cursor::space(text[i])) t.name.push_back(text[i++]);
        while (i < text.size()) {
            while (i < text.size() && Cursor::space(text[i])) ++i;
            std::string key;
            while (i < text.size() && text[i] != '=' && !Cursor::space(text[i])) key.push_back(text[i++]);
            while (i < text.size() && Cursor::space(text[i])) ++i;
            if (i >= text.size() || text[i] != '=') break;
            ++i;
            while (i < text.size() && Cursor::space(text[i])) ++i;
            if (i >= text.size() || (text[i] != '"' && text[i] != '\'')) break;
            const char q = text[i++];
            const std::size_t e = text.find(q, i);
            if (e == std::string::npos) break;
            t.attrs[key] = text.substr(i, e - i);
            i = e + 1;
        }
        return true;
    }
}

int base64Value(int ch)
{
    if (ch >= 'A' && ch <= 'Z') return ch - 'A';
    if (ch >= 'a' && ch <= 'z') return ch - 'a' + 26;
    if (ch >= '0' && ch <= '9') return ch - '0' + 52;
    if (ch == '+') return 62;
    if (ch == '/') return 63;
    return -1;
}

/// Decodes base64 text from the cursor up to `stop` (a '<' for inline data; any non-base64
/// character ends it): keeps the first `keep` bytes, counts them all.
struct Base64Prefix {
    std::vector<unsigned char> bytes;
    std::uint64_t total = 0;
};
Base64Prefix decodeBase64(Cursor& c, std::size_t keep, std::uint64_t limit)
{
    Base64Prefix out;
    int quad[4], n = 0, pads = 0;
    const std::uint64_t end = c.pos + std::min<std::uint64_t>(limit, c.left());
    while (c.pos < end) {
        const int ch = c.peek();
        if (ch < 0 || ch == '<') break;
        ++c.pos;
        if (Cursor::space(ch)) continue;
        if (ch == '=') {
            quad[n++] = 0;
            ++pads;
        } else {
            const int v = base64Value(ch);
            if (v < 0) break;
            quad[n++] = v;
        }
        if (n == 4) {
            const unsigned char b[3] = {(unsigned char)(quad[0] << 2 | quad[1] >> 4),
                                        (unsigned char)((quad[1] & 15) << 4 | quad[2] >> 2),
                                        (unsigned char)((quad[2] & 3) << 6 | quad[3])};
            const int got = 3 - std::min(pads, 2);
            for (int i = 0; i < got; ++i) {
                if (out.bytes.size() < keep) out.bytes.push_back(b[i]);
                ++out.total;
            }
            n = 0;
            pads = 0;
        }
    }
    return out;
}

std::uint64_t word(const unsigned char* p, int w, bool big)
{
    std::uint64_t v = 0;
    for (int i = 0; i < w; ++i) v |= std::uint64_t(p[big ? w - 1 - i : i]) << (8 * i);
    return v;
}

struct PendingArray {
    std::string what;
    std::uint64_t offset = 0;
    double bytes = 0; ///< what its place needs
};

} // namespace

XmlGridHeader checkXmlGrid(const ByteReadFn& read, std::uint64_t fileSize, const std::string& name)
{
    Cursor c(read, fileSize, name);
    XmlGridHeader h;
    Tag t;
    // <VTKFile type="..." byte_order header_type compressor>
    for (;;) {
        if (!nextTag(c, t)) c.fail("no <VTKFile> element (expected a VTK XML RectilinearGrid or StructuredGrid file)");
        if (t.name == "VTKFile") break;
        if (c.pos > (1u << 16)) c.fail("no <VTKFile> element in its first 64 KiB (expected a VTK XML file)");
    }
    h.type = t.attrs["type"];
    if (h.type != "RectilinearGrid" && h.type != "StructuredGrid")
        c.fail("VTKFile type '" + printable(h.type.substr(0, 40)) + "' (expected RectilinearGrid or StructuredGrid)");
    const bool rect = h.type == "RectilinearGrid";
    const bool big = t.attrs["byte_order"] == "BigEndian";
    const std::string ht = t.attrs.count("header_type") ? t.attrs["header_type"] : "UInt32";
    if (ht != "UInt32" && ht != "UInt64") c.fail("header_type '" + printable(ht.substr(0, 40)) + "' (expected UInt32 or UInt64)");
    const int w = ht == "UInt64" ? 8 : 4;
    const bool compressed = !t.attrs["compressor"].empty();
    auto extentOf = [&](const std::string& text, const std::string& what) {
        std::array<std::int64_t, 6> e{};
        std::size_t i = 0;
        for (int k = 0; k < 6; ++k) {
            while (i < text.size() && Cursor::space(text[i])) ++i;
            std::string tok;
            while (i < text.size() && !Cursor::space(text[i])) tok.push_back(text[i++]);
            if (!toInt(tok, e[std::size_t(k)]) || std::abs(e[std::size_t(k)]) > (std::int64_t(1) << 40))
                c.fail(what + " '" + printable(text.substr(0, 120)) + "' is not six integers");
        }
        for (int a = 0; a < 3; ++a) {
            const std::int64_t n = e[std::size_t(2 * a + 1)] - e[std::size_t(2 * a)] + 1;
            if (n < 1 || n > kMaxVolumeSide)
                c.fail(what + " '" + printable(text.substr(0, 120)) + "': each axis must hold " + kSides + " points");
        }
        return e;
    };
    std::array<std::int64_t, 6> whole{};
    bool haveWhole = false;
    std::array<std::int64_t, 3> piece{0, 0, 0};
    int pieceNo = -1;
    std::string context; // PointData, CellData, Coordinates, Points, FieldData
    int coordIndex = 0, pointArrays = 0;
    std::vector<PendingArray> appended;
    bool inPiece = false;
    auto checkPieceGeometry = [&]() {
        if (pieceNo < 0) return;
        const std::string p = "piece " + std::to_string(pieceNo);
        if (rect && coordIndex != 3)
            c.fail(p + " has " + std::to_string(coordIndex) + " Coordinates arrays (expected 3: x, y and z)");
        if (!rect && pointArrays != 1)
            c.fail(p + " has " + std::to_string(pointArrays) + " Points arrays (expected 1)");
    };
    while (nextTag(c, t)) {
        if (t.name == "AppendedData" && !t.closing) {
            const std::string enc = t.attrs["encoding"];
            if (enc != "raw" && enc != "base64") c.fail("AppendedData encoding '" + printable(enc.substr(0, 40)) + "' (expected raw or base64)");
            c.skipSpace();
            if (c.get() != '_') c.fail("AppendedData at byte " + std::to_string(t.at) + " does not start with '_'");
            const std::uint64_t start = c.pos;
            for (const auto& a : appended) {
                const std::uint64_t at = start + a.offset;
                if (at >= fileSize) c.fail(a.what + " has offset " + std::to_string(a.offset) + ", past the end of the file");
                std::vector<unsigned char> head;
                std::uint64_t dataBytes = 0; // bytes the file holds after the header, at most
                std::size_t need = std::size_t(compressed ? 3 * w : w);
                auto fetch = [&](std::size_t n) {
                    if (enc == "raw") {
                        head.resize(n);
                        if (c.readAt(at, head.data(), n) != n)
                            c.fail("truncated: " + a.what + " at byte " + std::to_string(at) + " has no complete block header");
                        dataBytes = fileSize - std::min<std::uint64_t>(fileSize, at + n);
                    } else {
                        const std::uint64_t save = c.pos;
                        c.pos = at;
                        Base64Prefix p = decodeBase64(c, n, c.left());
                        c.pos = save;
                        if (p.bytes.size() < n)
                            c.fail("truncated: " + a.what + " at byte " + std::to_string(at) + " has no complete block header");
                        head = p.bytes;
                        dataBytes = p.total - n;
                    }
                };
                fetch(need);
                double uncompressed = 0, stored = 0;
                if (!compressed) {
                    uncompressed = stored = double(word(head.data(), w, big));
                } else {
                    const std::uint64_t nb = word(head.data(), w, big), bs = word(head.data() + w, w, big),
                                        last = word(head.data() + 2 * w, w, big);
                    if (double(nb) * w > double(fileSize))
                        c.fail(a.what + " declares " + std::to_string(nb) + " compressed blocks, more than the file can hold");
                    fetch(std::size_t(3 + nb) * std::size_t(w));
                    uncompressed = nb == 0 ? 0 : double(nb - 1) * double(bs) + double(last ? last : bs);
                    for (std::uint64_t b = 0; b < nb; ++b) stored += double(word(head.data() + (3 + b) * w, w, big));
                }
                if (uncompressed != a.bytes)
                    c.fail(a.what + " holds " + num(uncompressed) + " bytes (expected " + num(a.bytes) + ")");
                if (stored > double(dataBytes))
                    c.fail("truncated: " + a.what + " declares " + num(stored) + " bytes at byte " + std::to_string(at) +
                           ", but the file holds " + std::to_string(dataBytes) + " after it");
            }
            appended.clear();
            break;
        }
        if (t.name == h.type && !t.closing) {
            if (!t.attrs.count("WholeExtent")) c.fail("no WholeExtent in its " + h.type + " element");
            whole = extentOf(t.attrs["WholeExtent"], "WholeExtent");
            haveWhole = true;
            for (int a = 0; a < 3; ++a) h.dims[std::size_t(a)] = whole[std::size_t(2 * a + 1)] - whole[std::size_t(2 * a)] + 1;
            continue;
        }
        if (t.name == "Piece") {
            if (t.closing) {
                checkPieceGeometry();
                inPiece = false;
                continue;
            }
            if (!haveWhole) c.fail("a Piece before the WholeExtent (expected <" + h.type + " WholeExtent=...>)");
            ++pieceNo;
            const std::string pe = t.attrs["Extent"];
            const auto e = extentOf(pe, "piece " + std::to_string(pieceNo) + " Extent");
            for (int a = 0; a < 3; ++a) {
                if (e[std::size_t(2 * a)] < whole[std::size_t(2 * a)] || e[std::size_t(2 * a + 1)] > whole[std::size_t(2 * a + 1)]) {
                    std::string we;
                    for (int k = 0; k < 6; ++k) we += (k ? " " : "") + std::to_string(whole[std::size_t(k)]);
                    c.fail("piece " + std::to_string(pieceNo) + " Extent '" + printable(pe) + "' lies outside the WholeExtent '" +
                           we + "'");
                }
                piece[std::size_t(a)] = e[std::size_t(2 * a + 1)] - e[std::size_t(2 * a)] + 1;
            }
            coordIndex = 0;
            pointArrays = 0;
            inPiece = !t.selfClosing;
            if (t.selfClosing) checkPieceGeometry();
            continue;
        }
        if (t.name == "PointData" || t.name == "CellData" || t.name == "Coordinates" || t.name == "Points" ||
            t.name == "FieldData") {
            context = (t.closing || t.selfClosing) ? std::string() : t.name;
            continue;
        }
        if (t.name != "DataArray" || t.closing || context.empty()) continue;
        if (context != "FieldData" && !inPiece) continue;
        // what this array's place needs
        const std::string pieceText = "piece " + std::to_string(std::max(pieceNo, 0));
        const std::string aname = t.attrs["Name"];
        std::string what;
        double tuples = 0;
        const double points = double(piece[0]) * double(piece[1]) * double(piece[2]);
        const double cells = double(std::max<std::int64_t>(piece[0] - 1, 1)) * double(std::max<std::int64_t>(piece[1] - 1, 1)) *
                             double(std::max<std::int64_t>(piece[2] - 1, 1));
        std::int64_t comps = 1;
        if (t.attrs.count("NumberOfComponents") &&
            (!toInt(t.attrs["NumberOfComponents"], comps) || comps < 1 || comps > kMaxChannels))
            c.fail(context + " DataArray '" + printable(aname.substr(0, 64)) + "' has NumberOfComponents '" +
                   printable(t.attrs["NumberOfComponents"].substr(0, 40)) + "' (expected 1 to " + std::to_string(kMaxChannels) + ")");
        if (context == "Coordinates") {
            if (coordIndex >= 3) c.fail(pieceText + " has more than 3 Coordinates arrays (expected x, y and z)");
            const char ax = char('x' + coordIndex);
            what = pieceText + " " + ax + " coordinates";
            tuples = double(piece[std::size_t(coordIndex)]);
            ++coordIndex;
            if (comps != 1) c.fail(what + " have " + std::to_string(comps) + " components (expected 1)");
        } else if (context == "Points") {
            what = pieceText + " Points";
            tuples = points;
            ++pointArrays;
            if (comps != 3) c.fail(what + " have " + std::to_string(comps) + " components (expected 3)");
        } else if (context == "FieldData") {
            what = "field data array '" + printable(aname.substr(0, 64)) + "'";
            std::int64_t k = 0;
            if (!toInt(t.attrs["NumberOfTuples"], k) || k < 0)
                c.fail(what + " has NumberOfTuples '" + printable(t.attrs["NumberOfTuples"].substr(0, 40)) + "' (expected a count)");
            tuples = double(k);
        } else {
            what = pieceText + " " + context + " array '" + printable(aname.substr(0, 64)) + "'";
            tuples = context == "PointData" ? points : cells;
        }
        const std::string type = t.attrs["type"];
        const int bytes = xmlTypeBytes(type);
        if (!bytes)
            c.fail(what + " has type '" + printable(type.substr(0, 40)) + "' (expected Int8 to UInt64, Float32 or Float64)");
        const double values = tuples * double(comps);
        // VTK allocates by the whole extent: count the first piece's arrays at its size
        if (pieceNo <= 0 || context == "FieldData") {
            const double wp = h.points();
            const double wc = double(std::max<std::int64_t>(h.dims[0] - 1, 1)) * double(std::max<std::int64_t>(h.dims[1] - 1, 1)) *
                              double(std::max<std::int64_t>(h.dims[2] - 1, 1));
            const double wt = context == "Coordinates" ? double(h.dims[std::size_t(coordIndex - 1)])
                              : context == "Points" || context == "PointData" ? wp
                              : context == "CellData"                        ? wc
                                                                             : tuples;
            h.vtkBytes += wt * double(comps) * bytes;
        }
        const std::string format = t.attrs.count("format") ? t.attrs["format"] : "ascii";
        const std::string place = context == "Coordinates" ? std::to_string(std::int64_t(tuples)) + " points along its axis"
                                  : context == "FieldData"  ? std::to_string(std::int64_t(tuples)) + " tuples it declares"
                                  : context == "CellData"   ? num(tuples) + " cells of its extent"
                                                            : num(tuples) + " points of its extent";
        if (format == "appended") {
            std::int64_t off = -1;
            if (!toInt(t.attrs["offset"], off) || off < 0)
                c.fail(what + " has offset '" + printable(t.attrs["offset"].substr(0, 40)) + "' (expected a byte offset)");
            appended.push_back({what, std::uint64_t(off), values * bytes});
            continue;
        }
        if (t.selfClosing) {
            if (values != 0) c.fail(what + " holds 0 values for the " + place + " (expected " + num(values) + ")");
            continue;
        }
        if (format == "ascii") {
            double held = 0;
            for (;;) {
                c.skipSpace();
                if (c.peek() < 0 || c.peek() == '<') break;
                const std::string v = c.token(128);
                if (!numberLike(v) && lower(v) != "nan" && lower(v) != "inf" && lower(v) != "-inf")
                    c.fail(what + ": '" + printable(v.substr(0, 40)) + "' at byte " + std::to_string(c.pos) + " is not a number");
                held += 1;
            }
            if (held != values)
                c.fail(what + " holds " + num(held) + " values for the " + place +
                       (comps > 1 ? " (" + std::to_string(comps) + " components each)" : std::string()) + " (expected " +
                       num(values) + ")");
        } else if (format == "binary") {
            const std::uint64_t at = c.pos;
            Base64Prefix p = decodeBase64(c, std::size_t(compressed ? 3 * w : w), c.left());
            double uncompressed = 0, stored = 0, headerBytes = compressed ? 3 * w : w;
            if (p.bytes.size() < std::size_t(headerBytes))
                c.fail("truncated: " + what + " at byte " + std::to_string(at) + " has no complete block header");
            if (!compressed) {
                uncompressed = stored = double(word(p.bytes.data(), w, big));
            } else {
                const std::uint64_t nb = word(p.bytes.data(), w, big), bs = word(p.bytes.data() + w, w, big),
                                    last = word(p.bytes.data() + 2 * w, w, big);
                if (double(nb) * w > double(p.total))
                    c.fail(what + " declares " + std::to_string(nb) + " compressed blocks, more than its data holds");
                c.pos = at;
                p = decodeBase64(c, std::size_t(3 + nb) * std::size_t(w), c.left());
                headerBytes = double(3 + nb) * w;
                uncompressed = nb == 0 ? 0 : double(nb - 1) * double(bs) + double(last ? last : bs);
                for (std::uint64_t b = 0; b < nb; ++b) stored += double(word(p.bytes.data() + (3 + b) * w, w, big));
            }
            if (uncompressed != values * bytes)
                c.fail(what + " holds " + num(uncompressed) + " bytes for the " + place + " (expected " + num(values * bytes) + ")");
            if (stored > double(p.total) - headerBytes)
                c.fail("truncated: " + what + " declares " + num(stored) + " bytes, but holds " + num(double(p.total) - headerBytes));
        } else {
            c.fail(what + " has format '" + printable(format.substr(0, 40)) + "' (expected ascii, binary or appended)");
        }
    }
    if (!haveWhole) c.fail("no <" + h.type + " WholeExtent=...> element (truncated?)");
    if (inPiece) c.fail("truncated: piece " + std::to_string(pieceNo) + " does not end");
    if (pieceNo < 0) c.fail("no Piece in its " + h.type + " (expected at least one)");
    if (!appended.empty())
        c.fail(appended.front().what + " is appended, but the file has no AppendedData (truncated?)");
    return h;
}

// ---- PLOT3D ----

double Plot3dLayout::points() const
{
    double n = 0;
    for (const auto& b : blocks) n += double(b[0]) * double(b[1]) * double(b[2]);
    return n;
}

std::string Plot3dLayout::describe() const
{
    return std::string(bigEndian ? "big-endian" : "little-endian") + (byteCounts ? ", Fortran record markers" : ", no record markers") +
           ", " + std::to_string(blocks.size()) + (blocks.size() == 1 ? " block" : " blocks") + ", " + std::to_string(dimensions) +
           "D, " + std::to_string(precision) + "-byte reals, " + (iblank ? "IBLANK" : "no IBLANK");
}

namespace {

class P3dReader {
public:
    P3dReader(const ByteReadFn& read, std::uint64_t size, bool big) : mRead(read), mSize(size), mBig(big) {}
    /// The int32 at `at`, or nothing past the end.
    std::optional<std::int32_t> at(std::uint64_t off) const
    {
        if (off + 4 > mSize) return std::nullopt;
        unsigned char b[4];
        if (mRead(off, b, 4) != 4) return std::nullopt;
        const std::uint32_t v = mBig ? (std::uint32_t(b[0]) << 24 | std::uint32_t(b[1]) << 16 | std::uint32_t(b[2]) << 8 | b[3])
                                     : (std::uint32_t(b[3]) << 24 | std::uint32_t(b[2]) << 16 | std::uint32_t(b[1]) << 8 | b[0]);
        return std::int32_t(v);
    }

private:
    const ByteReadFn& mRead;
    std::uint64_t mSize;
    bool mBig;
};

/// vtkMultiBlockPLOT3DReaderInternals::CalculateFileSize, in its size_t arithmetic (it wraps).
std::uint64_t vtkFileSize(bool mgrid, int precision, bool blanking, int ndims, bool byteCount, int nGrids, const std::int32_t* dims)
{
    std::uint64_t size = 0;
    if (mgrid) size += byteCount ? 12 : 4;
    size += std::uint64_t(std::int64_t(nGrids) * ndims * 4);
    if (byteCount) size += 8;
    for (int i = 0; i < nGrids; ++i) {
        std::uint64_t npts = 1;
        for (int k = 0; k < ndims; ++k) npts *= std::uint64_t(std::int64_t(dims[ndims * i + k]));
        size += npts * std::uint64_t(ndims) * std::uint64_t(precision);
        if (blanking) size += npts * 4;
        if (byteCount) size += 8;
    }
    return size;
}

/// The same, exactly (no wrap), for a layout whose sizes are checked.
double exactFileSize(const Plot3dLayout& L)
{
    double size = L.multiGrid ? (L.byteCounts ? 12 : 4) : 0;
    size += double(L.blocks.size()) * L.dimensions * 4 + (L.byteCounts ? 8 : 0);
    for (const auto& b : L.blocks) {
        const double n = double(b[0]) * double(b[1]) * double(b[2]);
        size += n * L.dimensions * L.precision + (L.iblank ? n * 4 : 0) + (L.byteCounts ? 8 : 0);
    }
    return size;
}

constexpr int kMaxPlot3dBlocks = 65536;

} // namespace

Plot3dLayout checkPlot3dGrid(const ByteReadFn& read, std::uint64_t fileSize, const std::string& name)
{
    const std::string file = printable(name);
    auto fail = [&](const std::string& m) -> void { throw ValueError(file + ": " + m); };
    if (fileSize < 12)
        fail("holds " + std::to_string(fileSize) + " bytes, too few for a PLOT3D grid (expected a binary xyz file)");
    unsigned char first[12];
    if (read(0, first, 12) != 12) fail("cannot read its first 12 bytes");
    bool binary = false;
    for (unsigned char b : first)
        if (!(std::isdigit(b) || b == '.' || b == ' ' || b == '\r' || b == '\n' || b == '\t')) binary = true;
    if (!binary) fail("looks like an ASCII PLOT3D file, which is not read (expected a binary PLOT3D grid file)");
    Plot3dLayout L;
    L.bigEndian = first[0] == 0 && first[3] != 0;
    const P3dReader r(read, fileSize, L.bigEndian);
    const std::int32_t count = *r.at(0);
    bool detected = true;
    if (count >= -4 && std::uint64_t(4 + std::int64_t(count)) + 4 <= fileSize) {
        const auto c2 = r.at(std::uint64_t(4 + std::int64_t(count)));
        L.byteCounts = c2 && *c2 == count;
    } else {
        detected = false;
    }
    const std::string nothing = "no binary PLOT3D layout that VTK's reader detects fits its " + std::to_string(fileSize) + " bytes";
    if (!detected) fail(nothing + " (its first value " + std::to_string(count) + " is neither a size nor a record length)");
    std::vector<std::int32_t> dims;
    int ng = 1;
    if (L.byteCounts) {
        L.multiGrid = count == 4;
        std::uint64_t off = 0;
        if (L.multiGrid) {
            const auto n = r.at(4);
            if (!n || *n < 1 || *n > kMaxPlot3dBlocks || double(*n) * 12 > double(fileSize))
                fail("declares " + (n ? std::to_string(*n) : std::string("no")) + " blocks (expected 1 to " +
                     std::to_string(kMaxPlot3dBlocks) + " that the file can hold)");
            ng = *n;
            off = 12;
        }
        const auto rec = r.at(off);
        if (!rec) fail("truncated: no record of block sizes at byte " + std::to_string(off));
        const std::int64_t nMax = 3 * std::int64_t(ng);
        L.dimensions = (*rec == nMax * 4 + 8 || *rec == nMax * 4) ? 3 : 2;
        dims.resize(std::size_t(ng) * std::size_t(L.dimensions));
        for (std::size_t i = 0; i < dims.size(); ++i) {
            const auto v = r.at(off + 4 + 4 * i);
            if (!v) fail("truncated: the block sizes end at byte " + std::to_string(fileSize));
            dims[i] = *v;
        }
        for (int a = 0; a < L.dimensions; ++a)
            if (dims[std::size_t(a)] < 1 || dims[std::size_t(a)] > kMaxVolumeSide)
                fail("block 0 size " + std::to_string(dims[std::size_t(a)]) + " along axis " + std::to_string(a) + " (expected " + kSides + ")");
        std::int64_t tot = 1;
        for (int a = 0; a < L.dimensions; ++a) tot *= dims[std::size_t(a)];
        if (double(tot) * (L.dimensions * 8 + 4) > double(INT_MAX))
            fail("block 0 of " + std::to_string(tot) + " points needs a record longer than 2^31 bytes (not read)");
        const auto data = r.at(off + 4 + 4 * dims.size() + 4);
        if (!data) fail("truncated: no coordinate record after the block sizes");
        const std::int64_t d = *data;
        if (d == tot * (L.dimensions * 4 + 4)) L.precision = 4, L.iblank = true;
        else if (d == tot * (L.dimensions * 8 + 4)) L.precision = 8, L.iblank = true;
        else if (d == tot * L.dimensions * 4) L.precision = 4, L.iblank = false;
        else if (d == tot * L.dimensions * 8) L.precision = 8, L.iblank = false;
        else
            fail("its coordinate record of " + std::to_string(d) + " bytes fits no precision or IBLANK for block 0's " +
                 std::to_string(tot) + " points");
    } else {
        std::int32_t g[3];
        for (int i = 0; i < 3; ++i) g[i] = *r.at(4 * std::uint64_t(i));
        bool found = false;
        for (int prec : {4, 8})
            for (int blank : {0, 1})
                for (int nd : {2, 3})
                    if (!found && fileSize == vtkFileSize(false, prec, blank, nd, false, 1, g)) {
                        found = true;
                        L.precision = prec, L.iblank = blank, L.dimensions = nd;
                        dims.assign(g, g + nd);
                    }
        if (!found) {
            L.multiGrid = true;
            const std::int32_t n = count;
            if (n < 1 || n > kMaxPlot3dBlocks || 4 + 12 * std::uint64_t(n) > fileSize)
                fail(nothing + " (as one block of " + std::to_string(g[0]) + "x" + std::to_string(g[1]) + "x" +
                     std::to_string(g[2]) + " points, or as " + std::to_string(n) + " blocks: tried 2D and 3D, 4- and 8-byte reals, "
                     "with and without IBLANK)");
            ng = n;
            std::vector<std::int32_t> all(std::size_t(3 * ng));
            for (std::size_t i = 0; i < all.size(); ++i) all[i] = *r.at(4 + 4 * i);
            for (int prec : {4, 8})
                for (int blank : {0, 1})
                    for (int nd : {2, 3})
                        if (!found && fileSize == vtkFileSize(true, prec, blank, nd, false, ng, all.data())) {
                            found = true;
                            L.precision = prec, L.iblank = blank, L.dimensions = nd;
                            dims.assign(all.begin(), all.begin() + std::ptrdiff_t(nd) * ng);
                        }
            if (!found)
                fail(nothing + " (tried one block of " + std::to_string(g[0]) + "x" + std::to_string(g[1]) + "x" + std::to_string(g[2]) +
                     " points and " + std::to_string(n) + " blocks, 2D and 3D, 4- and 8-byte reals, with and without IBLANK)");
        }
    }
    for (int b = 0; b < ng; ++b) {
        std::array<std::int64_t, 3> s{1, 1, 1};
        for (int a = 0; a < L.dimensions; ++a) {
            const std::int32_t v = dims[std::size_t(b * L.dimensions + a)];
            if (v < 1 || v > kMaxVolumeSide)
                fail("block " + std::to_string(b) + " size " + std::to_string(v) + " along axis " + std::to_string(a) +
                     " (expected " + kSides + ")");
            s[std::size_t(a)] = v;
        }
        L.blocks.push_back(s);
    }
    const double need = exactFileSize(L);
    if (L.byteCounts ? need > double(fileSize) : need != double(fileSize))
        fail("truncated: its layout (" + L.describe() + ") needs " + num(need) + " bytes, but the file holds " + std::to_string(fileSize));
    return L;
}

void checkPlot3dSolution(const Plot3dLayout& grid, const ByteReadFn& read, std::uint64_t fileSize, const std::string& qName,
                         const std::string& gridName)
{
    const std::string file = printable(qName);
    auto fail = [&](const std::string& m) -> void { throw ValueError(file + ": " + m); };
    const P3dReader r(read, fileSize, grid.bigEndian);
    const int bc = grid.byteCounts ? 4 : 0;
    std::uint64_t off = 0;
    const std::string trunc = "truncated: holds " + std::to_string(fileSize) + " bytes, too few for the header of a PLOT3D solution";
    if (grid.multiGrid) {
        off += std::uint64_t(bc);
        const auto n = r.at(off);
        if (!n) fail(trunc);
        if (std::size_t(*n) != grid.blocks.size() || *n < 0)
            fail("declares " + std::to_string(*n) + " blocks, but the grid " + printable(gridName) + " has " +
                 std::to_string(grid.blocks.size()) + " (expected the same)");
        off += 4 + std::uint64_t(bc);
    }
    off += std::uint64_t(bc);
    for (std::size_t b = 0; b < grid.blocks.size(); ++b) {
        std::array<std::int64_t, 3> s{1, 1, 1};
        for (int a = 0; a < grid.dimensions; ++a) {
            const auto v = r.at(off);
            if (!v) fail(trunc);
            s[std::size_t(a)] = *v;
            off += 4;
        }
        if (s != grid.blocks[b])
            fail("block " + std::to_string(b) + " is " + dimsText(s, grid.dimensions) + " points, but the grid " + printable(gridName) +
                 " has " + dimsText(grid.blocks[b], grid.dimensions) + " (expected the same; written for another grid?)");
    }
    off += std::uint64_t(bc);
    double need = double(off);
    for (const auto& b : grid.blocks) {
        const double n = double(b[0]) * double(b[1]) * double(b[2]);
        need += 2.0 * bc + 4.0 * grid.precision;                            // fsmach, alpha, re, time
        need += 2.0 * bc + n * double(grid.dimensions + 2) * grid.precision; // density, momentum, energy
    }
    if (need > double(fileSize))
        fail("truncated: the solution of " + std::to_string(grid.blocks.size()) + (grid.blocks.size() == 1 ? " block" : " blocks") +
             " of " + num(grid.points()) + " points needs " + num(need) + " bytes, but the file holds " + std::to_string(fileSize));
}

} // namespace cubist::volume
