// Third-party libraries kept off stderr: cubist's one error line is the only text a failing
// command prints there (issue 9, case 12).
#include "detail/quiet.h"

#include <cubist/volume/io.h>

#include <fcntl.h>
#include <iostream>
#include <mutex>
#include <opencv2/core/utils/logger.hpp>
#include <openvdb/util/logging.h>
#include <sstream>
#include <unistd.h>
#include <vtkLogger.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkOutputWindow.h>

namespace cubist::volume {
namespace {

/// Swallows what VTK would print; observers of ErrorEvent and WarningEvent still get it.
class SilentOutputWindow : public vtkOutputWindow {
public:
    static SilentOutputWindow* New();
    vtkTypeMacro(SilentOutputWindow, vtkOutputWindow);
    void DisplayText(const char*) override {}
    void DisplayErrorText(const char*) override {}
    void DisplayWarningText(const char*) override {}
    void DisplayGenericWarningText(const char*) override {}
    void DisplayDebugText(const char*) override {}
};
vtkStandardNewMacro(SilentOutputWindow);

} // namespace

void silenceLibraryLogs()
{
    static std::once_flag once;
    std::call_once(once, [] {
        // OpenCV's own log, and FFmpeg's through OpenCV's videoio (read when the first capture
        // opens; a user's own OPENCV_FFMPEG_LOGLEVEL is kept).
        cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
        setenv("OPENCV_FFMPEG_LOGLEVEL", "-8", 0); // AV_LOG_QUIET
        // VTK: nothing printed, errors still reach the readers' observers
        vtkLogger::SetStderrVerbosity(vtkLogger::VERBOSITY_OFF);
        vtkNew<SilentOutputWindow> w;
        vtkOutputWindow::SetInstance(w);
        openvdb::logging::setLevel(openvdb::logging::Level::Fatal);
    });
}

namespace detail {

namespace {
std::mutex gMuteLock;
int gMuteDepth = 0;
int gSavedStderr = -1;
} // namespace

MuteStderr::MuteStderr()
{
    std::lock_guard<std::mutex> lock(gMuteLock);
    if (gMuteDepth++ > 0) return;
    std::fflush(stderr);
    std::cerr.flush();
    const int null = ::open("/dev/null", O_WRONLY | O_CLOEXEC);
    if (null < 0) return;
    gSavedStderr = ::dup(2);
    if (gSavedStderr >= 0) ::dup2(null, 2);
    ::close(null);
}

MuteStderr::~MuteStderr()
{
    std::lock_guard<std::mutex> lock(gMuteLock);
    if (--gMuteDepth > 0) return;
    std::fflush(stderr);
    if (gSavedStderr >= 0) {
        ::dup2(gSavedStderr, 2);
        ::close(gSavedStderr);
        gSavedStderr = -1;
    }
}

MuteStreams::MuteStreams() : mOut(std::cout.rdbuf(&mSink)), mErr(std::cerr.rdbuf(&mSink)) {}

MuteStreams::~MuteStreams()
{
    std::cout.rdbuf(mOut);
    std::cerr.rdbuf(mErr);
}

} // namespace detail
} // namespace cubist::volume
