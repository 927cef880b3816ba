#!/usr/bin/env python3
"""The table of `cubist view --benchmark` (issue 13) from the logs scripts/bench writes.

Each log is one run: STYLE_PLANE_BACKEND_REP.log holding what `cubist view --benchmark N`
prints. Every figure of a run is already a median over its N frames; the table gives the
median over the repetitions of each configuration, and the ratio style + draw / offline is
taken within each run (the offline renderer is timed on the same planes, interleaved frame by
frame) before its median is taken.

usage: view_table.py LOG_DIR [--load TEXT]
"""
import glob
import os
import re
import statistics
import sys

HEAD = re.compile(r"view benchmark: (\w+), (\w+) planes, (\d+) frames of (\d+)x(\d+) \((\d+) primitives a frame\), backend (.*)")
SPLIT = re.compile(r"([\d.]+) frames/s; per frame \(medians\): style ([\d.]+) ms, draw ([\d.]+) ms, upload ([\d.]+) ms, "
                   r"present ([\d.]+) ms, total ([\d.]+) ms")
OFFLINE = re.compile(r"on the same planes: ([\d.]+) ms; style \+ draw / offline ([\d.]+)x")
DRAG = re.compile(r"while dragging \(--drag-scale ([\d.]+), (\d+) pixels wide\): style \+ draw ([\d.]+) ms")
PRESENT_CPU = re.compile(r"present's CPU time \(every thread of the process, the software GL's included\): ([\d.]+) ms")

STYLES = ["paint", "voronoi", "shards", "mosaic", "tiles"]
PLANES = ["time", "oblique"]
RATIO_TARGET, LATENCY_TARGET = 1.1, 50.0


def parse(path):
    text = open(path).read()
    h, s, o = HEAD.search(text), SPLIT.search(text), OFFLINE.search(text)
    if not (h and s and o):
        raise SystemExit(f"view_table.py: {path}: not the output of cubist view --benchmark")
    r = {
        "style": h.group(1), "plane": h.group(2), "frames": int(h.group(3)), "w": int(h.group(4)),
        "h": int(h.group(5)), "prims": int(h.group(6)), "backend": h.group(7),
        "fps": float(s.group(1)), "style_ms": float(s.group(2)), "draw_ms": float(s.group(3)),
        "upload_ms": float(s.group(4)), "present_ms": float(s.group(5)), "total_ms": float(s.group(6)),
        "offline_ms": float(o.group(1)),
    }
    r["ratio"] = (r["style_ms"] + r["draw_ms"]) / r["offline_ms"] if r["offline_ms"] > 0 else float("nan")
    d = DRAG.search(text)
    if d:
        r["drag_ms"] = float(d.group(3))
    c = PRESENT_CPU.search(text)
    if c:
        r["present_cpu_ms"] = float(c.group(1))
    return r


def med(runs, key):
    v = [r[key] for r in runs if key in r]
    return statistics.median(v) if v else float("nan")


def ms(x):
    return f"{x:.0f}" if x >= 100 else f"{x:.1f}"


def main():
    args = sys.argv[1:]
    if not args:
        raise SystemExit(__doc__)
    folder, load = args[0], ""
    if "--load" in args:
        load = args[args.index("--load") + 1]
    runs = {}
    for path in sorted(glob.glob(os.path.join(folder, "*.log"))):
        name = os.path.basename(path)[:-4].split("_")
        if len(name) != 4:
            continue
        style, plane, backend, _ = name
        runs.setdefault((style, plane, backend), []).append(parse(path))
    if not runs:
        raise SystemExit(f"view_table.py: no logs in {folder}")
    reps = max(len(v) for v in runs.values())
    frames = max(r["frames"] for v in runs.values() for r in v)
    print(f"### `cubist view --benchmark {frames}` (scripts/bench: medians of {reps} runs{load})")
    print()
    print("| style, plane | size, primitives a frame | CPU back end: frames/s | style, draw, upload, present "
          "| offline | style + draw / offline (target <= 1.1x) | latency, plane event to image (target <= 50 ms) "
          "| GL back end: frames/s | GL draw | GL latency |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for style in STYLES:
        for plane in PLANES:
            cpu, gl = runs.get((style, plane, "cpu"), []), runs.get((style, plane, "gl"), [])
            if not cpu:
                continue
            first = cpu[0]
            prims = first["prims"]
            what = "a pixel layer" if prims <= 1 else f"{prims:,}"
            ratio, lat = med(cpu, "ratio"), med(cpu, "total_ms")
            cells = [
                f"{style}, {plane}",
                f"{first['w']}x{first['h']}, {what}",
                f"{med(cpu, 'fps'):.1f}",
                ", ".join(ms(med(cpu, k)) for k in ("style_ms", "draw_ms", "upload_ms", "present_ms")) + " ms",
                ms(med(cpu, "offline_ms")) + " ms",
                f"{ratio:.2f}x: " + ("met" if ratio <= RATIO_TARGET else "missed"),
                ms(lat) + " ms: " + ("met" if lat <= LATENCY_TARGET else "missed"),
            ]
            if gl:
                cells += [f"{med(gl, 'fps'):.1f}", ms(med(gl, "draw_ms")) + " ms", ms(med(gl, "total_ms")) + " ms"]
            else:
                cells += ["-", "-", "-"]
            print("| " + " | ".join(cells) + " |")
    print()
    drag = [(s, p, med(runs[(s, p, "cpu")], "drag_ms"), med(runs[(s, p, "cpu")], "style_ms") +
             med(runs[(s, p, "cpu")], "draw_ms")) for s in STYLES for p in PLANES if (s, p, "cpu") in runs]
    parts = [f"{s} {p} {d / f:.2f}x" for s, p, d, f in drag if d == d and f > 0]
    if parts:
        print("While dragging (`--drag-scale 0.5`), style + draw against full resolution's, CPU back end: " +
              ", ".join(parts) + ".")
    cpu = [(s, p, med(runs[(s, p, "cpu")], "present_cpu_ms")) for s in STYLES for p in PLANES if (s, p, "cpu") in runs]
    parts = [f"{s} {p} {ms(c)} ms" for s, p, c in cpu if c == c]
    if parts:
        print()
        print("Present's CPU time (every thread of the process, llvmpipe's included), CPU back end: " + ", ".join(parts) + ".")


if __name__ == "__main__":
    main()
