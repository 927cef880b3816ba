#!/usr/bin/env bash
# Chunks are independent (issue 15): `cubist render --frames 0:9` and `--frames 10:19` into one
# folder give the frames of one `--frames 0:19` run, bit for bit, for every style whose frames
# could carry state from frame to frame (the shards and mosaic rings, paint's fades, voronoi's
# and tiles' cells). Input: the embedded clip's first 24 frames at 160x120. No Slurm needed.
#
#   chunks_test.sh CUBIST SOURCE_DIR   exits 0 on success, 1 on the first frame that differs
set -euo pipefail
cubist=$1
src=$2
tmp=$(mktemp -d "${TMPDIR:-/tmp}/cubist-chunks-test.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
export CUBIST_PROGRESS=0
lines=$tmp/lines.json # the cutting lines of the 320x240 clip, halved with it
python3 - "$src/data-samples/box_lines.json" "$lines" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
for line in j["lines"]:
    for k in line["keys"]:
        k["center"] = [c / 2 for c in k["center"]]
json.dump(j, open(sys.argv[2], "w"))
PY
"$cubist" ingest "$src/data-samples/box_320x240_150f.mp4" --frames 0:23 --scale 0.5 -o "$tmp/clip.vdb" >/dev/null
for style in paint voronoi tiles shards mosaic; do
  extra=()
  [ "$style" = shards ] && extra=(--lines "$lines")
  r() { "$cubist" render "$tmp/clip.vdb" --style "$style" "${extra[@]}" --cache-dir "$tmp/cache" "$@" >/dev/null; }
  r --frames 0:19 -o "$tmp/$style-whole"
  r --frames 0:9 -o "$tmp/$style-chunks"
  r --frames 10:19 -o "$tmp/$style-chunks"
  n=0
  for f in "$tmp/$style-whole"/*.exr; do
    cmp -s "$f" "$tmp/$style-chunks/$(basename "$f")" ||
      { echo "FAILED: $style: $(basename "$f") of --frames 0:9 + 10:19 differs from --frames 0:19's"; exit 1; }
    n=$((n + 1))
  done
  [ "$n" = 20 ] || { echo "FAILED: $style: $n frames (expected 20)"; exit 1; }
  [ "$(ls "$tmp/$style-chunks" | wc -l)" = 20 ] || { echo "FAILED: $style: the chunks wrote $(ls "$tmp/$style-chunks" | wc -l) files (expected 20)"; exit 1; }
  echo "$style: 20 frames, chunked = whole"
done
