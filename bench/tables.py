#!/usr/bin/python3
"""Prints the benchmark tables in markdown from Google Benchmark JSON files.

    tables.py RESULT.json...

Each file is the --benchmark_out of one bench/ program, run with repetitions and
--benchmark_report_aggregates_only; a benchmark's figure is its median aggregate (or its one
run, where it ran once). Ratios compare two benchmarks measured in the same program and run.
Only the standard library: run it with /usr/bin/python3.
"""
import json
import sys

DENSE_RGB_BYTES = 12  # float R, G, B


def load(path):
    """(context, {"Family/arg": entry}) with the median aggregate, else the single run."""
    with open(path) as f:
        doc = json.load(f)
    runs = {}
    for b in doc.get("benchmarks", []):
        key = "/".join(b["run_name"].split("/")[:2])
        if b.get("run_type") == "aggregate":
            if b.get("aggregate_name") == "median":
                runs[key] = b
        else:
            runs.setdefault(key, b)
    return doc.get("context", {}), runs


def seconds(entry):
    scale = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[entry["time_unit"]]
    return entry["real_time"] * scale


def fmt_time(s):
    if s >= 1.0:
        return f"{s:.2f} s"
    if s >= 1e-3:
        return f"{s * 1e3:.1f} ms"
    return f"{s * 1e6:.0f} us"


def fmt_mb(b):
    return f"{b / 1e6:.1f} MB"


def fmt_ratio(r):
    return f"{r:.2f}x"


def fmt_sci(v):
    return f"{v:.2e}"


def reps(entry):
    return entry.get("repetitions", 1)


def table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def target(ok, text):
    return f"{text}: {'met' if ok else 'MISSED'}"


def ingest(ctx, runs):
    rows = []
    for kind, label in (("png", "PNG, 8-bit RGB"), ("exr", "EXR, half RGB (ZIP)")):
        ing, dec = runs.get(f"Ingest/{kind}"), runs.get(f"DecodeOnly/{kind}")
        if not ing or not dec:
            continue
        r = seconds(ing) / seconds(dec)
        rows.append([label, f"{int(ing['frames'])}", fmt_mb(ing["disk_MB"] * 1e6),
                     fmt_time(seconds(ing)), fmt_time(seconds(dec)), fmt_ratio(r),
                     target(r <= 1.5, "<= 1.5x")])
    if not rows:
        return None
    n = reps(runs.get("Ingest/png") or runs.get("Ingest/exr"))
    decoders = "cv::imread (PNG); Imf::InputFile into a float RGB buffer (EXR)"
    return (f"### Ingest against decoding alone ({ctx.get('cube')} cube, medians of {n})\n\n"
            + table(["source", "frames", "on disk", "loadCube", "decode only", "ratio", "target"],
                    rows)
            + f"\n\nDecode only: {decoders}, same files, page cache warm. "
            f"loadCube threads: TBB, {ctx.get('tbb_threads')}.")


def oblique(ctx, runs):
    mine, vtk = runs.get("ObliqueSlice/cubist"), runs.get("ObliqueSlice/vtkImageReslice")
    if not mine or not vtk:
        return None
    r = seconds(mine) / seconds(vtk)
    rows = [["cubist sliceCube, Vec3 grid", ctx.get("cubist_threading"), fmt_time(seconds(mine)),
             fmt_ratio(r), target(r <= 1.0, "<= 1.0x")],
            ["vtkImageReslice, 3-component float vtkImageData", ctx.get("vtk_threading"),
             fmt_time(seconds(vtk)), fmt_ratio(1.0), ""]]
    inside = mine.get("inside", 0) * 100
    return (f"### Oblique 640x480 trilinear slice ({ctx.get('cube')} colour cube, "
            f"medians of {reps(mine)})\n\n"
            + table(["implementation", "threads", "time per slice", "vs vtkImageReslice",
                     "target"], rows)
            + f"\n\nPlane: {ctx.get('plane')}; {inside:.0f}% of its pixels lie inside the cube. "
            f"Checked before timing: the two agree within {float(ctx.get('max_abs_difference', 'nan')):.1e} "
            f"at all {ctx.get('checked_pixels')} pixels at least one voxel inside. "
            "VTK's threading is its default.")


def memory(ctx, runs):
    out = []
    grid = runs.get("ColorGrid/png")
    if grid:
        rows = [["grid memUsage()", grid["grid_B_per_voxel"]],
                ["process peak-RSS growth during loadCube", grid["peak_rss_growth_B_per_voxel"]],
                ["process RSS growth, cube held", grid["rss_growth_B_per_voxel"]],
                ["dense float RGB array", DENSE_RGB_BYTES]]
        out.append(
            f"### Memory of the colour grid ({ctx.get('color_cube')} PNG ingest, "
            f"{grid['active_fraction'] * 100:.0f}% of voxels stored)\n\n"
            + table(["measure", "bytes per voxel", "vs dense float RGB"],
                    [[m, f"{v:.2f}", fmt_ratio(v / DENSE_RGB_BYTES)] for m, v in rows]))
    slices = sorted((e for k, e in runs.items() if k.startswith("CliSlice/")),
                    key=lambda e: -e["frames"])
    if slices:
        info = next((e for k, e in runs.items() if k.startswith("CliInfo/")), None)
        floor = info["peak_rss_MB"] * 1e6 if info else None
        rows = []
        for e in slices:
            n = int(e["frames"])
            ingest_peak = ctx.get(f"ingest_{n}_peak_rss_bytes")
            peak = e["peak_rss_MB"] * 1e6
            rows.append([f"{n} frames", fmt_mb(e["vdb_MB"] * 1e6),
                         fmt_mb(float(ingest_peak)) if ingest_peak else "",
                         f"--time {int(e['time_index'])}", fmt_mb(peak),
                         fmt_mb(peak - floor) if floor else "", fmt_time(seconds(e))])
        if info:
            rows.append([f"floor: `cubist info`, {int(info['frames'])} frames", "", "", "",
                         fmt_mb(floor), "", fmt_time(seconds(info))])
        note = ""
        if len(slices) >= 2:
            r = slices[0]["peak_rss_MB"] / slices[-1]["peak_rss_MB"]
            note = (f"\n\nSlice peak, {int(slices[0]['frames'])} frames / "
                    f"{int(slices[-1]['frames'])} frames: {fmt_ratio(r)}.")
        out.append(
            f"### Peak memory of `cubist slice` on a long cube ({ctx.get('small_frame')} frames, "
            f"medians of {reps(slices[0])})\n\n"
            + table(["cube", ".vdb size", "`cubist ingest` peak RSS", "slice", "slice peak RSS",
                     "above the floor", "wall time"], rows)
            + note + " Each figure is the child process's own ru_maxrss (wait4); the .vdb files "
            "were written by `cubist ingest` of one PNG sequence (Blosc). The floor is what a cubist "
            "process takes to start and read a header.")
    return "\n\n".join(out) if out else None


def interp(ctx, runs):
    modes = [m for m in ("nearest", "linear", "cubic") if f"Interp/{m}" in runs]
    if not modes:
        return None
    base = runs.get("Interp/linear")
    rows = []
    for m in modes:
        e = runs[f"Interp/{m}"]
        rows.append([m, fmt_time(seconds(e)),
                     fmt_ratio(seconds(e) / seconds(base)) if base else "",
                     fmt_sci(e["rms_error"]), fmt_sci(e["max_error"])])
    first = runs[f"Interp/{modes[0]}"]
    return (f"### Interpolation: speed against accuracy ({ctx.get('cube')} float grid, "
            f"medians of {reps(first)})\n\n"
            + table(["interpolation", "time per slice", "vs linear", "RMS error", "max error"], rows)
            + f"\n\nField f = {ctx.get('field')} (range 0.25..0.75); plane: {ctx.get('plane')}; "
            f"error = slice value - f at the pixel's sample point, over the "
            f"{int(first['pixels'])} pixels whose taps all lie inside the cube. "
            f"TBB, {ctx.get('tbb_threads')} threads.")


def main(paths):
    sections, host = [], None
    for path in paths:
        ctx, runs = load(path)
        if host is None:
            load_avg = ", ".join(f"{x:.1f}" for x in ctx.get("load_avg", []))
            host = (f"{ctx.get('host_name')}: {ctx.get('num_cpus')} CPUs at "
                    f"{ctx.get('mhz_per_cpu')} MHz, load average {load_avg} at the start, "
                    f"{ctx.get('date')}")
        for make in (ingest, oblique, memory, interp):
            s = make(ctx, runs)
            if s:
                sections.append(s)
    if not sections:
        sys.exit("tables.py: no known benchmarks in " + ", ".join(paths))
    print(f"## cubist benchmarks\n\n{host}\n\n" + "\n\n".join(sections))


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
