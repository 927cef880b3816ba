#!/usr/bin/env bash
# What a render of a time window reads of a long input's cached worms (issue 15: "a render
# reads only the grids, and the time windows, that its style needs"; a Slurm task renders
# `--frames A:B` of the whole input's worms). Generated footage (ffmpeg's testsrc2 with
# temporal noise) of FRAMES frames at 320x240 is ingested chunked, its worms grown once with
# paint's recipe (`cubist grow --orientation --density importance`, the solids file in format
# version 3), and a copy of that file is made in version 2 (no block index: the reader checks
# it whole when it opens it). Then `render --style paint --solids W --frames A:A+15` is run
# for each, REPS times interleaved: bytes read (rchar of the run, /proc/self/io of a parent
# that reaps it), peak RSS and wall time, medians; the frames of both are compared byte for
# byte. Version 3 copies cut into blocks of 4, 64 and 256 KiB measure the block size (the reader
# reads any blocks its index gives).
#
#   bench/solids_window_bench.sh CUBIST [FRAMES] [REPS]   markdown table on stdout (FRAMES
#                                                         default 2000, REPS 5), progress on stderr.
set -euo pipefail
frames=${2:-2000}
reps=${3:-5}
log() { echo "solids_window_bench: $*" >&2; }
if ! command -v ffmpeg >/dev/null || ! command -v python3 >/dev/null; then
  echo "solids_window_bench: skipped (needs ffmpeg and python3)"
  exit 0
fi
tmp=$(mktemp -d "${TMPDIR:-/tmp}/cubist-solids-window.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
cp "$1" "$(dirname "$1")/libcubist_commands.so" "$tmp/"
cubist=$tmp/cubist
export CUBIST_PROGRESS=0
log "footage, ingest and worms ($frames frames of 320x240)"
ffmpeg -loglevel error -y -f lavfi -i "testsrc2=size=320x240:rate=30,noise=alls=12:allf=t" -frames:v "$frames" \
  -pix_fmt yuv420p -c:v libx264 -preset ultrafast "$tmp/clip.mp4"
"$cubist" ingest "$tmp/clip.mp4" -o "$tmp/clip.vdb" --chunk-frames 64 >/dev/null
"$cubist" grow "$tmp/clip.vdb" -o "$tmp/w3.cbs" --orientation --density importance --cache-dir "$tmp/cache" >/dev/null
rm -rf "$tmp/cache"
python3 - "$tmp" <<'PY'
# From the version 3 file cubist wrote (blocks of at most 16 KiB): a version 2 copy (no block
# index, the checksum over the whole payload) and version 3 copies cut into blocks of at most
# 4, 64 and 256 KiB (the reader takes any blocks its index gives), to measure the block size.
import struct, sys
tmp = sys.argv[1]
def fnv(b, h=1469598103934665603):
    for c in b:
        h = ((h ^ c) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h
d = open(tmp + '/w3.cbs', 'rb').read()
assert d[:8] == b'CBSOLIDS' and struct.unpack_from('<I', d, 8)[0] == 3
meta, = struct.unpack_from('<I', d, 32)
head_end = 32 + 4 + meta + 16
count, blocks = struct.unpack_from('<QQ', d, head_end - 16)
index_at = len(d) - 36 * blocks
records = []  # (bytes, t0, t1) in file order
at = head_end
while at < index_at:
    start = at
    t0, t1 = struct.unpack_from('<dd', d, at + 9)
    ntracks, = struct.unpack_from('<I', d, at + 25)
    at += 29
    for _ in range(ntracks):
        name, = struct.unpack_from('<H', d, at)
        at += 2 + name + 16
        n, = struct.unpack_from('<I', d, at)
        at += 4 + 8 * n + 16
    records.append((d[start:at], t0, t1))
assert len(records) == count and at == index_at
payload2 = d[32:head_end - 8] + d[head_end:index_at]
open(tmp + '/w2.cbs', 'wb').write(b'CBSOLIDS' + struct.pack('<IIQQ', 2, 0, len(payload2), fnv(payload2)) + payload2)
for kib in (4, 64, 256):
    cut = []  # [first, count, bytes, t0, t1]
    for i, (rec, t0, t1) in enumerate(records):
        if not cut or cut[-1][2] + len(rec) > kib * 1024:
            cut.append([i, 0, 0, t0, t1])
        b = cut[-1]
        b[1] += 1; b[2] += len(rec); b[3] = min(b[3], t0); b[4] = max(b[4], t1)
    head = d[32:head_end - 8] + struct.pack('<Q', len(cut))
    body, index, off = b'', b'', len(head)
    for first, n, size, t0, t1 in cut:
        blob = b''.join(r[0] for r in records[first:first + n])
        index += struct.pack('<QIddQ', off, n, t0, t1, fnv(blob))
        body += blob
        off += len(blob)
    payload = head + body + index
    open(f'{tmp}/w3-{kib}k.cbs', 'wb').write(b'CBSOLIDS' + struct.pack('<IIQQ', 3, 0, len(payload), fnv(head + index)) + payload)
PY
a=$((frames / 2))
b=$((a + 15))
measure() { # VERSION REP -> "rchar maxrss_kb seconds" appended to $tmp/m.VERSION
  local v=$1 r=$2
  rm -rf "$tmp/out$v"
  python3 - "$tmp/m.$v" "$cubist" render "$tmp/clip.vdb" --style paint --solids "$tmp/w$v.cbs" --frames "$a:$b" \
    -o "$tmp/out$v" <<'PY'
import os, resource, subprocess, sys, time
def rchar():
    for line in open('/proc/self/io'):
        if line.startswith('rchar:'):
            return int(line.split()[1])
r0, t0 = rchar(), time.monotonic()
p = subprocess.run(sys.argv[2:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
t1, r1 = time.monotonic(), rchar()
if p.returncode != 0:
    sys.exit('failed: ' + p.stderr.decode().strip())
rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
open(sys.argv[1], 'a').write(f'{r1 - r0} {rss} {t1 - t0:.3f}\n')
PY
}
variants=(3-4k 3 3-64k 3-256k 2)
log "render --frames $a:$b, ${variants[*]}, $reps rounds"
for ((r = 0; r < reps; ++r)); do
  for v in $(printf '%s\n' "${variants[@]}" | shuf); do measure "$v" "$r"; done
done
same=yes
for v in "${variants[@]}"; do
  for f in "$tmp"/out3/*; do cmp -s "$f" "$tmp/out$v/$(basename "$f")" || same=no; done
done
median() { sort -n | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }
col() { cut -d' ' -f"$2" "$tmp/m.$1" | median; }
worms=$("$cubist" info "$tmp/w3.cbs" | awk '/^solids/ {print $2}')
printf '| solids file (%s worms) | size | bytes read | peak RSS | wall |\n|---|---:|---:|---:|---:|\n' "$worms"
for v in "${variants[@]}"; do
  case $v in
  3-4k) what="version 3, blocks of 4 KiB" ;;
  3) what="version 3, blocks of 16 KiB (as cubist writes)" ;;
  3-64k) what="version 3, blocks of 64 KiB" ;;
  3-256k) what="version 3, blocks of 256 KiB" ;;
  2) what="version 2 (no block index)" ;;
  esac
  awk -v what="$what" -v size="$(stat -c %s "$tmp/w$v.cbs")" -v rd="$(col "$v" 1)" -v rss="$(col "$v" 2)" -v t="$(col "$v" 3)" \
    'BEGIN {printf "| %s | %.1f MB | %.2f MB | %.0f MB | %.2f s |\n", what, size / 1e6, rd / 1e6, rss / 1024, t}'
done
echo
echo "$frames frames of 320x240, render --frames $a:$b (16 frames), medians of $reps; frames byte-identical: $same; load $(cut -d' ' -f1-3 /proc/loadavg)"
