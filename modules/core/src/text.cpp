#include <cubist/core/error.h>
#include <cubist/core/text.h>

#include <cmath>
#include <cstdio>
#include <regex>
#include <stdexcept>

namespace cubist {
namespace {
int toInt(const std::string& s, const std::string& what, const std::string& whole)
{
    std::size_t used = 0;
    int v = 0;
    try {
        v = std::stoi(s, &used);
    } catch (const std::exception&) {
        used = 0;
    }
    if (used != s.size() || s.empty())
        throw ValueError(what + " " + whole + ": '" + s + "' is not an integer");
    return v;
}

double toDouble(const std::string& s, const std::string& what, const std::string& whole)
{
    std::size_t used = 0;
    double v = 0;
    try {
        v = std::stod(s, &used);
    } catch (const std::exception&) {
        used = 0;
    }
    if (used != s.size() || s.empty() || !std::isfinite(v))
        throw ValueError(what + " " + whole + ": '" + s + "' is not a finite number");
    return v;
}
} // namespace

std::string printable(const std::string& s)
{
    std::string out;
    out.reserve(s.size());
    static const char* hex = "0123456789abcdef";
    for (unsigned char c : s) {
        if (c == '\n') out += "\\n";
        else if (c == '\r') out += "\\r";
        else if (c == '\t') out += "\\t";
        else if (c < 0x20 || c == 0x7f) {
            out += "\\x";
            out += hex[c >> 4];
            out += hex[c & 15];
        } else {
            out += char(c);
        }
    }
    return out;
}

long long parseInteger(const std::string& text, const std::string& what, long long lo, long long hi)
{
    const std::string range = " (expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "])";
    std::size_t i = 0;
    bool neg = false;
    if (i < text.size() && (text[i] == '+' || text[i] == '-')) neg = text[i++] == '-';
    if (i == text.size()) throw ValueError(what + " " + printable(text) + ": not an integer" + range);
    unsigned long long v = 0;
    const unsigned long long cap = (unsigned long long)(9223372036854775807LL) + (neg ? 1u : 0u);
    for (; i < text.size(); ++i) {
        const char c = text[i];
        if (c < '0' || c > '9') throw ValueError(what + " " + printable(text) + ": not an integer" + range);
        const unsigned d = unsigned(c - '0');
        if (v > (cap - d) / 10) throw ValueError(what + " " + printable(text) + ": out of range" + range);
        v = v * 10 + d;
    }
    const long long r = neg ? (v == cap && neg ? (-9223372036854775807LL - 1) : -(long long)v) : (long long)v;
    if (r < lo || r > hi) throw ValueError(what + " " + printable(text) + ": out of range" + range);
    return r;
}

std::vector<std::string> split(const std::string& text, char sep)
{
    std::vector<std::string> out;
    std::string cur;
    for (char c : text) {
        if (c == sep) {
            out.push_back(cur);
            cur.clear();
        } else {
            cur += c;
        }
    }
    out.push_back(cur);
    return out;
}

FrameRange parseFrameRange(const std::string& text, const std::string& what)
{
    FrameRange r;
    const auto colon = text.find(':');
    if (colon == std::string::npos) {
        r.first = r.last = toInt(text, what, text);
    } else {
        const std::string a = text.substr(0, colon), b = text.substr(colon + 1);
        r.first = a.empty() ? 0 : toInt(a, what, text);
        r.last = b.empty() ? -1 : toInt(b, what, text);
    }
    if (r.first < 0) throw ValueError(what + " " + text + ": first frame must be >= 0");
    // One cap for every frame number a user gives (the README's limits): 10^6 frames is
    // over 9 hours at 30 fps, and anything above is a typo or an attack.
    constexpr int kMaxFrame = 1000000;
    if (r.first > kMaxFrame || r.last > kMaxFrame)
        throw ValueError(what + " " + text + ": frame numbers are at most " + std::to_string(kMaxFrame));
    if (r.last >= 0 && r.last < r.first)
        throw ValueError(what + " " + text + ": last frame is before the first");
    return r;
}

Vec3 parseVec3(const std::string& text, const std::string& what)
{
    const auto parts = split(text, ',');
    if (parts.size() != 3)
        throw ValueError(what + " " + text + ": expected three numbers x,y,z");
    return {toDouble(parts[0], what, text), toDouble(parts[1], what, text),
            toDouble(parts[2], what, text)};
}

std::pair<int, int> parseSize(const std::string& text, const std::string& what)
{
    const auto x = text.find('x');
    if (x == std::string::npos) throw ValueError(what + " " + text + ": expected WxH");
    const int w = toInt(text.substr(0, x), what, text), h = toInt(text.substr(x + 1), what, text);
    if (w < 0 || h < 0 || w > 65536 || h > 65536 || (w == 0 && h == 0))
        throw ValueError(what + " " + text + ": width and height must be in 1..65536");
    return {w, h};
}

static const std::regex kHashes("#+");
static const std::regex kPrintf("%(0?)([0-9]*)d");

bool isSequencePattern(const std::string& p)
{
    return std::regex_search(p, kHashes) || std::regex_search(p, kPrintf);
}

std::string expandPattern(const std::string& pattern, int frame)
{
    std::smatch m;
    const bool hashes = std::regex_search(pattern, m, kHashes);
    std::smatch m2;
    const bool printfs = std::regex_search(pattern, m2, kPrintf);
    if (hashes && printfs)
        throw ValueError(pattern + ": use either #### or %04d, not both");
    if (!hashes && !printfs) return pattern;
    const std::smatch& mm = hashes ? m : m2;
    const std::size_t digits = hashes ? std::size_t(mm.length(0)) : std::size_t(mm[2].length());
    // A width is at most kMaxCounterDigits digits (or has that many decimal digits of its own).
    if ((hashes && digits > std::size_t(kMaxCounterDigits)) ||
        (!hashes && digits > 2) ||
        (!hashes && digits > 0 && std::stoi(mm[2]) > kMaxCounterDigits))
        throw ValueError(printable(pattern) + ": frame counter wider than " + std::to_string(kMaxCounterDigits) +
                         " digits");
    const int width = hashes ? int(digits) : (digits ? std::stoi(mm[2]) : 0);
    const std::string rest = mm.suffix().str();
    if (std::regex_search(rest, kHashes) || std::regex_search(rest, kPrintf))
        throw ValueError(pattern + ": more than one frame counter");
    char buf[32]; // kMaxCounterDigits plus sign fits with room to spare
    std::snprintf(buf, sizeof buf, "%0*d", width, frame);
    return mm.prefix().str() + buf + rest;
}

} // namespace cubist
