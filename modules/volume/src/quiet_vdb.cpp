// OpenVDB's part of silenceLibraryLogs (quiet.cpp), apart from VTK and OpenCV: see detail/quiet.h.
#include "detail/quiet.h"

#include <mutex>
#include <openvdb/util/logging.h>

namespace cubist::volume::detail {

void silenceVdbLogs()
{
    static std::once_flag once;
    std::call_once(once, [] { openvdb::logging::setLevel(openvdb::logging::Level::Fatal); });
}

} // namespace cubist::volume::detail
