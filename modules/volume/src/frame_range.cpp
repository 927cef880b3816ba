// selectFrames: apart from frames.cpp (which resizes with OpenCV) because the .vdb reader uses
// it too, and the light `cubist info` links the .vdb reader alone.
#include "detail/loaders.h"

#include <cubist/core/error.h>
#include <cubist/core/text.h>

namespace cubist::volume::detail {

std::pair<int, int> selectFrames(const FrameRange& r, int n, const std::string& path)
{
    if (n <= 0) throw ValueError(printable(path) + ": has zero frames (expected at least one)");
    const int last = r.last < 0 ? n - 1 : r.last;
    if (r.first > n - 1 || last > n - 1)
        throw ValueError(printable(path) + ": LoadOptions::frames " + std::to_string(r.first) + ":" +
                         (r.last < 0 ? std::string() : std::to_string(r.last)) +
                         " is out of range; the source has frames 0:" + std::to_string(n - 1));
    return {r.first, last};
}

} // namespace cubist::volume::detail
