// The app both halves of `cubist` build (main.cpp: the light executable; commands_main.cpp:
// the heavy library): global options, and the only place errors become exit codes.
#include "cli_app.h"

#include "cli_words.h"

#include <cubist/analysis/cache.h>
#include <cubist/core/cleanup.h>
#include <cubist/core/error.h>
#include <cubist/core/memory.h>
#include <cubist/core/text.h>

#include <filesystem>
#include <iostream>
#include <malloc.h>
#include <new>

namespace cubist::app {

/// The one line every failure prints: "cubist: error: FILE: what is wrong (what was expected)",
/// first on stderr, with any control character from an input escaped.
int fail(const std::string& what)
{
    std::cout.flush();
    std::cerr << "cubist: error: " << cubist::printable(what) << std::endl;
    return 1;
}

void startProcess()
{
    // Before any thread exists: SIGINT/SIGTERM/SIGHUP remove the temporaries and exit 128+N.
    cubist::installInterruptCleanup();
    // Frame-sized temporaries (a few MB each) come and go thousands of times: keep them on
    // the heap instead of mmap/munmap per allocation, whose page faults dominated the
    // analysis profile on virtual machines.
    mallopt(M_MMAP_THRESHOLD, 512 << 20);
    mallopt(M_TRIM_THRESHOLD, 1024 << 20);
}

void addGlobalOptions(CLI::App& app, GlobalArgs& g)
{
    app.require_subcommand(1);
    app.fallthrough(); // --max-memory, --cache-dir and --cache-max may follow the subcommand
    app.add_option("--max-memory", g.maxMemory,
                   "memory budget checked before large allocations: 4G, 512M, 50% (default: half of "
                   "physical memory, or CUBIST_MAX_MEMORY)");
    app.add_option("--cache-dir", g.cacheDir,
                   "cache root: each input's derived fields and solids in DIR/NAME-HASH (default: "
                   "CUBIST_CACHE_DIR, else beside the input, else $XDG_CACHE_HOME/cubist when the "
                   "input's folder is not writable)");
    app.add_option("--cache-max", g.cacheMax,
                   "size cap of the cache root (20G, 512M; also CUBIST_CACHE_MAX): least recently used "
                   "input folders are evicted after a write (default: no cap)");
}

void applyGlobalOptions(const GlobalArgs& g)
{
    if (!g.maxMemory.empty()) cubist::setMemoryLimit(cubist::parseMemorySize(g.maxMemory, "--max-memory"));
    if (!g.cacheDir.empty()) {
        std::error_code ec;
        const auto st = std::filesystem::status(g.cacheDir, ec);
        if (std::filesystem::exists(st) && !std::filesystem::is_directory(st))
            throw cubist::ValueError("--cache-dir " + cubist::printable(g.cacheDir) + ": not a folder (expected a folder for the caches)");
        cubist::analysis::setCacheRoot(g.cacheDir);
    }
    if (!g.cacheMax.empty()) cubist::analysis::setCacheMax(cubist::analysis::parseCacheSize(g.cacheMax, "--cache-max"));
    else cubist::analysis::cacheMax(); // a CUBIST_CACHE_MAX that does not parse is an error now, not after the work
}

int runCli(int argc, char** argv, const std::function<void(CLI::App&)>& addCommands)
{
    CLI::App app{"cubist: video and scientific volumes as space-time cubes (Klein et al. 2002)"};
    GlobalArgs g;
    addGlobalOptions(app, g);
    addCommands(app);
    app.parse_complete_callback([&] { applyGlobalOptions(g); });
    try {
        app.parse(argc, argv); // runs the chosen subcommand's callback
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        // A command line that does not parse: the same one line as any error, exit 2.
        fail(std::string(e.what()) + " (see cubist --help, or cubist SUBCOMMAND --help)");
        return 2;
    } catch (const cubist::Error& e) {
        return fail(inCliWords(e.what()));
    } catch (const std::bad_alloc&) {
        return fail("out of memory (a size in the input or the options is larger than this machine can hold; "
                    "lower it, or see --max-memory)");
    } catch (const std::length_error&) {
        return fail("a size in the input or the options is too large to represent (expected sizes the "
                    "README's limits allow)");
    } catch (const std::exception& e) {
        return fail(std::string("internal error: ") + e.what());
    }
    return 0;
}

} // namespace cubist::app
