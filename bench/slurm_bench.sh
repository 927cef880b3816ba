#!/usr/bin/env bash
# Wall time of scripts/submit's Slurm jobs (issue 15) against one process: 120 frames of paint
# (the embedded clip's first 120 frames, 320x240), rendered by 1, 2 and 4 array tasks on a
# one-node cluster started here (tests/slurm/cluster.sh; root, slurm-wlm and munge), beside
# one `cubist render` with a cold cache (fields, solids and frames) and a warm one (frames
# only). Each Slurm run starts from an empty cache: the preparing job (submit to its marker)
# is timed apart from the array and the finishing job (the marker to the finishing job's).
# Runs are interleaved in a shuffled order; the table gives medians and the load average.
#
#   bench/slurm_bench.sh CUBIST [REPS]   markdown table on stdout, progress on stderr;
#                                        exits 0 without a table (a note) where Slurm
#                                        cannot start here
set -euo pipefail
reps=${2:-3}
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck source=../tests/slurm/cluster.sh
. "$root/tests/slurm/cluster.sh"
log() { echo "slurm_bench: $*" >&2; }
why=$(slurm_cluster_missing)
if [ -n "$why" ]; then log "skipped: $why"; exit 0; fi

tmp=$(mktemp -d "${TMPDIR:-/tmp}/cubist-slurm-bench.XXXXXX")
trap 'slurm_cluster_stop; rm -rf "$tmp"' EXIT
# A copy of the binary and its commands library (the two halves, issue 16 item 4): every run
# uses the same ones, whatever is rebuilt meanwhile.
cp "$1" "$(dirname "$1")/libcubist_commands.so" "$tmp/"
cubist=$tmp/cubist
export CUBIST_PROGRESS=0
now() { date +%s.%N; }
mtime() { stat -c %.6Y "$1"; }
minus() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.3f", a - b }'; }

"$cubist" ingest "$root/data-samples/box_320x240_150f.mp4" --frames 0:119 -o "$tmp/clip.vdb" >/dev/null
"$cubist" render "$tmp/clip.vdb" --style paint --cache-dir "$tmp/ref-cache" -o "$tmp/ref" >/dev/null
slurm_cluster_start "$tmp/cluster" >&2

run() { # KIND REP -> appends "KIND prepare array total" to $tmp/times
  local kind=$1 dir=$tmp/run-$1-$2 t0 t1 jobs fin state p f
  mkdir -p "$dir"
  case $kind in
    cold | warm)
      [ "$kind" = warm ] && cp -r "$tmp/ref-cache" "$dir/cache"
      t0=$(now)
      "$cubist" render "$tmp/clip.vdb" --style paint --cache-dir "$dir/cache" -o "$dir/out" >/dev/null ||
        { log "$kind: cubist render failed"; exit 1; }
      t1=$(now)
      echo "$kind - - $(minus "$t1" "$t0")" >>"$tmp/times"
      ;;
    slurm*)
      t0=$(now)
      jobs=$("$root/scripts/submit" --slurm --tasks "${kind#slurm}" --cubist "$cubist" -- \
        "$tmp/clip.vdb" -o "$dir/out" --style paint --cache-dir "$dir/cache" 2>"$dir/submit.err") ||
        { log "$kind: submit failed: $(cat "$dir/submit.err")"; exit 1; }
      fin=$(echo "$jobs" | sed -n 3p)
      state=$(slurm_wait_job "$fin" 600) || true
      if [ "$state" != COMPLETEDx1 ]; then
        log "$kind: the finishing job $fin: $state; its logs:"
        tail -n 5 "$dir"/out/cubist-slurm/logs/*.log >&2
        exit 1
      fi
      p=$(mtime "$dir/out/cubist-slurm/prepared")
      f=$(mtime "$dir/out/cubist-slurm/finished")
      echo "$kind $(minus "$p" "$t0") $(minus "$f" "$p") $(minus "$f" "$t0")" >>"$tmp/times"
      ;;
  esac
  for g in "$tmp"/ref/paint.*.exr; do
    cmp -s "$g" "$dir/out/$(basename "$g")" || { log "$kind: $(basename "$g") differs from the reference"; exit 1; }
  done
  rm -rf "$dir"
}

runs=()
for r in $(seq "$reps"); do for k in cold warm slurm1 slurm2 slurm4; do runs+=("$k $r"); done; done
load0=$(cut -d' ' -f1 /proc/loadavg)
t=$SECONDS
while read -r k r; do
  log "$k, run $r"
  run "$k" "$r"
done < <(printf '%s\n' "${runs[@]}" | shuf)
load1=$(cut -d' ' -f1 /proc/loadavg)
log "${#runs[@]} runs in $((SECONDS - t)) s"

python3 - "$tmp/times" "$reps" "$load0" "$load1" <<'PY'
import statistics, sys
rows = {}
for line in open(sys.argv[1]):
    k, p, a, t = line.split()
    rows.setdefault(k, []).append((p, a, t))
def med(vals):
    vals = [float(v) for v in vals if v != "-"]
    return statistics.median(vals) if vals else None
cold = med(t for _, _, t in rows["cold"])
warm = med(t for _, _, t in rows["warm"])
fmt = lambda v: "-" if v is None else f"{v:.1f} s"
print("| run | preparing job | array + finishing job | total | total / one process (cold) |")
print("|---|---|---|---|---|")
names = {"cold": "one `cubist render`, cold cache", "warm": "one `cubist render`, warm cache (frames only)",
         "slurm1": "Slurm, 1 task", "slurm2": "Slurm, 2 tasks", "slurm4": "Slurm, 4 tasks"}
for k in ["cold", "warm", "slurm1", "slurm2", "slurm4"]:
    p = med(x[0] for x in rows[k]); a = med(x[1] for x in rows[k]); t = med(x[2] for x in rows[k])
    print(f"| {names[k]} | {fmt(p)} | {fmt(a)} | {fmt(t)} | {t / cold:.2f}x |")
print()
print(f"Medians of {sys.argv[2]} runs each, interleaved in a shuffled order; load average {sys.argv[3]} at the start, {sys.argv[4]} at the end.")
PY
