// Pure checks of what volume headers declare (see precheck.h): no file access, no allocation
// in proportion to what a header claims, every count bounded by the bytes really there.
#include <cubist/volume/precheck.h>

#include "detail/strict_int.h"

#include <cubist/core/error.h>
#include <cubist/core/text.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>

namespace cubist::volume {
namespace {

const std::string kSideRange = "1 to " + std::to_string(kMaxVolumeSide);

std::string trim(const std::string& s)
{
    const auto a = s.find_first_not_of(" \t\r\n");
    if (a == std::string::npos) return {};
    const auto b = s.find_last_not_of(" \t\r\n");
    return s.substr(a, b - a + 1);
}

std::string lower(std::string s)
{
    for (auto& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

std::vector<std::string> tokens(const std::string& s)
{
    std::vector<std::string> out;
    std::size_t i = 0;
    while (i < s.size()) {
        while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
        const std::size_t a = i;
        while (i < s.size() && !std::isspace(static_cast<unsigned char>(s[i]))) ++i;
        if (i > a) out.push_back(s.substr(a, i - a));
    }
    return out;
}

using detail::toInt;

/// A finite decimal number; false otherwise.
bool toDouble(const std::string& t, double& v)
{
    if (t.empty() || t.size() > 64) return false;
    char* end = nullptr;
    v = std::strtod(t.c_str(), &end);
    return end == t.c_str() + t.size() && std::isfinite(v);
}

std::string joinDims(const std::int64_t* d, int n)
{
    std::string s;
    for (int i = 0; i < n; ++i) s += (i ? "x" : "") + std::to_string(d[i]);
    return s;
}

std::string bytesText(double b)
{
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.0f", b);
    return buf;
}

/// Sizes of one axis: 1..kMaxVolumeSide each, else ValueError "NAME: KEY V1 V2 ...: ...".
void checkSides(const std::vector<std::string>& values, const std::string& name, const std::string& key,
                std::int64_t* out)
{
    for (std::size_t i = 0; i < values.size(); ++i) {
        std::int64_t v = 0;
        if (!toInt(values[i], v) || v < 1 || v > kMaxVolumeSide) {
            std::string all;
            for (const auto& t : values) all += " " + t;
            throw ValueError(printable(name) + ": " + key + printable(all) + ": size " + printable(values[i]) +
                             " is not an integer from " + kSideRange);
        }
        out[i] = v;
    }
}

/// Splits header text into lines (CR stripped), at most kMaxHeaderBytes of it.
struct Line {
    std::string text;
    std::size_t end = 0; ///< offset just past the line's newline
};

bool nextLine(const std::string& text, std::size_t& pos, Line& line, std::size_t limit)
{
    if (pos >= std::min(text.size(), limit)) return false;
    std::size_t nl = text.find('\n', pos);
    const bool found = nl != std::string::npos && nl < limit;
    if (!found) nl = std::min(text.size(), limit);
    line.text = text.substr(pos, nl - pos);
    if (!line.text.empty() && line.text.back() == '\r') line.text.pop_back();
    line.end = found ? nl + 1 : nl;
    pos = line.end;
    return true;
}

// ---- MetaImage ----

const std::map<std::string, int>& metaTypes()
{
    static const std::map<std::string, int> t = {
        {"MET_CHAR", 1},        {"MET_UCHAR", 1},         {"MET_SHORT", 2},        {"MET_USHORT", 2},
        {"MET_INT", 4},         {"MET_UINT", 4},          {"MET_LONG_LONG", 8},    {"MET_ULONG_LONG", 8},
        {"MET_FLOAT", 4},       {"MET_DOUBLE", 8},        {"MET_CHAR_ARRAY", 1},   {"MET_UCHAR_ARRAY", 1},
        {"MET_SHORT_ARRAY", 2}, {"MET_USHORT_ARRAY", 2},  {"MET_INT_ARRAY", 4},    {"MET_UINT_ARRAY", 4},
        {"MET_LONG_LONG_ARRAY", 8}, {"MET_ULONG_LONG_ARRAY", 8}, {"MET_FLOAT_ARRAY", 4}, {"MET_DOUBLE_ARRAY", 8}};
    return t;
}

bool metaBool(const std::string& v, bool& out)
{
    const std::string l = lower(v);
    if (l == "true" || l == "1") return out = true, true;
    if (l == "false" || l == "0") return out = false, true;
    return false;
}

} // namespace

MetaImageHeader parseMetaImageHeader(const std::string& text, const std::string& name)
{
    const std::string file = printable(name);
    MetaImageHeader h;
    std::map<std::string, std::string> fields; // lower-case key -> value
    std::map<std::string, std::string> spelled; // lower-case key -> as written
    bool ended = false;
    std::size_t pos = 0;
    Line line;
    while (!ended && nextLine(text, pos, line, kMaxHeaderBytes)) {
        const auto eq = line.text.find('=');
        if (eq == std::string::npos) {
            if (trim(line.text).empty()) continue;
            throw ValueError(file + ": header line '" + printable(trim(line.text).substr(0, 60)) +
                             "' is not 'Key = Value' (expected a MetaImage header)");
        }
        const std::string key = trim(line.text.substr(0, eq));
        const std::string value = trim(line.text.substr(eq + 1));
        const std::string k = lower(key);
        if (fields.count(k))
            throw ValueError(file + ": " + printable(key) + " is given twice (expected each field once)");
        fields[k] = value;
        spelled[k] = key;
        if (k == "elementdatafile") { // MetaIO stops reading the header here: the rest is data
            ended = true;
            h.headerBytes = line.end;
        }
    }
    if (!ended)
        throw ValueError(file + ": no ElementDataFile line" +
                         (text.size() >= kMaxHeaderBytes ? " in the first " + std::to_string(kMaxHeaderBytes) + " bytes"
                                                         : std::string()) +
                         " (expected a MetaImage header ending with one)");
    auto get = [&](const char* k) -> const std::string* {
        auto it = fields.find(lower(k));
        return it == fields.end() ? nullptr : &it->second;
    };
    // NDims and DimSize
    const std::string* nd = get("NDims");
    if (!nd) throw ValueError(file + ": no NDims line (expected NDims = 1, 2 or 3)");
    std::int64_t ndims = 0;
    if (!toInt(*nd, ndims) || ndims < 1 || ndims > 3)
        throw ValueError(file + ": NDims = " + printable(*nd) + " (expected 1 to 3 dimensions)");
    h.ndims = int(ndims);
    const std::string* ds = get("DimSize");
    if (!ds) throw ValueError(file + ": no DimSize line (expected " + std::to_string(ndims) + " sizes)");
    const auto dv = tokens(*ds);
    if (dv.size() != std::size_t(ndims))
        throw ValueError(file + ": DimSize has " + std::to_string(dv.size()) + " values for NDims = " +
                         std::to_string(ndims) + " (expected " + std::to_string(ndims) + ")");
    checkSides(dv, name, "DimSize", h.dims.data());
    // arrays whose length follows NDims
    for (const char* k : {"ElementSpacing", "ElementSize", "Offset", "Position", "Origin", "CenterOfRotation"}) {
        const std::string* v = get(k);
        if (!v) continue;
        const auto t = tokens(*v);
        if (t.size() != std::size_t(ndims))
            throw ValueError(file + ": " + k + " has " + std::to_string(t.size()) + " values for NDims = " +
                             std::to_string(ndims) + " (expected " + std::to_string(ndims) + ")");
        for (const auto& x : t) {
            double d = 0;
            if (!toDouble(x, d))
                throw ValueError(file + ": " + k + " value '" + printable(x) + "' is not a finite number");
        }
    }
    for (const char* k : {"TransformMatrix", "Rotation", "Orientation"}) {
        const std::string* v = get(k);
        if (!v) continue;
        const auto t = tokens(*v);
        if (t.size() != std::size_t(ndims * ndims))
            throw ValueError(file + ": " + k + " has " + std::to_string(t.size()) + " values for NDims = " +
                             std::to_string(ndims) + " (expected " + std::to_string(ndims * ndims) + ")");
    }
    // element type and channels
    const std::string* et = get("ElementType");
    if (!et) throw ValueError(file + ": no ElementType line (expected MET_UCHAR, MET_SHORT, MET_FLOAT, ...)");
    const auto& types = metaTypes();
    const auto ti = types.find(*et);
    if (ti == types.end()) {
        if (*et == "MET_LONG" || *et == "MET_ULONG")
            throw ValueError(file + ": ElementType " + *et +
                             " is 4 or 8 bytes depending on the writer (expected MET_INT or MET_LONG_LONG)");
        throw ValueError(file + ": ElementType " + printable(*et) +
                         " is not one of MET_CHAR MET_UCHAR MET_SHORT MET_USHORT MET_INT MET_UINT MET_LONG_LONG "
                         "MET_ULONG_LONG MET_FLOAT MET_DOUBLE");
    }
    h.elementType = *et;
    h.elementBytes = ti->second;
    if (const std::string* ch = get("ElementNumberOfChannels")) {
        std::int64_t c = 0;
        if (!toInt(*ch, c) || c < 1 || c > kMaxChannels)
            throw ValueError(file + ": ElementNumberOfChannels = " + printable(*ch) + " (expected 1 to " +
                             std::to_string(kMaxChannels) + ")");
        h.channels = int(c);
    }
    if (const std::string* hs = get("HeaderSize")) {
        std::int64_t v = 0;
        if (!toInt(*hs, v) || v < -1)
            throw ValueError(file + ": HeaderSize = " + printable(*hs) + " (expected -1 or a byte count of 0 or more)");
        h.headerSize = v;
    }
    for (const char* k : {"BinaryData", "CompressedData", "ElementByteOrderMSB", "BinaryDataByteOrderMSB"}) {
        const std::string* v = get(k);
        bool b = false;
        if (v && !metaBool(*v, b))
            throw ValueError(file + ": " + k + " = " + printable(*v) + " (expected True or False)");
        if (v && std::string(k) == "BinaryData") h.binary = b;
        if (v && std::string(k) == "CompressedData") h.compressed = b;
    }
    if (const std::string* cs = get("CompressedDataSize")) {
        std::int64_t v = 0;
        if (!toInt(*cs, v) || v < 0)
            throw ValueError(file + ": CompressedDataSize = " + printable(*cs) + " (expected a byte count)");
        h.compressedBytes = std::uint64_t(v);
    }
    if (h.compressed && !h.binary)
        throw ValueError(file + ": CompressedData = True with BinaryData = False (expected binary compressed data)");
    // the data file
    const std::string df = *get("ElementDataFile");
    const auto dt = tokens(df);
    if (dt.empty()) throw ValueError(file + ": ElementDataFile is empty (expected LOCAL or a file name)");
    if (dt[0] == "LIST")
        throw ValueError(file + ": ElementDataFile = " + printable(df) +
                         ": lists of data files are not supported (expected LOCAL or one file)");
    if (dt.size() > 1 && df.find('%') != std::string::npos)
        throw ValueError(file + ": ElementDataFile = " + printable(df) +
                         ": file patterns are not supported (expected LOCAL or one file)");
    h.dataFile = df;
    return h;
}

void checkMetaImageData(const MetaImageHeader& h, const std::string& name, std::uint64_t available,
                        const std::string& dataName)
{
    const std::string what = printable(name) + ": header declares " + joinDims(h.dims.data(), h.ndims) +
                             " voxels of " + h.elementType +
                             (h.channels > 1 ? " x " + std::to_string(h.channels) + " channels" : std::string()) +
                             " (" + bytesText(h.dataBytes()) + " bytes)";
    const std::string holds = printable(dataName) + " holds " + std::to_string(available) + " bytes";
    if (!h.binary) {
        // ASCII: every value takes a digit and a separator
        if (h.voxels() * h.channels > (double(available) + 1) / 2)
            throw ValueError(what + " as text, but " + holds + " (too few for that many values)");
        return;
    }
    if (h.compressed) {
        if (h.compressedBytes > available)
            throw ValueError(what + " compressed into " + std::to_string(h.compressedBytes) + " bytes, but " + holds);
        // zlib expands at most about 1032:1
        if (available == 0 || h.dataBytes() > double(available) * 1032.0 + 1024.0)
            throw ValueError(what + " compressed, but " + holds + " (more than zlib can expand them to)");
        return;
    }
    if (h.headerSize < 0) {
        if (h.dataBytes() > double(available))
            throw ValueError(what + " at the end of the file, but " + holds + " (expected at least " +
                             bytesText(h.dataBytes()) + ")");
        return;
    }
    const double need = h.dataBytes() + double(h.headerSize);
    if (need != double(available))
        throw ValueError(what + (h.headerSize > 0 ? " after a " + std::to_string(h.headerSize) + "-byte header"
                                                  : std::string()) +
                         ", but " + holds + " (expected exactly " + bytesText(need) + ")");
}

MetaImageHeader checkMetaImageHeader(const std::string& headerText, const std::string& name,
                                     std::uint64_t dataBytesAvailable)
{
    MetaImageHeader h = parseMetaImageHeader(headerText, name);
    checkMetaImageData(h, name, dataBytesAvailable, name);
    return h;
}

// ---- legacy VTK ----

LegacyVtkHeader checkLegacyVtkHeader(const std::string& text, const std::string& name, std::uint64_t fileSize)
{
    const std::string file = printable(name);
    LegacyVtkHeader h;
    std::size_t pos = 0;
    Line line;
    if (!nextLine(text, pos, line, kMaxHeaderBytes) || line.text.compare(0, 14, "# vtk DataFile") != 0)
        throw ValueError(file + ": no '# vtk DataFile' first line (expected a legacy VTK file)");
    if (!nextLine(text, pos, line, kMaxHeaderBytes)) // the title
        throw ValueError(file + ": ends after its first line (expected a title, ASCII or BINARY, and a DATASET)");
    if (line.text.size() > 256) throw ValueError(file + ": title line longer than 256 characters");
    if (!nextLine(text, pos, line, kMaxHeaderBytes))
        throw ValueError(file + ": ends before ASCII or BINARY (expected a legacy VTK file)");
    const std::string fmt = lower(trim(line.text));
    if (fmt != "ascii" && fmt != "binary")
        throw ValueError(file + ": third line '" + printable(trim(line.text).substr(0, 40)) +
                         "' is not ASCII or BINARY");
    h.binary = fmt == "binary";
    // The rest of the header is read as tokens (VTK's reader does the same), up to POINT_DATA.
    const std::size_t limit = std::min(text.size(), kMaxHeaderBytes);
    auto next = [&](std::string& tok) {
        while (pos < limit && std::isspace(static_cast<unsigned char>(text[pos]))) ++pos;
        const std::size_t a = pos;
        while (pos < limit && !std::isspace(static_cast<unsigned char>(text[pos]))) ++pos;
        tok = text.substr(a, pos - a);
        return !tok.empty();
    };
    std::string tok;
    if (!next(tok) || lower(tok) != "dataset") throw ValueError(file + ": no DATASET line after the format line");
    if (!next(tok) || lower(tok) != "structured_points") {
        const std::string l = lower(tok);
        const std::string what = l == "polydata"            ? " (polygonal data, not a volume)"
                                 : l == "unstructured_grid" ? " (an unstructured grid, which cubist does not resample)"
                                 : l == "field"             ? " (field data only, not a volume)"
                                                            : std::string();
        throw ValueError(file + ": legacy VTK DATASET " + printable(tok.substr(0, 40)) + what +
                         " (expected STRUCTURED_POINTS here; cubist reads legacy VTK STRUCTURED_POINTS, "
                         "RECTILINEAR_GRID and STRUCTURED_GRID)");
    }
    bool haveDims = false;
    while (next(tok)) {
        const std::string k = lower(tok);
        if (k == "dimensions") {
            std::vector<std::string> v(3);
            for (auto& s : v)
                if (!next(s)) throw ValueError(file + ": DIMENSIONS needs three sizes");
            checkSides(v, name, "DIMENSIONS", h.dims.data());
            haveDims = true;
        } else if (k == "spacing" || k == "aspect_ratio" || k == "origin") {
            for (int i = 0; i < 3; ++i) {
                std::string s;
                double d = 0;
                if (!next(s) || !toDouble(s, d))
                    throw ValueError(file + ": " + tok + " needs three finite numbers (got '" + printable(s.substr(0, 40)) + "')");
            }
        } else if (k == "point_data" || k == "cell_data") {
            std::string s;
            std::int64_t n = 0;
            if (!next(s) || !toInt(s, n) || n < 0)
                throw ValueError(file + ": " + tok + " " + printable(s.substr(0, 40)) + " is not a count");
            if (k == "point_data") h.points = n;
            break;
        } else if (k == "field") {
            break; // field data: its arrays are read by VTK and checked after
        } else {
            throw ValueError(file + ": unexpected '" + printable(tok.substr(0, 40)) +
                             "' in the structured points header (expected DIMENSIONS, SPACING, ORIGIN, POINT_DATA)");
        }
    }
    if (!haveDims) throw ValueError(file + ": no DIMENSIONS before the data (expected DIMENSIONS nx ny nz)");
    const double n = h.voxels();
    const std::string dims = std::to_string(h.dims[0]) + " " + std::to_string(h.dims[1]) + " " + std::to_string(h.dims[2]);
    if (h.points >= 0 && double(h.points) != n)
        throw ValueError(file + ": POINT_DATA " + std::to_string(h.points) + " for DIMENSIONS " + dims +
                         " (expected " + bytesText(n) + " points)");
    if (n > double(fileSize))
        throw ValueError(file + ": DIMENSIONS " + dims + " declare " + bytesText(n) + " points, more than the " +
                         std::to_string(fileSize) + " bytes of the file can hold");
    return h;
}

// ---- NRRD ----

double NrrdHeader::samples() const
{
    double n = 1;
    for (auto s : sizes) n *= double(s);
    return n;
}

namespace {
int nrrdTypeBytes(const std::string& t)
{
    static const std::map<std::string, int> m = {
        {"signed char", 1}, {"int8", 1}, {"int8_t", 1}, {"uchar", 1}, {"unsigned char", 1}, {"uint8", 1},
        {"uint8_t", 1}, {"short", 2}, {"short int", 2}, {"signed short", 2}, {"signed short int", 2},
        {"int16", 2}, {"int16_t", 2}, {"ushort", 2}, {"unsigned short", 2}, {"unsigned short int", 2},
        {"uint16", 2}, {"uint16_t", 2}, {"int", 4}, {"signed int", 4}, {"int32", 4}, {"int32_t", 4},
        {"uint", 4}, {"unsigned int", 4}, {"uint32", 4}, {"uint32_t", 4}, {"longlong", 8}, {"long long", 8},
        {"long long int", 8}, {"signed long long", 8}, {"signed long long int", 8}, {"int64", 8},
        {"int64_t", 8}, {"ulonglong", 8}, {"unsigned long long", 8}, {"unsigned long long int", 8},
        {"uint64", 8}, {"uint64_t", 8}, {"float", 4}, {"double", 8}};
    const auto it = m.find(t);
    return it == m.end() ? 0 : it->second;
}
} // namespace

NrrdHeader parseNrrdHeader(const std::string& text, const std::string& name)
{
    const std::string file = printable(name);
    NrrdHeader h;
    std::size_t pos = 0;
    Line line;
    if (!nextLine(text, pos, line, kMaxHeaderBytes) || line.text.compare(0, 4, "NRRD") != 0)
        throw ValueError(file + ": no NRRD magic on the first line (expected NRRD0001 to NRRD0005)");
    std::map<std::string, std::string> fields;
    bool blank = false;
    while (nextLine(text, pos, line, kMaxHeaderBytes)) {
        if (line.text.empty()) {
            blank = true;
            h.headerBytes = line.end;
            break;
        }
        if (line.text[0] == '#') continue;
        if (line.text.find(":=") != std::string::npos) continue; // key/value pairs
        const auto c = line.text.find(':');
        if (c == std::string::npos)
            throw ValueError(file + ": header line '" + printable(line.text.substr(0, 60)) + "' is not 'field: value'");
        const std::string k = lower(trim(line.text.substr(0, c)));
        if (fields.count(k)) throw ValueError(file + ": field '" + printable(k) + "' is given twice");
        fields[k] = trim(line.text.substr(c + 1));
    }
    if (!blank) h.headerBytes = pos;
    auto get = [&](const char* k) -> const std::string* {
        auto it = fields.find(k);
        return it == fields.end() ? nullptr : &it->second;
    };
    const std::string* dim = get("dimension");
    std::int64_t d = 0;
    if (!dim || !toInt(*dim, d) || d < 1 || d > 4)
        throw ValueError(file + ": dimension " + (dim ? printable(*dim) : std::string("missing")) + " (expected 1 to 4)");
    const std::string* sz = get("sizes");
    if (!sz) throw ValueError(file + ": no sizes field (expected " + std::to_string(d) + " sizes)");
    const auto sv = tokens(*sz);
    if (sv.size() != std::size_t(d))
        throw ValueError(file + ": sizes has " + std::to_string(sv.size()) + " values for dimension " +
                         std::to_string(d) + " (expected " + std::to_string(d) + ")");
    h.sizes.resize(sv.size());
    checkSides(sv, name, "sizes", h.sizes.data());
    const std::string* ty = get("type");
    if (!ty) throw ValueError(file + ": no type field");
    h.type = *ty;
    h.typeBytes = nrrdTypeBytes(lower(*ty));
    if (!h.typeBytes)
        throw ValueError(file + ": type '" + printable(*ty) + "' is not a scalar type VTK reads (expected e.g. uchar, short, float, double)");
    const std::string* enc = get("encoding");
    const std::string e = enc ? lower(*enc) : std::string();
    if (e == "raw") h.encoding = "raw";
    else if (e == "ascii" || e == "text" || e == "txt") h.encoding = "ascii";
    else
        throw ValueError(file + ": encoding '" + (enc ? printable(*enc) : std::string("missing")) +
                         "' is not supported (expected raw or ascii)");
    const std::string* df = get("data file");
    if (!df) df = get("datafile");
    if (df) {
        const auto dt = tokens(*df);
        if (dt.empty() || dt[0] == "LIST" || dt.size() > 1)
            throw ValueError(file + ": data file '" + printable(*df) + "' is not one file (lists and patterns are not supported)");
        h.dataFile = *df;
    }
    for (const char* k : {"byte skip", "line skip"})
        if (const std::string* v = get(k)) {
            std::int64_t s = 0;
            if (!toInt(*v, s) || s != 0)
                throw ValueError(file + ": " + k + " " + printable(*v) + " is not supported (expected 0 or none)");
        }
    return h;
}

void checkNrrdData(const NrrdHeader& h, const std::string& name, std::uint64_t available, const std::string& dataName)
{
    std::string dims;
    for (std::size_t i = 0; i < h.sizes.size(); ++i) dims += (i ? "x" : "") + std::to_string(h.sizes[i]);
    const std::string what = printable(name) + ": header declares " + dims + " samples of " + printable(h.type);
    const std::string holds = printable(dataName) + " holds " + std::to_string(available) + " bytes";
    if (h.encoding == "raw") {
        const double need = h.samples() * h.typeBytes;
        if (need > double(available))
            throw ValueError(what + " (" + bytesText(need) + " bytes), but " + holds + " (expected at least " +
                             bytesText(need) + ")");
    } else if (h.samples() > (double(available) + 1) / 2) {
        throw ValueError(what + " as text, but " + holds + " (too few for that many values)");
    }
}

// ---- .vti ----

std::array<std::int64_t, 3> checkVtiHeader(const std::string& text, const std::string& name)
{
    const std::string file = printable(name);
    const std::string head = text.substr(0, std::min(text.size(), kMaxHeaderBytes));
    if (head.find("<VTKFile") == std::string::npos || head.find("ImageData") == std::string::npos)
        throw ValueError(file + ": not a VTK XML ImageData file (no <VTKFile type=\"ImageData\">)");
    const auto at = head.find("WholeExtent=\"");
    if (at == std::string::npos) throw ValueError(file + ": no WholeExtent in its ImageData element");
    const auto a = at + 13;
    const auto b = head.find('"', a);
    if (b == std::string::npos) throw ValueError(file + ": WholeExtent is not terminated (truncated file?)");
    const auto t = tokens(head.substr(a, b - a));
    if (t.size() != 6) throw ValueError(file + ": WholeExtent has " + std::to_string(t.size()) + " values (expected 6)");
    std::array<std::int64_t, 3> dims{};
    for (int i = 0; i < 3; ++i) {
        std::int64_t lo = 0, hi = 0;
        if (!toInt(t[2 * i], lo) || !toInt(t[2 * i + 1], hi) || hi < lo || hi - lo + 1 > kMaxVolumeSide ||
            std::abs(lo) > (std::int64_t(1) << 40))
            throw ValueError(file + ": WholeExtent " + printable(head.substr(a, std::min<std::size_t>(b - a, 120))) +
                             ": each axis must hold " + kSideRange + " points");
        dims[i] = hi - lo + 1;
    }
    return dims;
}

// ---- raw ----

int rawTypeBytes(const std::string& t, const std::string& name)
{
    std::string s = t;
    if (s.size() > 2 && (s.compare(s.size() - 2, 2, "le") == 0 || s.compare(s.size() - 2, 2, "be") == 0))
        s = s.substr(0, s.size() - 2);
    static const std::map<std::string, int> m = {{"uint8", 1},   {"int8", 1},    {"uint16", 2},  {"int16", 2},
                                                 {"uint32", 4},  {"int32", 4},   {"float32", 4}, {"float", 4},
                                                 {"float64", 8}, {"double", 8}};
    const auto it = m.find(s);
    if (it == m.end())
        throw ValueError(printable(name) + ": RawLayout::type '" + printable(t.substr(0, 64)) +
                         "' is not one of uint8 int8 uint16 int16 uint32 int32 float32 float64 "
                         "(with an optional le/be suffix)");
    return it->second;
}

void checkRawLayout(const RawLayout& L, std::uint64_t fileSize, const std::string& name)
{
    const std::string file = printable(name);
    const std::string shape = std::to_string(L.shape[0]) + "x" + std::to_string(L.shape[1]) + "x" + std::to_string(L.shape[2]);
    for (int a = 0; a < 3; ++a)
        if (L.shape[a] < 1 || L.shape[a] > kMaxVolumeSide)
            throw ValueError(file + ": RawLayout::shape " + shape + ": each size must be " + kSideRange);
    const int bytes = rawTypeBytes(L.type, name);
    if (L.headerBytes < 0)
        throw ValueError(file + ": RawLayout::headerBytes " + std::to_string(L.headerBytes) +
                         " is negative (expected 0 or more bytes to skip)");
    // at most 2^60 samples of 8 bytes plus a header below 2^63: exact in 128 bits
    const unsigned __int128 need = (unsigned __int128)std::uint64_t(L.shape[0]) * std::uint64_t(L.shape[1]) *
                                       std::uint64_t(L.shape[2]) * std::uint64_t(bytes) +
                                   (unsigned __int128)std::uint64_t(L.headerBytes);
    if (need != (unsigned __int128)fileSize) {
        auto text = [](unsigned __int128 v) {
            std::string s;
            do {
                s.insert(s.begin(), char('0' + int(v % 10)));
                v /= 10;
            } while (v);
            return s;
        };
        throw ValueError(file + ": holds " + std::to_string(fileSize) + " bytes; RawLayout::shape " + shape + " of " +
                         printable(L.type) +
                         (L.headerBytes ? " after a " + std::to_string(L.headerBytes) + "-byte header" : std::string()) +
                         " needs " + text(need) + " (expected the file to hold exactly that)");
    }
}

// ---- .vdb ----

namespace {

constexpr std::uint32_t kVdbMagic = 0x56444220;
constexpr std::uint32_t kVdbOldestVersion = 213;  // OPENVDB_FILE_VERSION_ROOTNODE_MAP
constexpr std::uint32_t kVdbNewestVersion = 224;  // OPENVDB_FILE_VERSION (OpenVDB 10)
constexpr std::uint32_t kMaxVdbName = 1u << 16;   // metadata and grid names
constexpr std::uint32_t kMaxVdbTypeName = 256;    // metadata, grid and map type names

struct StopWalk {}; // the part of the file given has been walked

class Walker {
public:
    Walker(const VdbReadFn& read, std::uint64_t fileSize, std::uint64_t readable, const std::string& name)
        : mRead(read), mSize(fileSize), mReadable(std::min(readable, fileSize)), mFile(printable(name))
    {
    }
    std::uint64_t pos = 0;

    std::uint64_t left() const { return pos <= mSize ? mSize - pos : 0; }

    /// Throws "truncated" when `n` bytes from pos run past the end of the file.
    void need(std::uint64_t n, const std::string& what) const
    {
        if (n > left())
            throw ValueError(mFile + ": truncated: the " + what + " at byte " + std::to_string(pos) + " needs " +
                             std::to_string(n) + " bytes, but the file ends at " + std::to_string(mSize));
        if (pos + n > mReadable) throw StopWalk{};
    }
    void get(void* out, std::size_t n, const std::string& what)
    {
        need(n, what);
        unsigned char* o = static_cast<unsigned char*>(out);
        if (mRead(pos, o, n) != n)
            throw ValueError(mFile + ": cannot read the " + what + " at byte " + std::to_string(pos));
        pos += n;
    }
    std::uint32_t u32(const std::string& what)
    {
        unsigned char b[4];
        get(b, 4, what);
        return std::uint32_t(b[0]) | std::uint32_t(b[1]) << 8 | std::uint32_t(b[2]) << 16 | std::uint32_t(b[3]) << 24;
    }
    std::int64_t i64(const std::string& what)
    {
        unsigned char b[8];
        get(b, 8, what);
        std::uint64_t v = 0;
        for (int i = 7; i >= 0; --i) v = v << 8 | b[i];
        return std::int64_t(v);
    }
    void skip(std::uint64_t n, const std::string& what)
    {
        need(n, what);
        pos += n;
    }
    /// A length-prefixed string of at most `cap` bytes (and no more than the file has left).
    std::string str(std::uint32_t cap, const std::string& what)
    {
        const std::uint64_t at = pos;
        const std::uint32_t n = u32(what + " length");
        if (n > left())
            throw ValueError(mFile + ": truncated or corrupt: the " + what + " at byte " + std::to_string(at) +
                             " is " + std::to_string(n) + " bytes long, but the file ends " +
                             std::to_string(left()) + " bytes later");
        if (n > cap)
            throw ValueError(mFile + ": " + what + " length " + std::to_string(n) + " at byte " + std::to_string(at) +
                             " is more than the " + std::to_string(cap) + " allowed (corrupt file?)");
        std::string s(n, '\0');
        if (n) get(s.data(), n, what);
        return s;
    }
    [[noreturn]] void fail(const std::string& msg) const { throw ValueError(mFile + ": " + msg); }
    const std::string& file() const { return mFile; }
    std::uint64_t size() const { return mSize; }

private:
    const VdbReadFn& mRead;
    std::uint64_t mSize, mReadable;
    std::string mFile;
};

/// The value size every registered fixed-size metadata type must have (0: any size).
int fixedMetaSize(const std::string& type)
{
    static const std::map<std::string, int> m = {
        {"bool", 1},   {"int32", 4},  {"int64", 8},  {"float", 4},  {"double", 8},  {"vec2i", 8},
        {"vec2s", 8},  {"vec2d", 16}, {"vec3i", 12}, {"vec3s", 12}, {"vec3d", 24},  {"vec4i", 16},
        {"vec4s", 16}, {"vec4d", 32}, {"mat4s", 64}, {"mat4d", 128}};
    const auto it = m.find(type);
    return it == m.end() ? 0 : it->second;
}

/// OpenVDB's delay-load metadata: a leaf count and blosc or raw masks and sizes. Its reader
/// sizes vectors by the count and by the blosc headers, so both are bounded here.
void checkDelayedLoad(Walker& w, std::uint32_t size, const std::string& where)
{
    if (size == 0) return;
    const std::uint64_t start = w.pos, end = w.pos + size;
    auto bad = [&](const std::string& m) { w.fail(where + " (delay-load metadata) " + m); };
    if (size < 8) bad("is " + std::to_string(size) + " bytes (expected at least 8)");
    const std::uint32_t count = w.u32(where + " leaf count");
    // every leaf takes more than 16 bytes of the file
    if (count > w.size() / 16 + 1) bad("counts " + std::to_string(count) + " leaves, more than the file can hold");
    auto blosc = [&](std::uint32_t bytes, std::uint64_t elem) {
        if (bytes < 16) bad("has a " + std::to_string(bytes) + "-byte compressed block (expected at least 16)");
        if (w.pos + bytes > end) bad("has a compressed block past its end");
        unsigned char hdr[16];
        w.get(hdr, 16, where + " blosc header");
        const std::uint32_t nbytes = std::uint32_t(hdr[4]) | std::uint32_t(hdr[5]) << 8 | std::uint32_t(hdr[6]) << 16 |
                                     std::uint32_t(hdr[7]) << 24;
        // OpenVDB pads small blocks to 128 bytes before compressing them
        const std::uint64_t want = std::uint64_t(count) * elem;
        if (nbytes < want || nbytes > std::max<std::uint64_t>(want, 128))
            bad("block expands to " + std::to_string(nbytes) + " bytes (expected " + std::to_string(want) + ")");
        w.skip(bytes - 16, where + " blosc block");
    };
    const std::uint32_t maskBytes = w.u32(where + " mask size");
    if (maskBytes > 0) blosc(maskBytes, 1);
    else {
        if (w.pos + count > end) bad("masks run past its end");
        w.skip(count, where + " masks");
    }
    if (w.pos + 4 > end) bad("ends before its sizes field");
    const std::uint32_t sizesBytes = w.u32(where + " sizes size");
    if (sizesBytes != 0xffffffffu) {
        if (sizesBytes > 0) blosc(sizesBytes, 8);
        else {
            if (w.pos + std::uint64_t(count) * 8 > end) bad("sizes run past its end");
            w.skip(std::uint64_t(count) * 8, where + " sizes");
        }
    }
    if (w.pos > end) bad("is longer than its declared " + std::to_string(size) + " bytes");
    w.pos = start + size;
}

void walkMeta(Walker& w, const std::string& what)
{
    const std::uint64_t at = w.pos;
    const std::uint32_t count = w.u32(what + " count");
    // each entry holds at least a name length, a type name length and a value size
    if (count > w.left() / 12)
        w.fail("truncated or corrupt: " + what + " count " + std::to_string(count) + " at byte " + std::to_string(at) + " is more than the " +
               std::to_string(w.left()) + " bytes left can hold (at most " + std::to_string(w.left() / 12) + ")");
    for (std::uint32_t i = 0; i < count; ++i) {
        const std::string entry = what + " entry " + std::to_string(i);
        const std::string name = w.str(kMaxVdbName, entry + " name");
        if (name.empty()) w.fail(entry + " has an empty name (expected a metadata name)");
        const std::string type = w.str(kMaxVdbTypeName, entry + " type name");
        const std::string where = what + " '" + printable(name.substr(0, 64)) + "'";
        const std::uint64_t vat = w.pos;
        const std::uint32_t size = w.u32(where + " value size");
        if (size > w.left())
            w.fail("truncated or corrupt: " + where + " value size " + std::to_string(size) + " at byte " +
                   std::to_string(vat) + " is more than the " + std::to_string(w.left()) + " bytes left in the file");
        const int fixed = fixedMetaSize(type);
        if (fixed && std::uint32_t(fixed) != size)
            w.fail(where + " of type " + printable(type) + " has a " + std::to_string(size) + "-byte value (expected " +
                   std::to_string(fixed) + ")");
        if (type == "__delayedload") checkDelayedLoad(w, size, where);
        else w.skip(size, where + " value");
    }
}

VdbHeaderInfo walkVdb(const VdbReadFn& read, std::uint64_t fileSize, std::uint64_t readable, const std::string& name)
{
    Walker w(read, fileSize, readable, name);
    VdbHeaderInfo info;
    try {
        if (fileSize < 8) w.fail("truncated: " + std::to_string(fileSize) + " bytes, too short for an OpenVDB file");
        const std::int64_t magic = w.i64("magic number");
        if (magic != std::int64_t(kVdbMagic)) w.fail("not an OpenVDB file (no VDB magic number at its start)");
        info.fileVersion = w.u32("file format version");
        if (info.fileVersion < kVdbOldestVersion || info.fileVersion > kVdbNewestVersion)
            w.fail("file format version " + std::to_string(info.fileVersion) + " (this build reads " +
                   std::to_string(kVdbOldestVersion) + " to " + std::to_string(kVdbNewestVersion) + ")");
        info.libraryMajor = w.u32("library major version");
        info.libraryMinor = w.u32("library minor version");
        if (info.libraryMajor > 99 || info.libraryMinor > 999)
            w.fail("library version " + std::to_string(info.libraryMajor) + "." + std::to_string(info.libraryMinor) +
                   " is not an OpenVDB version");
        unsigned char offsets = 0;
        w.get(&offsets, 1, "grid offsets flag");
        if (!offsets)
            w.fail("written as a stream without grid offsets (expected a .vdb file written by OpenVDB's io::File)");
        if (info.fileVersion >= 220 && info.fileVersion < 222) w.skip(1, "compression flag");
        w.skip(info.fileVersion >= 218 ? 36 : 16, "UUID");
        walkMeta(w, "file metadata");
        const std::uint64_t countAt = w.pos;
        const std::uint32_t count = w.u32("grid count");
        // a descriptor holds two or three string lengths and three offsets
        const std::uint64_t minDescriptor = (info.fileVersion >= 216 ? 12 : 8) + 24;
        if (std::int32_t(count) < 0 || count > w.left() / minDescriptor)
            w.fail("truncated or corrupt: grid count " + std::to_string(count) + " at byte " + std::to_string(countAt) +
                   " is more than the " + std::to_string(w.left()) + " bytes left can describe");
        info.gridCount = count;
        for (std::uint32_t g = 0; g < count; ++g) {
            const std::string gw = "grid " + std::to_string(g);
            const std::string gridName = w.str(kMaxVdbName, gw + " name");
            const std::string gridType = w.str(kMaxVdbTypeName, gw + " type name");
            if (info.fileVersion >= 216) w.str(kMaxVdbName, gw + " instance parent name");
            const std::int64_t gridPos = w.i64(gw + " data offset");
            const std::int64_t blockPos = w.i64(gw + " block offset");
            const std::int64_t endPos = w.i64(gw + " end offset");
            const std::string where = "grid '" + printable(gridName.substr(0, 64)) + "'";
            if (gridType.compare(0, 5, "Tree_") != 0)
                w.fail(where + " has type '" + printable(gridType.substr(0, 64)) + "' (expected an OpenVDB tree type)");
            if (gridPos < std::int64_t(w.pos) || blockPos < gridPos || endPos < blockPos ||
                std::uint64_t(endPos) > fileSize)
                w.fail(where + " has offsets " + std::to_string(gridPos) + ", " + std::to_string(blockPos) + ", " +
                       std::to_string(endPos) + " (expected increasing offsets from byte " + std::to_string(w.pos) +
                       " within the " + std::to_string(fileSize) + "-byte file; truncated or corrupt)");
            info.gridNames.push_back(gridName);
            info.gridTypes.push_back(gridType);
            // the grid's own metadata and transform, as readAllGridMetadata reads them
            w.pos = std::uint64_t(gridPos);
            if (info.fileVersion >= 222) w.skip(4, where + " compression flags");
            walkMeta(w, where + " metadata");
            if (info.fileVersion >= 216) {
                const std::string map = w.str(kMaxVdbTypeName, where + " transform type");
                if (map.empty()) w.fail(where + " has an empty transform type");
            }
            if (w.pos > std::uint64_t(blockPos))
                w.fail(where + " metadata runs to byte " + std::to_string(w.pos) + ", past its data at byte " +
                       std::to_string(blockPos));
            w.pos = std::uint64_t(endPos);
        }
    } catch (const StopWalk&) {
        // the prefix given has been checked; the rest is the caller's to read
    }
    return info;
}

} // namespace

VdbHeaderInfo checkVdbHeader(const VdbReadFn& read, std::uint64_t fileSize, const std::string& name)
{
    return walkVdb(read, fileSize, fileSize, name);
}

VdbHeaderInfo checkVdbHeader(const unsigned char* bytes, std::size_t n, std::uint64_t fileSize, const std::string& name)
{
    const std::uint64_t have = std::min<std::uint64_t>(n, fileSize);
    const VdbReadFn read = [&](std::uint64_t off, unsigned char* buf, std::size_t len) -> std::size_t {
        if (off >= have) return 0;
        const std::size_t k = std::size_t(std::min<std::uint64_t>(len, have - off));
        std::memcpy(buf, bytes + off, k);
        return k;
    };
    return walkVdb(read, fileSize, have, name);
}

} // namespace cubist::volume
