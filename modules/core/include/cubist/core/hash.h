#pragma once
// FNV-1a 64-bit: the checksum of solids files and the key of cached fields. Not for security.
#include <cstdint>
#include <string>

namespace cubist {

inline std::uint64_t fnv1a64(const std::string& s)
{
    std::uint64_t h = 1469598103934665603ull;
    for (unsigned char c : s) {
        h ^= c;
        h *= 1099511628211ull;
    }
    return h;
}

} // namespace cubist
