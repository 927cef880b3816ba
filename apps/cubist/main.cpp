// cubist: space-time cubes from video and volumes. Only this file turns errors into exit codes.
#include "commands.h"

#include <cubist/core/error.h>

#include <cstdio>
#include <malloc.h>
#include <iostream>

int main(int argc, char** argv)
{
    // Frame-sized temporaries (a few MB each) come and go thousands of times: keep them on
    // the heap instead of mmap/munmap per allocation, whose page faults dominated the
    // analysis profile on virtual machines.
    mallopt(M_MMAP_THRESHOLD, 512 << 20);
    mallopt(M_TRIM_THRESHOLD, 1024 << 20);
    CLI::App app{"cubist: video and scientific volumes as space-time cubes (Klein et al. 2002)"};
    app.require_subcommand(1);
    cubist::app::addIngest(app);
    cubist::app::addInfo(app);
    cubist::app::addSlice(app);
    cubist::app::addAnalyze(app);
    cubist::app::addGrow(app);
    cubist::app::addRender(app);
    cubist::app::addBrushes(app);
    try {
        app.parse(argc, argv); // runs the chosen subcommand's callback
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    } catch (const cubist::Error& e) {
        std::cerr << "\ncubist: error: " << e.what() << "\n";
        return 1;
    } catch (const std::exception& e) {
        std::cerr << "\ncubist: error: " << e.what() << "\n";
        return 1;
    }
    return 0;
}
