#!/usr/bin/env bash
# render --frames A:B of a long clip (issue 15, item 1): the window and its margins against
# the whole clip, peak memory (max RSS) and wall time, each run with an empty cache (a miss:
# fields and solids computed). "window" is `render IN --style S --frames A:B`; "whole" is the
# same command with `--layers importance`, which keeps the pipeline on the whole-cube path
# (as every render was before the window): the whole clip loaded, analysed and grown over,
# plus one importance slice per output frame. Runs are interleaved in a shuffled order; the
# table gives medians over REPS and the load average.
#
#   bench/window_bench.sh CUBIST [REPS]   markdown table on stdout (REPS default 3), progress
#                                         on stderr. Clips from $CUBIST_DATA (default
#                                         /work/shared/data, see its MANIFEST.md): skipped with
#                                         a message when absent.
set -euo pipefail
reps=${2:-3}
data=${CUBIST_DATA:-/work/shared/data}
log() { echo "window_bench: $*" >&2; }
tmp=$(mktemp -d "${TMPDIR:-/tmp}/cubist-window-bench.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
cp "$1" "$(dirname "$1")/libcubist_commands.so" "$tmp/"
cubist=$tmp/cubist
export CUBIST_PROGRESS=0

# clip frames-to-render description
clips=()
[[ -f $data/videos/box.mp4 ]] && clips+=("$data/videos/box.mp4|400:404|box.mp4, 640x480, 455 frames")
[[ -f $data/videos/vtest_first12s_streamcopy.avi ]] &&
  clips+=("$data/videos/vtest_first12s_streamcopy.avi|100:104|vtest (first 12 s), 768x576, 120 frames")
if [[ ${#clips[@]} -eq 0 ]]; then
  log "no long clip in $data (videos/box.mp4, videos/vtest_first12s_streamcopy.avi): skipped"
  echo "window_bench: skipped (no long clip in $data)"
  exit 0
fi

run() { # CLIP-INDEX STYLE MODE -> appends "i style mode seconds maxrss_kb" to $tmp/times
  local i=$1 style=$2 mode=$3 clip frames extra=()
  IFS='|' read -r clip frames _ <<<"${clips[$i]}"
  [[ $mode == whole ]] && extra=(--layers importance)
  rm -rf "$tmp/cache" "$tmp/out"
  /usr/bin/time -f "%e %M" -o "$tmp/one" "$cubist" --cache-dir "$tmp/cache" render "$clip" --style "$style" \
    --frames "$frames" "${extra[@]}" -o "$tmp/out" >/dev/null 2>"$tmp/err" ||
    { log "failed: $(tail -1 "$tmp/err")"; exit 1; }
  echo "$i $style $mode $(cat "$tmp/one")" >>"$tmp/times"
}

runs=()
for r in $(seq 1 "$reps"); do
  for i in "${!clips[@]}"; do
    for s in paint tiles; do
      for m in window whole; do runs+=("$i,$s,$m"); done
    done
  done
done
load0=$(cut -d' ' -f1 /proc/loadavg)
for k in $(printf '%s\n' "${runs[@]}" | shuf); do
  IFS=, read -r i s m <<<"$k"
  log "$k"
  run "$i" "$s" "$m"
done
load1=$(cut -d' ' -f1 /proc/loadavg)

median() { sort -g | awk '{ a[NR] = $1 } END { print (NR % 2 ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2) }'; }
echo "| clip | frames | style | window: peak RSS | whole: peak RSS | window: wall s | whole: wall s | memory ratio | time ratio |"
echo "|---|---|---|---|---|---|---|---|---|"
for i in "${!clips[@]}"; do
  IFS='|' read -r _ frames what <<<"${clips[$i]}"
  for s in paint tiles; do
    get() { awk -v i="$i" -v s="$s" -v m="$1" -v c="$2" '$1 == i && $2 == s && $3 == m { print $c }' "$tmp/times" | median; }
    wt=$(get window 4) wm=$(get window 5) ht=$(get whole 4) hm=$(get whole 5)
    awk -v what="$what" -v f="$frames" -v s="$s" -v wt="$wt" -v wm="$wm" -v ht="$ht" -v hm="$hm" 'BEGIN {
      printf "| %s | %s | %s | %.0f MB | %.0f MB | %.1f | %.1f | %.2f | %.2f |\n", what, f, s, wm / 1024, hm / 1024, wt, ht, wm / hm, wt / ht }'
  done
done
echo
echo "Medians of $reps runs each, interleaved; load average $load0 before, $load1 after ($(nproc) cores)."
