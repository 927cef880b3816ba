// OpenEXR frame sequences: half or float channels R,G,B[,A] or Y[,A], taken as linear light.
#include "detail/loaders.h"

#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/core/memory.h>
#include <cubist/volume/precheck.h>

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfInputFile.h>
#include <ImfHeader.h>
#include <Iex.h>

namespace cubist::volume::detail {
namespace {

const char* pixelTypeName(Imf::PixelType t)
{
    switch (t) {
    case Imf::HALF: return "HALF";
    case Imf::FLOAT: return "FLOAT";
    case Imf::UINT: return "UINT";
    default: return "unknown";
    }
}

void readExr(const std::string& file, int& w, int& h, std::vector<float>& rgb,
             std::vector<float>& alpha, bool& hasAlpha)
{
    try {
        Imf::InputFile in(file.c_str());
        const Imf::Header& hdr = in.header();
        const Imath::Box2i dw = hdr.dataWindow();
        const std::int64_t w64 = std::int64_t(dw.max.x) - dw.min.x + 1, h64 = std::int64_t(dw.max.y) - dw.min.y + 1;
        if (w64 < 1 || h64 < 1 || w64 > kMaxVolumeSide || h64 > kMaxVolumeSide)
            throw IoError(printable(file) + ": data window is " + std::to_string(w64) + "x" + std::to_string(h64) +
                          " pixels (expected each side 1 to " + std::to_string(kMaxVolumeSide) + ")");
        w = int(w64);
        h = int(h64);
        checkMemory(double(w) * h * 4 * sizeof(float) * 2,
                    printable(file) + ": a " + std::to_string(w) + "x" + std::to_string(h) + " frame");
        const Imf::ChannelList& chans = hdr.channels();
        auto need = [&](const char* name) -> const Imf::Channel* {
            const Imf::Channel* c = chans.findChannel(name);
            if (c && c->type != Imf::HALF && c->type != Imf::FLOAT)
                throw ValueError(printable(file) + ": channel " + name + " has unsupported pixel type " +
                                 pixelTypeName(c->type) + "; expected HALF or FLOAT");
            if (c && (c->xSampling != 1 || c->ySampling != 1))
                throw ValueError(printable(file) + ": channel " + name +
                                 " is subsampled; expected full-resolution channels");
            return c;
        };
        const bool rgbPresent = need("R") && need("G") && need("B");
        const bool yPresent = need("Y") != nullptr;
        if (!rgbPresent && !yPresent)
            throw ValueError(printable(file) + ": no R,G,B or Y channels (expected an RGB(A) or Y(A) image)");
        hasAlpha = need("A") != nullptr;
        const std::size_t n = std::size_t(w) * h;
        rgb.assign(n * 3, 0.0f);
        alpha.assign(hasAlpha ? n : 0, 1.0f);
        Imf::FrameBuffer fb;
        const std::size_t xs = sizeof(float) * 3, ys = xs * std::size_t(w);
        char* base = reinterpret_cast<char*>(rgb.data()) - dw.min.x * long(xs) - dw.min.y * long(ys);
        if (rgbPresent) {
            fb.insert("R", Imf::Slice(Imf::FLOAT, base, xs, ys));
            fb.insert("G", Imf::Slice(Imf::FLOAT, base + sizeof(float), xs, ys));
            fb.insert("B", Imf::Slice(Imf::FLOAT, base + 2 * sizeof(float), xs, ys));
        } else {
            fb.insert("Y", Imf::Slice(Imf::FLOAT, base, xs, ys));
        }
        if (hasAlpha) {
            const std::size_t axs = sizeof(float), ays = axs * std::size_t(w);
            char* abase = reinterpret_cast<char*>(alpha.data()) - dw.min.x * long(axs) -
                          dw.min.y * long(ays);
            fb.insert("A", Imf::Slice(Imf::FLOAT, abase, axs, ays));
        }
        in.setFrameBuffer(fb);
        in.readPixels(dw.min.y, dw.max.y);
        if (!rgbPresent)
            for (std::size_t i = 0; i < n; ++i) rgb[i * 3 + 1] = rgb[i * 3 + 2] = rgb[i * 3];
    } catch (const Iex::BaseExc&) {
        throw IoError(printable(file) + ": cannot read EXR (corrupt, truncated or not an OpenEXR file)");
    }
}

} // namespace

Cube loadExrSequence(const std::string& path, const LoadOptions& opts)
{
    return loadSequence(path, exrExtensions(), opts, [](const std::string& file, DecodedFrame& f) {
        requireRegularFile(file, "EXR image");
        readExr(file, f.width, f.height, f.rgb, f.alpha, f.hasAlpha);
    });
}

} // namespace cubist::volume::detail
