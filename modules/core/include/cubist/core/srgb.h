#pragma once
// Exact sRGB transfer functions (IEC 61966-2-1) and code tables. Decoding an 8- or 16-bit
// code to linear light and encoding back round-trips every code exactly.
#include <cmath>
#include <cstdint>
#include <vector>

namespace cubist {

inline double srgbToLinear(double v)
{
    return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
}

inline double linearToSrgb(double v)
{
    return v <= 0.0031308 ? v * 12.92 : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
}

/// Linear values for every code of a `bits`-deep sRGB channel (8 or 16); built once.
const std::vector<float>& srgbDecodeTable(int bits);

/// Encodes linear light (clamped to [0, 1]) to the nearest sRGB code of 2^bits - 1 levels.
inline std::uint16_t encodeSrgb(float linear, int bits)
{
    const double maxCode = double((1u << bits) - 1);
    const double v = linear <= 0.0f ? 0.0 : (linear >= 1.0f ? 1.0 : linearToSrgb(linear));
    return std::uint16_t(std::lround(v * maxCode));
}

} // namespace cubist
