#pragma once
// Data mapped to rendering parameters at render time (issue 14, item 4): the pipeline's side.
// A style maps tracks of its solids (StyleParams::data); here the cube's float fields are
// sampled along the worms into those tracks, unset ranges are filled in from the data, and
// the colour legend is made. Styles stay pure: they never see the cube for this.
#include <cubist/core/image.h>
#include <cubist/solids/solid.h>
#include <cubist/style/params.h>
#include <cubist/style/ring.h>
#include <cubist/style/transfer.h>

#include <memory>
#include <string>
#include <vector>

namespace cubist::volume {
class Cube;
}

namespace cubist::pipeline {

/// Each of `fields` into a track of that name of every solid that lacks one: along each worm,
/// sampled trilinearly at its frames t0, t0 + 1, ..., t1 (x and y from its tracks), fitted as
/// colour tracks are (control points every 4 frames, within the samples' range); for each
/// kd-tree cell, its mean per frame over the pixels whose centres lie in its rectangle (its
/// x0, y0, x1, y1 tracks at t), fitted on its x0 track's layout within the means' range (a
/// frame whose mean is not finite makes the track NaN: the NaN colour). Returns how many
/// tracks were added. Throws ValueError naming a field the cube lacks (listing those it has)
/// or one that is not a float field, only when some solid needs it.
std::size_t sampleDataTracks(std::vector<solids::Solid>&, const volume::Cube&, const std::vector<std::string>& fields);

/// A float field's frames as a frame source, each texel's three channels its value: what
/// shards texture from with data.colour (the style maps the sampled value). Throws ValueError
/// naming a field the cube lacks (listing those it has) or a vec3 field.
std::unique_ptr<style::FrameSource> fieldFrames(const volume::Cube&, const std::string& field);

/// data.colour/size/opacity ranges left at [0, 0] filled in: the cube's range of the field
/// (its stored min and max) when the cube has it, else the range of the solids' control points
/// of that track; on a log scale only positive values count. A constant field spans [v, v + 1]
/// (v (1, 10) on a log scale).
void resolveDataRanges(style::DataParams&, const volume::Cube*, const std::vector<solids::Solid>&);

/// data.colour's transfer function (its preset or control points, range, scale, NaN colour).
/// Throws ValueError for an unset range (call resolveDataRanges first) or a bad map.
style::TransferFunction colourTransfer(const style::ColourByParams&);

/// The colour legend: `width` x `height` pixels, the value rising left to right (column i
/// shows valueAt((i + 0.5) / width)), channels R, G, B (linear light), A (1) and
/// "data.<field>" (the value each column shows).
Image legendImage(const style::ColourByParams&, int width = 256, int height = 24);

/// The EXR channel of a data field: "data.<field>".
std::string dataChannel(const std::string& field);

} // namespace cubist::pipeline
