// Textures from files: brush masks and modulation images (the style module never opens a
// file; the pipeline loads what a style file names and hands it over).
#include <cubist/pipeline/assets.h>

#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/core/memory.h>
#include <cubist/core/text.h>
#include <cubist/draw/brushes.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cctype>
#include <cstring>
#include <fstream>
#include <optional>
#include <sstream>
#include <opencv2/imgcodecs.hpp>
#include <utility>

namespace cubist::pipeline {

using draw::Texture;
using draw::TexturePtr;

namespace {

/// Bytes [at, at + n) of a file (fewer at its end).
std::string bytesAt(std::ifstream& in, std::uint64_t at, std::size_t n)
{
    std::string b(n, '\0');
    in.clear();
    in.seekg(std::streamoff(at));
    in.read(b.data(), std::streamsize(n));
    b.resize(std::size_t(std::max<std::streamsize>(0, in.gcount())));
    return b;
}

std::uint32_t be(const std::string& b, std::size_t at, int n)
{
    std::uint32_t v = 0;
    for (int k = 0; k < n; ++k) v = (v << 8) | static_cast<unsigned char>(b[at + std::size_t(k)]);
    return v;
}
std::uint32_t le(const std::string& b, std::size_t at, int n)
{
    std::uint32_t v = 0;
    for (int k = n - 1; k >= 0; --k) v = (v << 8) | static_cast<unsigned char>(b[at + std::size_t(k)]);
    return v;
}

/// Width and height from the header of a PNG, JPEG, BMP, PNM, TIFF or WebP file, without
/// decoding it; nothing for other formats (or headers this cannot follow).
std::optional<std::pair<double, double>> imageHeaderSize(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    if (!in) return std::nullopt;
    const std::string h = bytesAt(in, 0, 32);
    if (h.size() >= 24 && h.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0 && h.compare(12, 4, "IHDR") == 0)
        return std::make_pair(double(be(h, 16, 4)), double(be(h, 20, 4)));
    if (h.size() >= 26 && h.compare(0, 2, "BM") == 0) {
        const auto w = std::int32_t(le(h, 18, 4)), hh = std::int32_t(le(h, 22, 4));
        return std::make_pair(std::fabs(double(w)), std::fabs(double(hh)));
    }
    if (h.size() >= 30 && h.compare(0, 4, "RIFF") == 0 && h.compare(8, 4, "WEBP") == 0) {
        if (h.compare(12, 4, "VP8X") == 0) return std::make_pair(double(le(h, 24, 3) + 1), double(le(h, 27, 3) + 1));
        if (h.compare(12, 4, "VP8L") == 0) {
            const std::uint32_t b = le(h, 21, 4);
            return std::make_pair(double((b & 0x3fff) + 1), double(((b >> 14) & 0x3fff) + 1));
        }
        if (h.compare(12, 4, "VP8 ") == 0) return std::make_pair(double(le(h, 26, 2) & 0x3fff), double(le(h, 28, 2) & 0x3fff));
        return std::nullopt;
    }
    if (h.size() >= 8 && (h.compare(0, 4, "II*\0") == 0 || h.compare(0, 4, "MM\0*") == 0)) {
        const bool little = h[0] == 'I';
        auto get = [&](const std::string& b, std::size_t at, int n) { return little ? le(b, at, n) : be(b, at, n); };
        const std::uint32_t ifd = get(h, 4, 4);
        const std::string c = bytesAt(in, ifd, 2);
        if (c.size() < 2) return std::nullopt;
        const std::uint32_t count = std::min<std::uint32_t>(get(c, 0, 2), 4096);
        const std::string e = bytesAt(in, std::uint64_t(ifd) + 2, std::size_t(count) * 12);
        double w = -1, hh = -1;
        for (std::size_t k = 0; k + 12 <= e.size(); k += 12) {
            const std::uint32_t tag = get(e, k, 2), type = get(e, k + 2, 2);
            const double v = type == 3 ? double(get(e, k + 8, 2)) : double(get(e, k + 8, 4));
            if (tag == 256) w = v;
            if (tag == 257) hh = v;
        }
        if (w >= 0 && hh >= 0) return std::make_pair(w, hh);
        return std::nullopt;
    }
    if (h.size() >= 3 && h[0] == 'P' && h[1] >= '1' && h[1] <= '6') {
        const std::string t = bytesAt(in, 2, 4096);
        double v[2];
        std::size_t i = 0;
        for (int k = 0; k < 2; ++k) {
            while (i < t.size() && (std::isspace(static_cast<unsigned char>(t[i])) || t[i] == '#')) {
                if (t[i] == '#')
                    while (i < t.size() && t[i] != '\n') ++i;
                else
                    ++i;
            }
            double x = 0;
            bool any = false;
            while (i < t.size() && t[i] >= '0' && t[i] <= '9') x = x * 10 + (t[i++] - '0'), any = true;
            if (!any) return std::nullopt;
            v[k] = x;
        }
        return std::make_pair(v[0], v[1]);
    }
    if (h.size() >= 4 && static_cast<unsigned char>(h[0]) == 0xFF && static_cast<unsigned char>(h[1]) == 0xD8) {
        std::uint64_t at = 2;
        for (int segments = 0; segments < 10000; ++segments) { // the markers up to the frame header
            const std::string m = bytesAt(in, at, 9);
            if (m.size() < 4 || static_cast<unsigned char>(m[0]) != 0xFF) return std::nullopt;
            const unsigned marker = static_cast<unsigned char>(m[1]);
            if (marker == 0xFF) { // fill byte
                ++at;
                continue;
            }
            if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD8)) {
                at += 2;
                continue;
            }
            const bool sof = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
            if (sof) {
                if (m.size() < 9) return std::nullopt;
                return std::make_pair(double(be(m, 7, 2)), double(be(m, 5, 2)));
            }
            if (marker == 0xD9 || marker == 0xDA) return std::nullopt; // end, or scan data before a frame header
            at += 2 + be(m, 2, 2);
        }
        return std::nullopt;
    }
    return std::nullopt;
}

/// Memory an image of w x h takes: decoded (up to 4 channels of 16 bits) and as a float mask.
constexpr double kImageBytesPerPixel = 8 + 4;

void checkImageMemory(double w, double h, const std::string& path)
{
    std::ostringstream s;
    s << printable(path) << ": a " << std::fixed;
    s.precision(0);
    s << w << "x" << h << " image";
    checkMemory(w * h * kImageBytesPerPixel, s.str());
}

} // namespace

TexturePtr loadMask(const std::string& path)
{
    requireRegularFile(path, "image");
    // measured from its header before it is decoded: a small file may claim a huge image
    if (const auto size = imageHeaderSize(path)) checkImageMemory(size->first, size->second, path);
    cv::Mat m;
    try {
        m = cv::imread(path, cv::IMREAD_UNCHANGED);
    } catch (const cv::Exception& e) {
        throw IoError(printable(path) + ": cannot decode image (corrupt or not an image OpenCV reads)");
    }
    if (m.empty()) throw IoError(printable(path) + ": cannot decode image (corrupt or not an image)");
    if (m.depth() != CV_8U && m.depth() != CV_16U)
        throw IoError(printable(path) + ": unsupported pixel type (expected an 8- or 16-bit image)");
    checkImageMemory(m.cols, m.rows, path); // formats whose header is not read above
    const double maxCode = m.depth() == CV_8U ? 255.0 : 65535.0;
    const int ch = std::min(m.channels(), 3); // alpha, if any, is ignored
    auto t = std::make_shared<Texture>();
    t->width = m.cols;
    t->height = m.rows;
    t->channels = 1;
    t->name = path;
    t->data.resize(std::size_t(m.cols) * m.rows);
    for (int y = 0; y < m.rows; ++y)
        for (int x = 0; x < m.cols; ++x) {
            double s = 0;
            for (int c = 0; c < ch; ++c)
                s += m.depth() == CV_8U ? m.ptr<std::uint8_t>(y)[x * m.channels() + c]
                                        : m.ptr<std::uint16_t>(y)[x * m.channels() + c];
            t->data[std::size_t(y) * m.cols + x] = float(s / ch / maxCode);
        }
    return t;
}

TexturePtr textureByName(const std::string& n)
{
    if (n.empty() || n == "none") return nullptr;
    if (draw::isBuiltinTexture(n)) return draw::builtinTexture(n);
    return loadMask(n);
}

std::map<std::string, TexturePtr> loadStyleTextures(const style::StyleParams& p)
{
    // Only the chosen style's images: another style's keys in the same file are not read.
    std::vector<std::string> names;
    if (p.style == style::StyleKind::Paint) {
        names = p.paint.atlas;
        names.push_back(p.paint.texture);
    } else if (p.style == style::StyleKind::Voronoi) {
        names.push_back(p.voronoi.texture);
    } else if (p.style == style::StyleKind::Shards) {
        names.push_back(p.shards.texture);
    }
    std::map<std::string, TexturePtr> out;
    for (const auto& n : names)
        if (!n.empty() && n != "none" && !draw::isBuiltinTexture(n) && !out.count(n)) out[n] = loadMask(n);
    return out;
}

} // namespace cubist::pipeline
