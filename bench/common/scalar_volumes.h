#pragma once
// The scalar volumes the issue-14 measures run on (bench_isodensity, bench_streamlines): the
// blunt-fin in data-samples/, the hydrogen and CT head volumes under ../shared/data beside the
// tree (absent ones are skipped by the programs, saying so).
#include <string>
#include <vector>

namespace cubist::bench {

struct ScalarVolume {
    std::string name, path, field; ///< table name, file, the float field the worms follow
};

/// Paths from the source tree `src` (CUBIST_SOURCE_DIR).
inline std::vector<ScalarVolume> scalarVolumes(const std::string& src)
{
    return {
        {"blunt-fin", src + "/data-samples/bluntfin/bluntfinxyz.bin", "Density"},
        {"hydrogen", src + "/../shared/data/volumes/density/hydrogen.vti", "probability_density"},
        {"CT head", src + "/../shared/data/volumes/ct_headsq/headsq_64x64x93_int16le.mhd", "MetaImage"},
    };
}

} // namespace cubist::bench
