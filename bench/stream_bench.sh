#!/usr/bin/env bash
# Peak memory against length (issue 15, item 4): `ingest`, `analyze --fields all`, `grow`
# (worms as paint grows them: --orientation --separation 6) and `render --style paint` of
# generated footage (ffmpeg's testsrc2 with temporal noise, H.264) at 640x480 and 1920x1080, streamed (ingest
# --chunk-frames K, then analyze of the chunked cube: window by window into chunked caches)
# against one file (ingest, then analyze of the one-file cube, held whole). Peak memory is
# the command's max RSS (/usr/bin/time), with an empty cache. One-file runs are made only
# where the whole cube and its fields fit in memory (the table says "not run" otherwise).
#
#   bench/stream_bench.sh CUBIST [SIZES]   markdown table on stdout, progress on stderr.
#     SIZES: "full" (default: 640x480 at 300, 1000 and 3000 frames, 1920x1080 at 100 and 300;
#     about 60 GB of disk at the peak and 30-60 minutes on two cores) or "small" (320x240 at
#     100 and 300 frames; a minute). CUBIST_STREAM_CASES="640x480 300 64 1;..." replaces
#     the cases (size, frames, chunk frames, 1 to run one file too). CUBIST_STREAM_DIR: the folder for the footage and cubes
#     (default a temporary folder, removed at the end).
set -euo pipefail
cubist=$1
sizes=${2:-full}
log() { echo "stream_bench: $*" >&2; }
if ! command -v ffmpeg >/dev/null; then
  echo "stream_bench: skipped (needs ffmpeg to generate footage)"
  exit 0
fi
if [[ -n ${CUBIST_STREAM_DIR:-} ]]; then
  tmp=$CUBIST_STREAM_DIR
  mkdir -p "$tmp"
else
  tmp=$(mktemp -d "${TMPDIR:-/tmp}/cubist-stream-bench.XXXXXX")
  trap 'rm -rf "$tmp"' EXIT
fi
# a copy of the program, so that a rebuild while the bench runs does not change it mid-table
mkdir -p "$tmp/bin"
cp "$1" "$(dirname "$1")/libcubist_commands.so" "$tmp/bin/"
cubist=$tmp/bin/cubist
export CUBIST_PROGRESS=0

# size frames chunk-frames one-file(1/0)
if [[ -n ${CUBIST_STREAM_CASES:-} ]]; then # "SIZE FRAMES K ONE;..." (ONE: 1 to run the one-file stages too)
  IFS=';' read -r -a cases <<<"$CUBIST_STREAM_CASES"
elif [[ $sizes == small ]]; then
  cases=("320x240 100 32 1" "320x240 300 32 1")
else
  cases=("640x480 300 64 1" "640x480 1000 64 1" "640x480 3000 64 0" "1920x1080 100 16 1" "1920x1080 300 16 0")
fi

measure() { # LABEL COMMAND... -> "seconds maxrss_kb" in $tmp/m.LABEL
  local label=$1
  shift
  /usr/bin/time -f "%e %M" -o "$tmp/m.$label" "$@" >/dev/null 2>"$tmp/err" ||
    { log "failed: $* : $(tail -1 "$tmp/err")"; exit 1; }
}
mb() { awk '{printf "%.0f MB", $2 / 1024}' "$tmp/m.$1"; }
secs() { awk '{printf "%.1f s", $1}' "$tmp/m.$1"; }

load0=$(cut -d' ' -f1 /proc/loadavg)
rows=()
for c in "${cases[@]}"; do
  read -r size frames k one <<<"$c"
  log "$size x $frames frames: footage"
  ffmpeg -loglevel error -y -f lavfi -i "testsrc2=size=$size:rate=30,noise=alls=12:allf=t" -frames:v "$frames" -pix_fmt yuv420p \
    -c:v libx264 -preset ultrafast "$tmp/clip.mp4"
  log "$size x $frames: streamed ingest (--chunk-frames $k) and analyze"
  rm -rf "$tmp/chunked.vdb"* "$tmp/cache"
  measure si "$cubist" ingest "$tmp/clip.mp4" -o "$tmp/chunked.vdb" --chunk-frames "$k"
  measure sa "$cubist" analyze "$tmp/chunked.vdb" --fields all --cache-dir "$tmp/cache"
  disk=$(du -sh --apparent-size "$tmp" | cut -f1)
  # grow (worms as paint grows them: flow and orientation from the cache above, a window at
  # a time), then render paint as a user runs it (its own worms, streamed into the cache, then
  # every frame drawn)
  log "$size x $frames: streamed grow and render paint"
  measure sg "$cubist" grow "$tmp/chunked.vdb" -o "$tmp/worms.cbs" --orientation --separation 6 --cache-dir "$tmp/cache"
  rm -rf "$tmp/out"
  measure sr "$cubist" render "$tmp/chunked.vdb" --style paint --cache-dir "$tmp/cache" -o "$tmp/out"
  # again, its worms cached: the drawing alone (the worms read a window of frames at a time)
  rm -rf "$tmp/out"
  measure sh "$cubist" render "$tmp/chunked.vdb" --style paint --cache-dir "$tmp/cache" -o "$tmp/out"
  rm -rf "$tmp/chunked.vdb"* "$tmp/cache" "$tmp/out" "$tmp/worms.cbs"
  oi="not run" oa="not run" og="not run"
  if [[ $one == 1 ]]; then
    log "$size x $frames: one-file ingest, analyze and grow"
    measure oi "$cubist" ingest "$tmp/clip.mp4" -o "$tmp/one.vdb"
    measure oa "$cubist" analyze "$tmp/one.vdb" --fields all --cache-dir "$tmp/cache"
    measure og "$cubist" grow "$tmp/one.vdb" -o "$tmp/worms.cbs" --orientation --separation 6 --cache-dir "$tmp/cache"
    oi="$(mb oi), $(secs oi)" oa="$(mb oa), $(secs oa)" og="$(mb og), $(secs og)"
    rm -rf "$tmp/one.vdb" "$tmp/cache" "$tmp/worms.cbs"
  fi
  rows+=("| $size | $frames | $k | $(mb si), $(secs si) | $oi | $(mb sa), $(secs sa) | $oa | $(mb sg), $(secs sg) | $og | $(mb sr), $(secs sr) | $(mb sh), $(secs sh) | $disk |")
  log "row: ${rows[-1]}"
done
load1=$(cut -d' ' -f1 /proc/loadavg)

echo "### Peak memory against length: every stage, streamed and one file (\`bench/stream_bench.sh\`)"
echo
echo "| size | frames | chunk frames | ingest, streamed: peak, time | ingest, one file | analyze --fields all, streamed: peak, time | analyze, one file | grow (worms as paint grows them), streamed | grow, one file | render paint (its worms and every frame), streamed | render paint again (worms cached) | disk, streamed cube and fields |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
printf '%s\n' "${rows[@]}"
echo
echo "Generated footage (testsrc2 with noise=alls=12:allf=t, libx264 ultrafast, as in the ingest table), one run each, empty caches; $(date -u +%F), $(nproc) cores, load average $load0 at the start, $load1 at the end. Peak: max RSS of the command; time: its wall time."
