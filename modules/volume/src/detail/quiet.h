#pragma once
// Internal: keeping third-party text off the terminal while their code runs.
#include <sstream>
#include <streambuf>

namespace cubist::volume::detail {

/// OpenVDB's log silenced (silenceLibraryLogs' part for OpenVDB), for the .vdb reader: it
/// needs no VTK or OpenCV, so the light `cubist info` links neither. The cubist command's
/// heavy half calls silenceLibraryLogs at its start.
void silenceVdbLogs();

/// Points file descriptor 2 at /dev/null while alive (nested and concurrent uses share one
/// redirection): for C libraries that print with fprintf, such as libpng inside OpenCV's
/// imread. Only around third-party decoding, never around cubist's own output.
class MuteStderr {
public:
    MuteStderr();
    ~MuteStderr();
    MuteStderr(const MuteStderr&) = delete;
    MuteStderr& operator=(const MuteStderr&) = delete;
};

/// std::cout and std::cerr swallowed while alive (VTK's MetaIO prints there directly). Not
/// thread-safe: only around single-threaded reader calls.
class MuteStreams {
public:
    MuteStreams();
    ~MuteStreams();
    MuteStreams(const MuteStreams&) = delete;
    MuteStreams& operator=(const MuteStreams&) = delete;

private:
    std::stringbuf mSink;
    std::streambuf* mOut;
    std::streambuf* mErr;
};

} // namespace cubist::volume::detail
