// vdb_header FILE.vdb: reads a .vdb's header with OpenVDB alone (its grids' metadata, no
// voxels) and prints each grid's name and type: the peer of `cubist info` in
// bench/light_bench.sh, a process that links OpenVDB (and what it needs) and nothing of cubist.
#include <openvdb/openvdb.h>

#include <cstdio>

int main(int argc, char** argv)
{
    if (argc != 2) {
        std::fprintf(stderr, "usage: vdb_header FILE.vdb\n");
        return 2;
    }
    openvdb::initialize();
    openvdb::io::File file(argv[1]);
    file.open(false);
    const auto grids = file.readAllGridMetadata();
    for (const auto& g : *grids) std::printf("%s %s\n", g->getName().c_str(), g->valueType().c_str());
    file.close();
    return 0;
}
