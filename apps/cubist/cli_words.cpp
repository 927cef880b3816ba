#include "cli_words.h"

#include <algorithm>
#include <cctype>

namespace cubist::app {

const std::vector<std::pair<std::string, std::string>>& cliWordTable()
{
    static const std::vector<std::pair<std::string, std::string>> kWords = {
        // growth, solids (through pipeline's recipes)
        {"GrowOptions::separation", "--separation"},
        {"GrowOptions::minSeparation", "--min-separation"},
        {"GrowOptions::step", "--step"},
        {"GrowOptions::minFrames", "the recipe's min_frames"},
        {"GrowOptions::field", "--field"},
        {"GrowOptions::integrator", "--integrator"},
        {"makeWorms spacing", "--spacing"},
        {"KdTreeOptions::depth", "--depth"},
        {"KdTreeOptions::slabHalfWidth", "--slab"},
        {"KdTreeOptions::spacing", "--spacing"},
        {"shardSolids spacing", "--spacing"},
        // analysis
        {"FlowOptions::method", "--flow"},
        {"FlowOptions::confidence", "--flow-confidence"},
        {"FlowOptions::noiseLevel", "--flow-noise"},
        {"FlowOptions::eps", "--eps"},
        {"analysis::parseFieldList(list)", "--fields"},
        {"analysis::ensureFieldsStreamed chunkFrames", "--chunk-frames"},
        // core
        {"setMemoryLimit", "--max-memory"},
        // output, volume writers
        {"WriteOptions::exrHalf = false", "--float"},
        {"VdbWriteOptions::half", "--half"},
        {"VdbWriteOptions::half = false", "no --half"},
        // volume loaders and slices
        {"LoadOptions::frames", "--frames"},
        {"LoadOptions::scale", "--scale"},
        {"LoadOptions::resample", "--resample"},
        {"LoadOptions::plot3dQ", "--q"},
        {"LoadOptions::spacing", "--spacing"},
        {"LoadOptions::raw", "--raw-shape and --raw-type"},
        {"RawLayout::type", "--raw-type"},
        {"RawLayout::shape", "--raw-shape"},
        {"RawLayout::headerBytes", "--raw-header"},
        {"SliceOptions::interp", "--sample"},
        {"the options' field", "--field"},
        {"PlaneSpec::time", "--time"},
        // pipeline and styles: where solids and cutting lines come from
        {"ShardParams::lines", "--lines LINES.json, shards.lines"},
        {"SceneRequest::solids", "--solids"},
        {"SceneRequest::solids of kind shards", "--solids from cubist grow --kind shards"},
        {"pipeline::buildWorms", "cubist grow --kind worms"},
        {"pipeline::buildWorms with", "cubist grow"},
        {"WormRecipe::orientation", "--orientation"},
        {"WormRecipe::density", "--density importance"},
        {"pipeline::buildKdTree", "cubist grow --kind kdtree"},
    };
    return kWords;
}

namespace {
bool wordChar(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }
} // namespace

std::string inCliWords(const std::string& message)
{
    // longest first, so that "VdbWriteOptions::half = false" wins over "VdbWriteOptions::half"
    static const std::vector<std::pair<std::string, std::string>> byLength = [] {
        auto v = cliWordTable();
        std::stable_sort(v.begin(), v.end(),
                         [](const auto& a, const auto& b) { return a.first.size() > b.first.size(); });
        return v;
    }();
    std::string out;
    out.reserve(message.size());
    for (std::size_t i = 0; i < message.size();) {
        const bool startsWord = i == 0 || !(wordChar(message[i - 1]) || message[i - 1] == ':');
        const std::pair<std::string, std::string>* hit = nullptr;
        if (startsWord)
            for (const auto& w : byLength) {
                const std::size_t end = i + w.first.size();
                if (message.compare(i, w.first.size(), w.first) == 0 &&
                    (end == message.size() || !wordChar(message[end]) || !wordChar(w.first.back()))) {
                    hit = &w;
                    break;
                }
            }
        if (hit) {
            out += hit->second;
            i += hit->first.size();
        } else {
            out += message[i++];
        }
    }
    return out;
}

} // namespace cubist::app
