// The heavy half of `cubist` (libcubist_commands.so): every subcommand, with all of VTK,
// OpenCV, OpenGL and OpenEXR linked. The cubist executable (main.cpp) loads it with dlopen()
// for every command line it does not run itself, and calls cubist_commands_main.
#include "cli_app.h"
#include "commands.h"

#include <cubist/volume/io.h>

namespace {
char** gArgv = nullptr;
} // namespace

char** cubist::app::programArgv() { return gArgv; }

extern "C" __attribute__((visibility("default"))) int cubist_commands_main(int argc, char** argv)
{
    gArgv = argv; // `cubist analyze` may run itself again (programArgv)
    cubist::app::startProcess();
    // VTK's, OpenCV's and FFmpeg's logs off from the start: the .vdb reader silences only
    // OpenVDB's (it is the light half's too), and outputs write through OpenCV and VTK.
    cubist::volume::silenceLibraryLogs();
    return cubist::app::runCli(argc, argv, [](CLI::App& app) {
        cubist::app::addIngest(app);
        cubist::app::addInfo(app);
        cubist::app::addSlice(app);
        cubist::app::addAnalyze(app);
        cubist::app::addGrow(app);
        cubist::app::addRender(app);
        cubist::app::addBrushes(app);
        cubist::app::addCache(app);
        cubist::app::addView(app);
    });
}
