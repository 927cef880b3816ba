// Plane keyframe files (JSON): volume::parsePlaneKeys, then every output frame's lattice
// resolved on a 64x48x16 cube, as `cubist slice --keys` does (sizes come from the keys).
#include "fuzz_common.h"

#include <cubist/core/memory.h>
#include <cubist/volume/plane.h>

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, std::size_t size)
{
    cubist::setMemoryLimit(std::uint64_t(256) << 20);
    const std::string text(reinterpret_cast<const char*>(data), size);
    cubist::fuzz::expectOnlyCubistErrors([&] {
        int frames = 0;
        const auto keys = cubist::volume::parsePlaneKeys(text, "fuzz.json", frames);
        cubist::volume::CubeInfo dims;
        dims.width = 64;
        dims.height = 48;
        dims.depth = 16;
        // A few frames, not all of them: frames may be 10^6, which is allowed but slow here.
        for (int T : {0, frames / 2, frames - 1})
            cubist::volume::interpolatePlane(keys, T, dims, 0, 0);
    });
    return 0;
}
