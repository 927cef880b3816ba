#!/usr/bin/env bash
# A light process (issue 16, item 4; target: `cubist info CUBE.vdb` within 0.1 s and 40 MB
# peak). Times `cubist info` on a .vdb header (wall time and the child's own peak RSS, through
# bench_peak_rss, see bench/tools/peak_rss.cpp) beside, in the same run:
#   - /bin/true: starting a process at all;
#   - bench_vdb_header CUBE.vdb (bench/tools/vdb_header.cpp): the same header's grids read by
#     OpenVDB alone, a process that links OpenVDB and nothing of cubist: the floor;
#   - `cubist --help`: the heavy half's start (libcubist_commands.so and its ~310 libraries),
#     what every other command pays, and what info cost before the split;
#   - with BEFORE, the same `info` through that cubist (a one-binary build from before the split).
# The cube: the embedded clip, ingested once (320x240x150). Runs are interleaved in a shuffled
# order; the table gives medians and the load average.
#
#   bench/light_bench.sh BUILD [REPS] [BEFORE]   markdown table on stdout (REPS default 11),
#                                                progress on stderr; BUILD holds apps/cubist/cubist,
#                                                bench/bench_peak_rss and bench/bench_vdb_header
set -euo pipefail
cubist=$1/apps/cubist/cubist
peak=$1/bench/bench_peak_rss
header=$1/bench/bench_vdb_header
reps=${2:-11}
before=${3:-}
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
log() { echo "light_bench: $*" >&2; }

tmp=$(mktemp -d "${TMPDIR:-/tmp}/cubist-light-bench.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
# Copies of both halves: every run uses the same ones, whatever is rebuilt meanwhile.
mkdir "$tmp/bin"
cp "$cubist" "$(dirname "$cubist")/libcubist_commands.so" "$tmp/bin/"
cubist=$tmp/bin/cubist
export CUBIST_PROGRESS=0
"$cubist" ingest "$root/data-samples/box_320x240_150f.mp4" -o "$tmp/clip.vdb" >/dev/null

kinds=(true vdb-header info heavy-start)
[ -n "$before" ] && kinds+=(info-before)
run() { # KIND -> appends "KIND bytes seconds" to $tmp/runs
  local r
  case $1 in
    true) r=$("$peak" /bin/true) ;;
    vdb-header) r=$("$peak" "$header" "$tmp/clip.vdb") ;;
    info) r=$("$peak" "$cubist" info "$tmp/clip.vdb") ;;
    heavy-start) r=$("$peak" "$cubist" --help) ;;
    info-before) r=$("$peak" "$before" info "$tmp/clip.vdb") ;;
  esac
  read -r bytes seconds status <<<"$r"
  [ "$status" = 0 ] || { log "$1 exited with $status"; exit 1; }
  echo "$1 $bytes $seconds" >>"$tmp/runs"
}
for k in "${kinds[@]}"; do run "$k"; done # the page cache warmed
: >"$tmp/runs"
runs=()
for r in $(seq 1 "$reps"); do runs+=("${kinds[@]}"); done
load0=$(cut -d' ' -f1 /proc/loadavg)
for k in $(printf '%s\n' "${runs[@]}" | shuf); do run "$k"; done
load1=$(cut -d' ' -f1 /proc/loadavg)

median() { # KIND COLUMN
  awk -v k="$1" -v c="$2" '$1 == k { print $c }' "$tmp/runs" | sort -g |
    awk '{ a[NR] = $1 } END { print (NR % 2 ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2) }'
}
info_s=$(median info 3)
echo "### A light process: \`cubist info\` on a .vdb header (320x240x150 clip, medians of $reps)"
echo
echo "| process | wall time | vs info | peak RSS | target |"
echo "|---|---|---|---|---|"
row() { # KIND LABEL TARGET
  local s b
  s=$(median "$1" 3)
  b=$(median "$1" 2)
  awk -v l="$2" -v s="$s" -v b="$b" -v i="$info_s" -v t="$3" \
    'BEGIN { printf "| %s | %.1f ms | %.2fx | %.1f MB | %s |\n", l, s * 1000, s / i, b / 1e6, t }'
}
target=$(awk -v s="$info_s" -v b="$(median info 2)" 'BEGIN { print (s <= 0.1 && b <= 40e6) ? "<= 0.1 s, 40 MB: met" : "<= 0.1 s, 40 MB: not met" }')
row info "\`cubist info CUBE.vdb\` (the light executable)" "$target"
row true "/bin/true" ""
row vdb-header "\`bench_vdb_header CUBE.vdb\` (OpenVDB alone reads the header)" ""
row heavy-start "\`cubist --help\` (the heavy half's start)" ""
[ -n "$before" ] && row info-before "\`cubist info CUBE.vdb\`, one binary (before)" ""
echo
echo "Each figure is the child's own wall time and ru_maxrss (wait4, bench_peak_rss); runs shuffled; $(date -u +%F), $(nproc) cores, load average $load0 at the start, $load1 at the end."
