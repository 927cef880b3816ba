// cubist: space-time cubes from video and volumes, in two halves (README "Layout"). This
// executable links only what `cubist info` of a .vdb header or a .cbs and `cubist cache` need
// (core, the .vdb reader, the cache folders, the solids file: OpenVDB and TBB, about 20 shared
// libraries) and runs those itself; for every other command line it loads libcubist_commands.so, beside it,
// whose cubist_commands_main is the whole CLI (VTK, OpenCV, OpenGL: about 310 libraries).
// Both parse with the same code (cli_app.cpp, info.cpp): the same options, output, errors and
// exit codes.
#include "cli_app.h"
#include "commands.h"
#include "info.h"

#include <cubist/volume/io.h>

#include <cerrno>
#include <cstring>
#include <dlfcn.h>
#include <string>
#include <sys/stat.h>
#include <unistd.h>

namespace {

using cubist::app::InfoArgs;

/// Whether this command line is `cache`, or `info` on what the light half prints (info.h's
/// infoIsLight), parsed by the same options as the real run; anything else (another subcommand,
/// --help, a line that does not parse, a global option whose value is wrong) is the heavy
/// half's.
bool lightCommand(int argc, char** argv, InfoArgs& args)
{
    try {
        CLI::App app;
        cubist::app::GlobalArgs g;
        cubist::app::addGlobalOptions(app, g);
        CLI::App* info = cubist::app::addInfoOptions(app, args);
        // Only parses: the callbacks must stay, since they own the strings the options write
        // (removing them freed those strings under the parse: a use after free, CI's segfault).
        cubist::app::addCache(app, false);
        CLI::App* cache = app.get_subcommand("cache");
        app.parse(argc, argv);
        if (!info->parsed() && !cache->parsed()) return false;
        cubist::app::applyGlobalOptions(g); // --cache-dir decides where the cache folder is
        return cache->parsed() || cubist::app::infoIsLight(args);
    } catch (...) {
        return false;
    }
}

/// libcubist_commands.so beside this executable (/proc/self/exe), else where the build wrote it
/// (for a copy of the executable elsewhere).
std::string commandsLibrary()
{
    char self[4096];
    const ssize_t n = ::readlink("/proc/self/exe", self, sizeof self - 1);
    if (n > 0) {
        std::string dir(self, std::size_t(n));
        dir.resize(dir.rfind('/') + 1);
        const std::string beside = dir + "libcubist_commands.so";
        struct stat st {};
        if (::stat(beside.c_str(), &st) == 0) return beside;
    }
    return CUBIST_COMMANDS_BUILT;
}

int runHeavy(int argc, char** argv)
{
    const std::string lib = commandsLibrary();
    // RTLD_LAZY like the dynamic loader for an executable; RTLD_GLOBAL: its libraries are
    // visible to those they load in turn (GL drivers, codecs), as when they were linked.
    void* h = ::dlopen(lib.c_str(), RTLD_LAZY | RTLD_GLOBAL);
    if (!h) {
        const char* why = ::dlerror();
        return cubist::app::fail(lib + ": cannot load cubist's commands (" + (why ? why : "dlopen failed") +
                                 ") (expected libcubist_commands.so and its libraries, as the build makes them, "
                                 "beside the cubist executable)");
    }
    using Main = int (*)(int, char**);
    auto entry = reinterpret_cast<Main>(::dlsym(h, "cubist_commands_main"));
    if (!entry)
        return cubist::app::fail(lib + ": has no cubist_commands_main (expected the library built with this "
                                 "cubist executable)");
    return entry(argc, argv);
}

void addLightInfo(CLI::App& app, InfoArgs& args)
{
    cubist::app::addInfoOptions(app, args)->callback([&args] {
        if (cubist::app::isSolidsFile(args.input)) cubist::app::printSolidsInfo(args.input);
        else cubist::app::printCube(args.input, cubist::volume::readVdbHeader(args.input), true, {});
    });
}

} // namespace

int main(int argc, char** argv)
{
    InfoArgs probe;
    if (!lightCommand(argc, argv, probe)) return runHeavy(argc, argv);
    cubist::app::startProcess();
    InfoArgs args;
    return cubist::app::runCli(argc, argv, [&args](CLI::App& app) {
        addLightInfo(app, args);
        cubist::app::addCache(app);
    });
}
