#pragma once
// A float image with named channels, interleaved, row 0 at the top. Linear light unless a
// writer says otherwise. The common currency between slicing, styles and the writers.
#include <cstddef>
#include <string>
#include <vector>

namespace cubist {

struct Image {
    int width = 0;
    int height = 0;
    std::vector<std::string> channels; ///< e.g. {"R","G","B"} or {"R","G","B","A"}
    std::vector<float> data;           ///< width*height*channels.size(), interleaved

    Image() = default;
    Image(int w, int h, std::vector<std::string> names)
        : width(w), height(h), channels(std::move(names)),
          data(std::size_t(w) * std::size_t(h) * channels.size(), 0.0f)
    {
    }
    int numChannels() const { return int(channels.size()); }
    float& at(int x, int y, int c) { return data[(std::size_t(y) * width + x) * channels.size() + c]; }
    float at(int x, int y, int c) const
    {
        return data[(std::size_t(y) * width + x) * channels.size() + c];
    }
    /// Index of a channel by name, or -1.
    int channelIndex(const std::string& name) const
    {
        for (std::size_t i = 0; i < channels.size(); ++i)
            if (channels[i] == name) return int(i);
        return -1;
    }
};

} // namespace cubist
