#pragma once
// The strict decimal integer of the header checks (precheck.cpp, precheck_grids.cpp).
#include <cstdint>
#include <string>

namespace cubist::volume::detail {

/// A strict decimal integer (optional sign, 1 to 18 digits, so no wrap); false otherwise.
inline bool toInt(const std::string& t, std::int64_t& v)
{
    std::size_t i = 0;
    bool neg = false;
    if (i < t.size() && (t[i] == '+' || t[i] == '-')) neg = t[i++] == '-';
    if (i == t.size() || t.size() - i > 18) return false;
    std::int64_t r = 0;
    for (; i < t.size(); ++i) {
        if (t[i] < '0' || t[i] > '9') return false;
        r = r * 10 + (t[i] - '0');
    }
    v = neg ? -r : r;
    return true;
}

} // namespace cubist::volume::detail
