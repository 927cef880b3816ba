// The other volume headers checked before VTK reads them: legacy VTK structured points, NRRD
// and the WholeExtent of a .vti, all on the same input.
#include "fuzz_common.h"

#include <cubist/volume/precheck.h>

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, std::size_t size)
{
    const std::string text(reinterpret_cast<const char*>(data), size);
    using namespace cubist::volume;
    cubist::fuzz::expectOnlyCubistErrors([&] { checkLegacyVtkHeader(text, "fuzz.vtk", size); });
    cubist::fuzz::expectOnlyCubistErrors([&] {
        const NrrdHeader h = parseNrrdHeader(text, "fuzz.nrrd");
        checkNrrdData(h, "fuzz.nrrd", size > h.headerBytes ? size - h.headerBytes : 0, "fuzz.nrrd");
    });
    cubist::fuzz::expectOnlyCubistErrors([&] { checkVtiHeader(text, "fuzz.vti"); });
    return 0;
}
