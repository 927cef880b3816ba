#include <cubist/pipeline/compose.h>

#include <cubist/core/error.h>
#include <cubist/core/text.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>

namespace cubist::pipeline {

namespace {

bool isColour(const std::string& c) { return c == "R" || c == "G" || c == "B" || c == "A"; }

std::string channelList(const Image& i)
{
    std::string s;
    for (const auto& c : i.channels) s += (s.empty() ? "" : ",") + c;
    return s;
}

std::string sizeOf(const Image& i) { return std::to_string(i.width) + "x" + std::to_string(i.height); }

} // namespace

ComposeOptions parseCompose(const std::string& text, const std::string& what)
{
    ComposeOptions o;
    const std::string head = text.substr(0, text.find(':'));
    const bool hasWeight = text.find(':') != std::string::npos;
    if (head == "beside" && !hasWeight) o.mode = ComposeMode::Beside;
    else if (head == "above" && !hasWeight) o.mode = ComposeMode::Above;
    else if (head == "blend") {
        o.mode = ComposeMode::Blend;
        if (hasWeight) {
            const std::string w = text.substr(text.find(':') + 1);
            char* end = nullptr;
            const double v = w.empty() ? NAN : std::strtod(w.c_str(), &end);
            if (w.empty() || *end != '\0' || !(v >= 0 && v <= 1))
                throw ValueError(what + " " + printable(text) + ": the weight \"" + printable(w) +
                                 "\" is not a number in [0, 1] (expected blend:W, W the second input's share)");
            o.weight = v;
        }
    } else {
        throw ValueError(what + " " + printable(text) + ": unknown composition (expected beside, above, blend or blend:W)");
    }
    return o;
}

Image compose(const Image& a, const Image& b, const ComposeOptions& o, const std::string& what)
{
    std::vector<std::string> colourA, colourB;
    for (const auto& c : a.channels)
        if (isColour(c)) colourA.push_back(c);
    for (const auto& c : b.channels)
        if (isColour(c)) colourB.push_back(c);
    if (colourA != colourB)
        throw ValueError(what + ": the two frames have channels " + channelList(a) + " and " + channelList(b) +
                         " (expected the same colour and alpha channels: one style draws both)");
    const bool blend = o.mode == ComposeMode::Blend;
    if (o.mode == ComposeMode::Beside && a.height != b.height)
        throw ValueError(what + ": frames " + sizeOf(a) + " and " + sizeOf(b) +
                         " side by side (expected the same height; --compose above needs the same width)");
    if (o.mode == ComposeMode::Above && a.width != b.width)
        throw ValueError(what + ": frames " + sizeOf(a) + " and " + sizeOf(b) +
                         " one above the other (expected the same width; --compose beside needs the same height)");
    if (blend && (a.width != b.width || a.height != b.height))
        throw ValueError(what + ": frames " + sizeOf(a) + " and " + sizeOf(b) + " blended (expected the same size)");
    // The output's channels, and where each comes from in A and in B (-1: not there).
    std::vector<std::string> names = a.channels;
    std::vector<int> fromA, fromB;
    for (std::size_t c = 0; c < a.channels.size(); ++c) {
        fromA.push_back(int(c));
        fromB.push_back(blend && !isColour(a.channels[c]) ? -1 : b.channelIndex(a.channels[c]));
    }
    for (std::size_t c = 0; c < b.channels.size(); ++c) {
        const std::string& n = b.channels[c];
        if (blend ? !isColour(n) : a.channelIndex(n) < 0) {
            names.push_back(blend ? "b." + n : n);
            fromA.push_back(-1);
            fromB.push_back(int(c));
        }
    }
    const std::size_t no = names.size(), na = a.channels.size(), nb = b.channels.size();
    const int W = o.mode == ComposeMode::Beside ? a.width + b.width : a.width;
    const int H = o.mode == ComposeMode::Above ? a.height + b.height : a.height;
    Image out(W, H, names);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    // one image's pixel into an output pixel: its channels where it has them, NaN elsewhere
    const auto put = [&](float* q, const float* p, const std::vector<int>& from) {
        for (std::size_t k = 0; k < no; ++k) q[k] = from[k] >= 0 ? p[from[k]] : nan;
    };
    if (!blend) {
        for (int y = 0; y < a.height; ++y)
            for (int x = 0; x < a.width; ++x)
                put(&out.data[(std::size_t(y) * std::size_t(W) + std::size_t(x)) * no],
                    &a.data[(std::size_t(y) * std::size_t(a.width) + std::size_t(x)) * na], fromA);
        const int ox = o.mode == ComposeMode::Beside ? a.width : 0, oy = o.mode == ComposeMode::Above ? a.height : 0;
        for (int y = 0; y < b.height; ++y)
            for (int x = 0; x < b.width; ++x)
                put(&out.data[(std::size_t(y + oy) * std::size_t(W) + std::size_t(x + ox)) * no],
                    &b.data[(std::size_t(y) * std::size_t(b.width) + std::size_t(x)) * nb], fromB);
        return out;
    }
    const float w = float(o.weight), v = 1.0f - float(o.weight);
    const std::size_t pixels = std::size_t(a.width) * std::size_t(a.height);
    for (std::size_t p = 0; p < pixels; ++p) {
        const float* pa = &a.data[p * na];
        const float* pb = &b.data[p * nb];
        float* q = &out.data[p * no];
        for (std::size_t k = 0; k < no; ++k) {
            if (fromA[k] >= 0 && fromB[k] >= 0) q[k] = v * pa[fromA[k]] + w * pb[fromB[k]]; // colour, alpha
            else q[k] = fromA[k] >= 0 ? pa[fromA[k]] : pb[fromB[k]];
        }
    }
    return out;
}

} // namespace cubist::pipeline
