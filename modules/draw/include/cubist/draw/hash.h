#pragma once
// Stable random numbers from an id and a salt, shared by the built-in brushes (whose pixels
// data-samples/brushes/ fixes) and the styles' per-solid jitters.
#include <cstdint>

namespace cubist::draw {

/// Uniform in [0, 1) from an id and a salt (splitmix64 finaliser): stable across frames.
inline double unit(std::uint64_t id, std::uint64_t salt)
{
    std::uint64_t a = id * 0x9e3779b97f4a7c15ULL + salt * 0xbf58476d1ce4e5b9ULL + 0x94d049bb133111ebULL;
    a ^= a >> 30;
    a *= 0xbf58476d1ce4e5b9ULL;
    a ^= a >> 27;
    a *= 0x94d049bb133111ebULL;
    a ^= a >> 31;
    return double(a >> 11) * (1.0 / 9007199254740992.0);
}

} // namespace cubist::draw
