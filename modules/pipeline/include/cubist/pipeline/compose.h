#pragma once
// Several cubes at once (issue 14, item 5; the paper's "multiple simultaneous cubes"): the
// frames of two scenes, two time steps of a simulation or two fields of one dataset, drawn by
// one style, shown side by side or blended into one frame. Pure: images in, an image out.
#include <cubist/core/image.h>

#include <string>

namespace cubist::pipeline {

enum class ComposeMode {
    Beside, ///< B to the right of A (heights equal)
    Above,  ///< A above B (widths equal)
    Blend,  ///< (1 - w) A + w B per pixel, colour and alpha (sizes equal)
};

struct ComposeOptions {
    ComposeMode mode = ComposeMode::Beside;
    double weight = 0.5; ///< Blend: B's share w, in [0, 1]
};

/// "beside", "above", "blend" or "blend:W" (W in [0, 1]). Throws ValueError naming `what`
/// (the option) and the value.
ComposeOptions parseCompose(const std::string& text, const std::string& what);

/// A and B composed. Channels named "R", "G", "B", "A" are colour and alpha (linear, as the
/// back ends write them; a blend of premultiplied colour), and both images must have the same
/// of them; every other channel (an id, an importance or a data.FIELD layer: a value, not a
/// colour) is never mixed. Beside and Above: A's channels, then those of B that A lacks; each
/// pixel keeps its own image's values, NaN in a channel its image lacks (two fields side by
/// side: data.T on the left, data.P on the right). Blend: A's channels, its value layers as
/// they are, then each of B's value layers as "b.NAME". Throws ValueError naming `what` for
/// colour channels or sizes that do not match.
Image compose(const Image& a, const Image& b, const ComposeOptions&, const std::string& what);

} // namespace cubist::pipeline
