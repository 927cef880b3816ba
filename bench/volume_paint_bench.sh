#!/usr/bin/env bash
# A paint frame of a scientific volume against the video case (issue 14, "Measures": a paint
# frame at 640x480 within 1.5x of the video's), timed through the CLI as a user runs it. Both
# cubes are 640x480 with FRAMES frames: the embedded clip's first frames at twice their size,
# and the blunt-fin PLOT3D volume (data-samples/bluntfin) resampled onto 640x480xFRAMES,
# painted along constant density and coloured by temperature (what scripts/demo runs). Each
# is rendered once to fill its cache (fields and worms), then timed for one frame and for
# FRAMES frames; a frame's cost is the difference over FRAMES - 1 frames (the process start,
# loading and the worms' cache read cancel). Runs are interleaved in a shuffled order;
# the table gives medians and the load average.
#
#   bench/volume_paint_bench.sh CUBIST [REPS] [FRAMES]   markdown table on stdout (REPS default
#                                                        5, FRAMES default 32), progress on stderr
set -euo pipefail
reps=${2:-5}
frames=${3:-32}
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
log() { echo "volume_paint_bench: $*" >&2; }

tmp=$(mktemp -d "${TMPDIR:-/tmp}/cubist-volume-paint-bench.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
cubist=$1
export CUBIST_PROGRESS=0
now() { date +%s.%N; }

last=$((frames - 1))
"$cubist" ingest "$root/data-samples/box_320x240_150f.mp4" --scale 2 --frames "0:$last" -o "$tmp/video.vdb" >/dev/null
"$cubist" ingest "$root/data-samples/bluntfin/bluntfinxyz.bin" --resample "640x480x$frames" -o "$tmp/volume.vdb" >/dev/null 2>&1
echo '{"field": "isodensity:Density", "colour": "Temperature"}' >"$tmp/recipe.json"
echo '{"data": {"colour": {"field": "Temperature", "map": "cool_to_warm"}}}' >"$tmp/style.json"
paint() { # INPUT FRAMES
  case $1 in
    video) "$cubist" render "$tmp/video.vdb" --style paint --frames "$2" -o "$tmp/out-$1" >/dev/null ;;
    volume) "$cubist" render "$tmp/volume.vdb" --style paint --recipe "$tmp/recipe.json" --params "$tmp/style.json" \
      --frames "$2" -o "$tmp/out-$1" >/dev/null ;;
  esac
}
# The caches, filled once outside the timed runs.
paint video 0:0
paint volume 0:0

run() { # INPUT-one | INPUT-all -> appends "NAME seconds" to $tmp/times
  local t0 t1 input=${1%-*}
  t0=$(now)
  case $1 in
    *-one) paint "$input" 0:0 ;;
    *-all) paint "$input" "0:$last" ;;
  esac
  t1=$(now)
  echo "$1 $(awk -v a="$t1" -v b="$t0" 'BEGIN { printf "%.4f", a - b }')" >>"$tmp/times"
}

runs=()
for r in $(seq 1 "$reps"); do
  for k in video-one video-all volume-one volume-all; do runs+=("$k"); done
done
load0=$(cut -d' ' -f1 /proc/loadavg)
for k in $(printf '%s\n' "${runs[@]}" | shuf); do
  log "$k"
  run "$k"
done
load1=$(cut -d' ' -f1 /proc/loadavg)

median() { awk -v k="$1" '$1 == k { print $2 }' "$tmp/times" | sort -g | awk '{ a[NR] = $1 } END { print (NR % 2 ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2) }'; }
perframe() { awk -v a="$(median "$1-all")" -v b="$(median "$1-one")" -v n="$frames" 'BEGIN { printf "%.1f", 1000 * (a - b) / (n - 1) }'; }
video=$(perframe video)
volume=$(perframe volume)
verdict=$(awk -v a="$volume" -v b="$video" 'BEGIN { r = a / b; printf "%.2fx | <= 1.5x: %s", r, r <= 1.5 ? "met" : "MISSED" }')
echo "| paint, 640x480x$frames | one frame, s | $frames frames, s | per frame, ms | vs the video | target |"
echo "|---|---:|---:|---:|---:|---|"
echo "| video (the embedded clip at 2x) | $(median video-one) | $(median video-all) | $video | 1.00x | |"
echo "| volume (blunt-fin, constant density, temperature) | $(median volume-one) | $(median volume-all) | $volume | $verdict |"
echo
echo "Medians of $reps runs each, interleaved in a shuffled order; per frame: ($frames frames - one) / $((frames - 1)); EXR output; $(date -u +%F), $(nproc) cores, load average $load0 at the start, $load1 at the end."
