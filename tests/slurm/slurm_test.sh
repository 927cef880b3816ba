#!/usr/bin/env bash
# Slurm, for real (issue 15): a single-node Slurm cluster on this machine (tests/slurm/
# cluster.sh) runs scripts/submit's jobs. A 4-task array renders 40 frames of paint from the
# embedded clip (its first 40 frames at 160x120) with --mp4; the EXR and PNG frames must be
# bit-identical to one local `cubist render`, and the finishing job's MP4 must hold all 40
# frames. One task is cancelled (scancel, while the array waits for the
# preparing job): the finishing job must fail naming that chunk, and resubmitting it alone
# must complete the sequence. The chunks must compute nothing: the preparing job fills the
# cache, and no cache file is written after it.
#
#   slurm_test.sh CUBIST SOURCE_DIR   exits 0 on success, 77 (skipped) when not root or
#                                     slurm-wlm/munge are absent, 1 on failure
# Every daemon it starts is stopped on exit, failure included. CUBIST_SLURM_TEST_KEEP=1 keeps
# the temporary folder.
set -euo pipefail
cubist=$1
src=$2
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
# shellcheck source=cluster.sh
. "$here/cluster.sh"

why=$(slurm_cluster_missing)
if [ -n "$why" ]; then
  echo "SKIPPED: the Slurm test needs root and Debian's slurm-wlm and munge: $why"
  exit 77
fi

tmp=$(mktemp -d "${TMPDIR:-/tmp}/cubist-slurm-test.XXXXXX")
cleanup() {
  local rc=$?
  slurm_cluster_stop
  if [ "$rc" -ne 0 ]; then
    echo "--- logs (failed, rc $rc) ---"
    for f in "$tmp"/out/cubist-slurm/logs/*.log "$tmp"/cluster/slurmctld.log; do
      [ -f "$f" ] && { echo "== $f"; tail -n 15 "$f"; }
    done
  fi
  if [ "${CUBIST_SLURM_TEST_KEEP:-0}" = 1 ]; then echo "kept $tmp"; else rm -rf "$tmp"; fi
}
trap cleanup EXIT
trap 'exit 130' INT TERM
fail() { echo "FAILED: $*"; exit 1; }
step() { echo "[$SECONDS s] $*"; }
export CUBIST_PROGRESS=0

step "the input: the embedded clip's first 40 frames at 160x120"
"$cubist" ingest "$src/data-samples/box_320x240_150f.mp4" --frames 0:39 --scale 0.5 -o "$tmp/clip.vdb" >/dev/null
step "the reference: one local cubist render (its own cache)"
"$cubist" render "$tmp/clip.vdb" --style paint --cache-dir "$tmp/cache-local" --png -o "$tmp/ref" >/dev/null
nref=$(ls "$tmp/ref" | grep -c '^paint\.[0-9]*\.exr$')
[ "$nref" = 40 ] || fail "$tmp/ref: $nref frames (expected 40)"

step "starting slurmctld and slurmd"
slurm_cluster_start "$tmp/cluster" || fail "the cluster did not start"

step "submitting 4 chunks"
jobs=$("$src/scripts/submit" --slurm --tasks 4 --cubist "$cubist" -- \
  "$tmp/clip.vdb" -o "$tmp/out" --style paint --cache-dir "$tmp/cache" --mp4)
read -r -d '' prep array finish <<<"$jobs" || true
[ -n "$prep" ] && [ -n "$array" ] && [ -n "$finish" ] || fail "submit printed '$jobs' (expected three job ids)"
jobdir=$tmp/out/cubist-slurm
[ "$(cat "$jobdir/chunks")" = "$(printf '0 0 9\n1 10 19\n2 20 29\n3 30 39')" ] || fail "$jobdir/chunks: $(cat "$jobdir/chunks" | paste -sd';') (expected 0..9, 10..19, 20..29, 30..39)"
scontrol show job "$array" -o | grep -q "Dependency=afterok:$prep" || fail "array $array: no afterok dependency on $prep: $(scontrol show job "$array" -o | head -1)"

step "cancelling task 2 of array $array"
scancel "${array}_2"
state=$(slurm_wait_job "$prep" 60) || fail "the preparing job $prep did not end"
[ "$state" = COMPLETEDx1 ] || fail "the preparing job $prep: $state (expected COMPLETED)"
[ -f "$jobdir/prepared" ] || fail "$jobdir/prepared: missing after the preparing job"
state=$(slurm_wait_job "$finish" 90) || fail "the finishing job $finish did not end"
[ "$state" = FAILEDx1 ] || fail "the finishing job $finish: $state (expected FAILED: chunk 2 was cancelled)"
tasks=$(slurm_wait_job "$array" 5)
t2=$(scontrol show job "${array}_2" -o 2>&1 | sed -n 's/.* JobState=\([A-Z_]*\) .*/\1/p' || true)
case $tasks in COMPLETEDx3 | "CANCELLEDx1 COMPLETEDx3") ;; *) fail "array $array: $tasks (expected 3 completed, 1 cancelled)" ;; esac
[ "$t2" != COMPLETED ] || fail "task ${array}_2 completed (expected it cancelled)"
[ "$(cat "$jobdir/missing")" = 2 ] || fail "$jobdir/missing: '$(cat "$jobdir/missing" 2>/dev/null)' (expected chunk 2)"
grep -q "resubmit them alone with: .*submit --slurm --resubmit $jobdir" "$jobdir"/logs/finish-"$finish".log ||
  fail "the finishing job's log does not print the resubmit command"
for t in $(seq 21 30); do [ ! -e "$tmp/out/paint.$(printf %04d "$t").exr" ] || fail "frame $t exists (chunk 2 was cancelled)"; done

step "resubmitting the missing chunk alone"
jobs2=$("$src/scripts/submit" --slurm --resubmit "$jobdir" 2>"$tmp/resubmit.err") || fail "resubmit: $(cat "$tmp/resubmit.err")"
grep -q "chunks 2\$" "$tmp/resubmit.err" || fail "resubmit: $(cat "$tmp/resubmit.err" | paste -sd';') (expected chunk 2 alone)"
grep -q "^prepare" "$tmp/resubmit.err" && fail "resubmit submitted the preparing job again (it had succeeded)"
array2=$(echo "$jobs2" | sed -n 2p)
finish2=$(echo "$jobs2" | sed -n 3p)
state=$(slurm_wait_job "$finish2" 60) || fail "the second finishing job $finish2 did not end"
[ "$state" = COMPLETEDx1 ] || fail "the second finishing job $finish2: $state (expected COMPLETED)"
[ "$(slurm_wait_job "$array2" 5)" = COMPLETEDx1 ] || fail "array $array2: $(slurm_wait_job "$array2" 5) (expected one completed task)"
[ -f "$jobdir/finished" ] && [ ! -e "$jobdir/missing" ] || fail "$jobdir: no 'finished' marker, or 'missing' left"

step "comparing the frames with the local render"
n=$(ls "$tmp/out" | grep -c '^paint\.[0-9]*\.exr$')
[ "$n" = 40 ] || fail "$tmp/out: $n frames (expected 40)"
for f in "$tmp"/ref/paint.*.exr "$tmp"/ref/paint.*.png; do
  cmp -s "$f" "$tmp/out/$(basename "$f")" || fail "$tmp/out/$(basename "$f"): differs from the local render's frame"
done
# The finishing job's MP4: all 40 frames (cubist reads its header).
mp4=$("$cubist" info "$tmp/out/paint.mp4" 2>&1 | sed -n 's/^frames *\([0-9]*\).*/\1/p')
[ "$mp4" = 40 ] || fail "$tmp/out/paint.mp4: '$mp4' frames (expected 40, assembled by the finishing job)"
# The chunks read the cache the preparing job wrote: no cache file is newer than its marker.
newer=$(find "$tmp/cache" -type f -newer "$jobdir/prepared" -printf '%P ')
[ -z "$newer" ] || fail "$tmp/cache: written after the preparing job: $newer (expected the chunks to compute nothing)"
[ -n "$(find "$tmp/cache" -name 'worms-*.cbs')" ] || fail "$tmp/cache: no worms (expected the preparing job's solids there)"
step "passed: 40 frames bit-identical to the local render; chunk 2 resubmitted alone"
