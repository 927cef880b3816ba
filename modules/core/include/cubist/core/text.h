#pragma once
// Small parsing and formatting helpers shared by the CLI and the loaders.
#include <cubist/core/vec3.h>

#include <optional>
#include <string>
#include <vector>

namespace cubist {

/// A half-open-free, inclusive frame range "A:B" (either side may be empty: "10:" or ":20").
struct FrameRange {
    int first = 0;
    int last = -1; ///< -1: to the end
    bool all() const { return first == 0 && last < 0; }
};

/// Parses "A:B", "A:", ":B" or "A" (one frame). Throws ValueError naming `what` (the
/// caller's name for the text, e.g. a command-line flag) and the text.
FrameRange parseFrameRange(const std::string& text, const std::string& what = "frame range");

/// Parses "x,y,z". Throws ValueError naming `what`.
Vec3 parseVec3(const std::string& text, const std::string& what);

/// Parses "WxH" (e.g. "640x480"); either side may be 0 meaning "choose". Throws ValueError
/// naming `what`.
std::pair<int, int> parseSize(const std::string& text, const std::string& what = "size");

/// `s` made safe to print on one line: control characters (newline, ESC, NUL, DEL...) become
/// \n, \r, \t or \xNN, so that a file name or key from an input cannot spread a message
/// over lines or drive the terminal. UTF-8 above 0x7f passes through.
std::string printable(const std::string& s);

/// A strict decimal integer in [lo, hi]: the whole text, optional sign, no spaces or
/// suffixes, no wrap-around. Throws ValueError "WHAT TEXT: ... (expected an integer in
/// [lo, hi])".
long long parseInteger(const std::string& text, const std::string& what, long long lo, long long hi);

/// Widest frame counter accepted in a sequence pattern (#### or %0Nd), in digits.
constexpr int kMaxCounterDigits = 12;

/// Splits on a separator character.
std::vector<std::string> split(const std::string& text, char sep);

/// True when `pattern` names a numbered sequence: contains '#' runs or a printf %d / %0Nd.
bool isSequencePattern(const std::string& pattern);

/// Expands a sequence pattern for one frame number: "f.####.exr" -> "f.0042.exr",
/// "f.%04d.exr" -> "f.0042.exr". Throws ValueError for patterns with two counters or a
/// counter wider than kMaxCounterDigits.
std::string expandPattern(const std::string& pattern, int frame);

} // namespace cubist
