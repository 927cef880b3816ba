#include <cubist/core/error.h>
#include <cubist/core/srgb.h>

namespace cubist {

static std::vector<float> makeTable(int bits)
{
    const std::uint32_t n = 1u << bits;
    std::vector<float> t(n);
    for (std::uint32_t c = 0; c < n; ++c) t[c] = float(srgbToLinear(double(c) / double(n - 1)));
    return t;
}

const std::vector<float>& srgbDecodeTable(int bits)
{
    static const std::vector<float> t8 = makeTable(8);
    static const std::vector<float> t16 = makeTable(16);
    if (bits == 8) return t8;
    if (bits == 16) return t16;
    throw ValueError("sRGB table: " + std::to_string(bits) + " bits, expected 8 or 16");
}

} // namespace cubist
