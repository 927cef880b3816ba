#!/usr/bin/env bash
# A cache hit against a miss (issue 15, item 2), timed through the CLI as a user runs it:
# `analyze --fields all` and `render --style paint --frames 0:4` on a 640x480 cube (the
# embedded clip's first FRAMES frames at twice their size, ingested once), each with an empty
# cache (a miss: fields, and for paint the worms, computed and written) and with a full one (a
# hit: decided from headers; analyze reads no voxels, paint reads its worms only). The start
# of the process alone (`cubist --help`: loading its 300 shared libraries, about 0.5 s here)
# is timed too: it is the floor of every command, and about all that an analyze hit costs.
# Runs are interleaved in a shuffled order; the table gives medians and the load average.
#
#   bench/cache_bench.sh CUBIST [REPS] [FRAMES]   markdown table on stdout (REPS default 5,
#                                                 FRAMES default 60), progress on stderr
set -euo pipefail
reps=${2:-5}
frames=${3:-60}
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
log() { echo "cache_bench: $*" >&2; }

tmp=$(mktemp -d "${TMPDIR:-/tmp}/cubist-cache-bench.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
# A copy of the binary and its commands library (the two halves, issue 16 item 4): every run
# uses the same ones, whatever is rebuilt meanwhile.
cp "$1" "$(dirname "$1")/libcubist_commands.so" "$tmp/"
cubist=$tmp/cubist
export CUBIST_PROGRESS=0
now() { date +%s.%N; }

"$cubist" ingest "$root/data-samples/box_320x240_150f.mp4" --scale 2 --frames "0:$((frames - 1))" -o "$tmp/clip.vdb" >/dev/null
analyze() { "$cubist" --cache-dir "$1" analyze "$tmp/clip.vdb" --fields all >/dev/null; }
paint() { "$cubist" --cache-dir "$1" render "$tmp/clip.vdb" --style paint --frames 0:4 -o "$tmp/out" >/dev/null; }
# The hits' caches, filled once outside the timed runs.
analyze "$tmp/analyze-hit"
paint "$tmp/paint-hit"

run() { # NAME -> appends "NAME seconds" to $tmp/times
  local t0 t1
  case $1 in
    analyze-miss | paint-miss) rm -rf "$tmp/$1" ;;
  esac
  t0=$(now)
  case $1 in
    start) "$cubist" --help >/dev/null ;;
    analyze-*) analyze "$tmp/$1" ;;
    paint-*) paint "$tmp/$1" ;;
  esac
  t1=$(now)
  echo "$1 $(awk -v a="$t1" -v b="$t0" 'BEGIN { printf "%.3f", a - b }')" >>"$tmp/times"
}

runs=()
for r in $(seq 1 "$reps"); do
  for k in start analyze-miss analyze-hit paint-miss paint-hit; do runs+=("$k"); done
done
load0=$(cut -d' ' -f1 /proc/loadavg)
for k in $(printf '%s\n' "${runs[@]}" | shuf); do
  log "$k"
  run "$k"
done
load1=$(cut -d' ' -f1 /proc/loadavg)

median() { awk -v k="$1" '$1 == k { print $2 }' "$tmp/times" | sort -g | awk '{ a[NR] = $1 } END { print (NR % 2 ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2) }'; }
ratio() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.3f", a / b }'; }
start=$(median start)
echo "| command (640x480x$frames) | miss, s | hit, s | hit / miss |"
echo "|---|---:|---:|---:|"
for c in analyze paint; do
  miss=$(median "$c-miss")
  hit=$(median "$c-hit")
  case $c in
    analyze) name="analyze --fields all" ;;
    paint) name="render --style paint --frames 0:4" ;;
  esac
  echo "| $name | $miss | $hit | $(ratio "$hit" "$miss") |"
done
echo "| cubist --help (the process start alone) | | $start | |"
echo
echo "Medians of $reps runs each, interleaved in a shuffled order; $(date -u +%F), $(nproc) cores, load average $load0 at the start, $load1 at the end."
