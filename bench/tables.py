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
        # "Family/arg/arg" without Google Benchmark's own suffixes (iterations:, real_time, ...)
        # (an argument named in the program, such as "frames:3000", stays part of the key)
        own = ("iterations:", "repeats:", "threads:", "min_time:", "min_warmup_time:")
        key = "/".join(p for p in b["run_name"].split("/")
                       if not p.startswith(own) and p not in ("real_time", "process_time", "manual_time"))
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
    # cubist three ways, each against VTK in the same run: sliceCube (a new image, the leaves
    # found through the tree), CubeSlicer (a new image, the cube's leaf index) and CubeSlicer
    # into one image kept for the run (as vtkImageReslice keeps its output's array).
    ways = (("sliceCube", "cubist"), ("CubeSlicer", "cubist_slicer"), ("CubeSlicer, image reused", "cubist_slicer_into"))
    rows, first = [], None
    for mode in ("nearest", "linear", "cubic"):
        suffix = "" if mode == "linear" else "/" + mode  # linear keeps its old names
        vtk = runs.get("ObliqueSlice/vtkImageReslice" + suffix)
        if not vtk:
            continue
        for label, name in ways:
            mine = runs.get(f"ObliqueSlice/{name}" + suffix)
            if not mine:
                continue
            first = first or mine
            r = seconds(mine) / seconds(vtk)
            rows.append([mode, label, fmt_time(seconds(mine)), fmt_time(seconds(vtk)), fmt_ratio(r),
                         target(r <= 0.6, "<= 0.6x")])
    if not rows:
        return None
    inside = first.get("inside", 0) * 100

    def agree(mode):
        key = "" if mode == "linear" else "_" + mode
        d = ctx.get("max_abs_difference" + key)
        if d is None:
            return None
        return f"{mode} within {float(d):.1e} at {ctx.get('checked_pixels' + key)} pixels"
    checks = "; ".join(a for a in (agree(m) for m in ("nearest", "linear", "cubic")) if a)
    ties = ctx.get("tie_pixels_differing_nearest")
    index = ctx.get("cubist_slicer_index_ms")
    return (f"### Oblique 640x480 slice against vtkImageReslice ({ctx.get('cube')} colour cube, "
            f"medians of {reps(first)})\n\n"
            + table(["interpolation", "cubist", "cubist, Vec3 grid", "vtkImageReslice, 3-component float",
                     "ratio", "target"], rows)
            + f"\n\nPlane: {ctx.get('plane')}; {inside:.0f}% of its pixels lie inside the cube. "
            f"cubist: {ctx.get('cubist_threading')}; VTK: {ctx.get('vtk_threading')} (its default). "
            + (f"CubeSlicer's first slice, its leaf index built: {float(index.split()[0]):.1f} ms (not in the "
               "times above). " if index else "")
            + f"Checked before timing, at the pixels whose taps all lie inside: {checks}"
            + (f" (nearest: {ties} pixels within 1e-4 voxel of a rounding tie pick the other voxel)" if ties else "")
            + ".")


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
    renders = sorted((e for k, e in runs.items() if k.startswith("CliRender/")), key=lambda e: -e["frames"])
    if renders:
        info = next((e for k, e in runs.items() if k.startswith("CliInfo/")), None)
        floor = info["peak_rss_MB"] * 1e6 if info else None
        rows = [[f"{int(e['frames'])} frames", fmt_mb(e["vdb_MB"] * 1e6),
                 f"--frames {int(e['time_index'])}:{int(e['time_index']) + 9}", fmt_mb(e["peak_rss_MB"] * 1e6),
                 fmt_mb(e["peak_rss_MB"] * 1e6 - floor) if floor else "", fmt_time(seconds(e))] for e in renders]
        note = ""
        if len(renders) >= 2:
            note = (f"\n\nRender peak, {int(renders[0]['frames'])} frames / {int(renders[-1]['frames'])} frames: "
                    f"{fmt_ratio(renders[0]['peak_rss_MB'] / renders[-1]['peak_rss_MB'])}.")
        out.append(
            f"### Peak memory of `cubist render --style mosaic` on a long cube ({ctx.get('small_frame')} frames, "
            f"medians of {reps(renders[0])})\n\n"
            + table(["cube", ".vdb size", "output frames", "render peak RSS", "above the floor", "wall time"], rows)
            + note + " The frames stream through the ring buffer (ring 8: at most 17 frames held) from the "
            ".vdb opened with delayed loading (topology, then each frame's leaves as they are needed; reopened "
            "after every 128 MB of frames); the floor is the `cubist info` row above.")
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


def tracks(ctx, runs):
    def family(name):
        return next((e for k, e in runs.items() if k.split("/")[0] == name), None)
    fit, ev, kd = family("FitTracks"), family("EvaluateSolids"), family("KdTree6")
    if not fit and not ev and not kd:
        return None
    rows = []
    if kd:
        s = seconds(kd)
        rows.append([f"build a {int(kd['depth'])}-level kd-tree over 640x480x300 ({int(kd['cells'])} cells, "
                     "from a summed-area table)", fmt_time(s), target(s <= 1.0, "<= 1 s")])
    if fit:
        s = seconds(fit)
        rows.append([f"fit {int(fit['tracks'])} tracks of {int(fit['samples'])} samples "
                     f"({int(fit['control_points'])} control points, one factorisation)",
                     fmt_time(s), target(s <= 0.2, "<= 0.2 s")])
    if ev:
        s = seconds(ev)
        rows.append([f"evaluate {int(ev['solids'])} solids x {int(ev['params'])} tracks at one t "
                     f"({int(ev['present'])} present)", fmt_time(s), target(s <= 2e-3, "<= 2 ms")])
    first = fit or ev or kd
    return (f"### Rendering solids: tracks and kd-tree (medians of {reps(first)}; evaluation on TBB's 2 threads, "
            "the rest on one)\n\n"
            + table(["work", "time", "target"], rows)
            + "\n\nEvaluation computes each present solid's four basis weights once and applies "
            "them to its six tracks.")


def colour_fit(ctx, runs):
    fits = sorted((e for k, e in runs.items() if k.startswith("ColourFit/")),
                  key=lambda e: (e["spacing"], e["bound"]))
    if not fits:
        return None
    names = {0: "none", 1: "clamp control points", 2: "control points bounded (least squares)",
             3: "values clamped at evaluation"}
    base = {e["spacing"]: e for e in fits if e["bound"] == 0}
    rows = []
    for e in fits:
        b = base.get(e["spacing"])
        default = " (default)" if e["bound"] == 3 else ""
        rows.append([f"{int(e['spacing'])}", names[int(e["bound"])] + default, fmt_time(seconds(e)),
                     fmt_ratio(seconds(e) / seconds(b)) if b else "",
                     f"{e['rms']:.4f}", fmt_ratio(e["rms"] / b["rms"]) if b else "",
                     f"{100 * e['overshoot_max']:.1f}%", f"{100 * e['tracks_leaving']:.1f}%"])
    return (f"### Colour tracks: bounds against fit error ({int(fits[0]['tracks'])} tracks of 60 frames, "
            f"medians of {reps(fits[0])})\n\n"
            + table(["spacing (frames)", "bound", "time", "vs none", "fit error (RMS)", "vs none",
                     "worst overshoot (of range)", "tracks leaving their range"], rows)
            + "\n\nTracks: a texture in [0.05, 0.95] with noise +-0.01, half of them cut to or from black at a "
            "random frame. Overshoot: how far the curve, sampled 8 times a frame, leaves [min, max] of its "
            "samples, as a fraction of that range. Clamp control points: the free fit's points clamped to the "
            "range; bounded: least squares with every control point in the range (an active set); both keep "
            "the curve inside by the convex hull of the basis, but also pull in the peaks and ramp ends whose "
            "control polygon lies outside a curve that does not. Values clamped: the free fit, with its "
            "evaluation clamped to the range (stored per track in the solids file, version 2): never a "
            "larger error at the samples than the free fit.")


def growth(ctx, runs):
    grow = sorted((e for k, e in runs.items() if k.startswith("GrowAlongFlow/")), key=lambda e: e["separation"])
    rot = [e for k, e in runs.items() if k.startswith("RotationTrade/")]
    if not grow and not rot:
        return None
    out = []
    if grow:
        rows = []
        for e in grow:
            s = seconds(e)
            ok = s <= 5.0 if int(e["separation"]) == 8 else None
            rows.append([f"{e['separation']:g}", int(e["curves"]), fmt_time(s),
                         target(ok, "<= 5 s") if ok is not None else ""])
        out.append(f"### Growing worms along a flow (640x480x{int(grow[0]['frames'])}, RK2, step 1 frame, "
                   f"medians of {reps(grow[0])})\n\n"
                   + table(["separation (voxels)", "curves", "time", "target (default separation 8)"], rows)
                   + "\n\nThe field: a smooth time-varying flow (dx, dy, 1) stored as a Vec3 grid and "
                   "sampled trilinearly, as the analysis module's optical flow is. The paper: about 2 minutes.")
    if rot:
        names = {0: "euler", 1: "rk2", 2: "rk4"}
        rows = []
        for e in sorted(rot, key=lambda e: (e["method"], -e["step"])):
            rows.append([names[int(e["method"])], f"{e['step']:g}", fmt_time(seconds(e)), fmt_sci(e["max_error"]),
                         int(e["curves"])])
        out.append(f"### Grower integration: step and method against time and error (rigid rotation, "
                   f"640x480x100, medians of {reps(rot[0])})\n\n"
                   + table(["integrator", "step (frames)", "time", "max trajectory error (voxels)", "curves"], rows)
                   + "\n\nField (-w (y - 240), w (x - 320), 1), w = 0.02 rad/frame: exact paths are circles; "
                   "the error is the largest distance of any curve point from its circle.")
    return "\n\n".join(out)


FULL_FRAMES = 300  # the targets are for 640x480x300
PAPER_SECONDS = 20 * 60  # the paper's pre-processing, about 20 minutes


def fmt_faults(ctx, entry):
    """Minor page faults of one run, and what they cost at this machine's measured rate."""
    n = entry.get("page_faults")
    if n is None:
        return ""
    per = float(ctx.get("seconds_per_page_fault", "nan"))
    return f"{n / 1e3:.0f}k, ~{fmt_time(n * per)}" if n >= 1000 else f"{n:.0f}"


def fault_note(ctx):
    per = float(ctx.get("seconds_per_page_fault", "nan"))
    return (f"Page faults: the run's minor faults (first touches of fresh memory; each run starts "
            f"after malloc_trim, as a fresh process would) and their cost at the "
            f"{per * 1e6:.1f} us per 4 KiB page measured on this machine before timing "
            f"({4096 / per / 1e9:.2f} GB/s).")


def full_size_target(entry, ok, text):
    """A target that the issue states for the full-size cube; not judged on smaller ones."""
    n = int(entry["frames"])
    return target(ok, text) if n == FULL_FRAMES else f"{text}: not judged at {n} frames"


def fields(ctx, runs):
    both = runs.get("Fields/importance+orientation")
    if not both:
        return None
    imp, ori = runs.get("Fields/importance"), runs.get("Fields/orientation")
    n = int(both["frames"])
    rows = [["importance + orientation, one sweep", fmt_time(seconds(both)),
             fmt_time(seconds(both) / n), fmt_faults(ctx, both),
             f"{PAPER_SECONDS / seconds(both):.0f}x",
             full_size_target(both, seconds(both) <= 10.0, "<= 10 s")]]
    for e, label in ((imp, "importance alone"), (ori, "orientation (and coherence) alone")):
        if e:
            rows.append([label, fmt_time(seconds(e)), fmt_time(seconds(e) / n),
                         fmt_faults(ctx, e), "", ""])
    if imp and ori:
        apart = seconds(imp) + seconds(ori)
        rows.append(["the two alone, added", fmt_time(apart), fmt_time(apart / n), "", "",
                     f"one sweep / the two: {fmt_ratio(seconds(both) / apart)}"])
    return (f"### Importance and orientation ({ctx.get('cube')} colour cube, "
            f"medians of {reps(both)})\n\n"
            + table(["computation", "time per run", "per frame", "page faults",
                     "vs the paper's 20 min", "target"], rows)
            + f"\n\nFieldOptions defaults ({ctx.get('field_options')}); each run starts from a "
            "cube holding only the colour grid and includes storing the grids it adds. "
            f"TBB, {ctx.get('tbb_threads')} threads. " + fault_note(ctx))


def sat(ctx, runs):
    entries = sorted((e for k, e in runs.items() if k.startswith("Sat/")),
                     key=lambda e: e["coarsen"])
    if not entries:
        return None
    rows = []
    for e in entries:
        f = int(e["coarsen"])
        if f == 1:
            err = ["reference"] + [""] * 5
            tgt = full_size_target(e, seconds(e) <= 2.0, "<= 2 s")
        else:
            err = [f"{e['rel_err_median'] * 100:.3f}%", f"{e['rel_err_max'] * 100:.1f}%",
                   f"{e['slab_cut_mean']:.2f}", f"{e['slab_cut_max']:.2f}",
                   f"{e['cell_cut_mean']:.2f}", f"{e['cell_cut_max']:.2f}"]
            tgt = ""
        rows.append([f"{f}" + (" (full)" if f == 1 else ""), fmt_time(seconds(e)),
                     fmt_faults(ctx, e), fmt_mb(e["memory_MB"] * 1e6)] + err + [tgt])
    first = entries[0]
    return (f"### Summed-area table of the importance ({ctx.get('cube')}, medians of "
            f"{reps(first)})\n\n"
            + table(["coarsen", "build", "page faults", "memory", "box error, median", "box error, max",
                     "slab cut, mean (voxels)", "slab cut, max", "cell cut, mean", "cell cut, max",
                     "target"], rows)
            + f"\n\nBuild: `SummedAreaTable::build(cube, \"importance\", {{coarsen}})` from the "
            "importance grid (default options, computed once before timing). Box error: "
            "|coarse - full| / full boxSum over "
            f"{ctx.get('random_boxes')} random boxes one kd-tree slab ({ctx.get('slab')}, 15 "
            "frames) deep, sides log-uniform from 1/32 of the frame to the whole of it, at random "
            "fractional positions. Slab cut: for every frame t, the x that splits the importance "
            f"of the slab {ctx.get('slab')} x all y in half (the kd-tree's first cut, bisection on "
            "boxSum to 1e-6), |x_coarse - x_full|; cell cut: the same split inside "
            f"{ctx.get('cell_cuts')} random {ctx.get('cell')}-voxel cells of a slab (a depth-8 "
            "kd-tree cell). Page faults as in the importance table.")


def cpu_seconds(entry):
    scale = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[entry["time_unit"]]
    return entry["cpu_time"] * scale


def flow(ctx, runs):
    """computeFlow against the method alone in OpenCV (and, for the default confidence, against
    the method plus the confidence in OpenCV calls): real time and CPU time of all threads."""
    rows = []
    per_pair = lambda e: (seconds(e) / e["pairs"], cpu_seconds(e) / e["pairs"])
    both = lambda t: f"{fmt_time(t[0])} (CPU {fmt_time(t[1])})"
    ratio = lambda a, b: f"{fmt_ratio(a[0] / b[0])} (CPU {fmt_ratio(a[1] / b[1])})"
    for m, conf, peer, label in (
            ("dis", "", "dis", f"DIS, preset {ctx.get('dis_preset')} (PRESET_FAST), confidence none"),
            ("dis", "_change", "dis_change", f"DIS, preset {ctx.get('dis_preset')}, confidence change (the default)"),
            ("farneback", "", "farneback", "Farneback (0.5, 3, 15, 3, 5, 1.2, 0), confidence none")):
        mine, cv = runs.get(f"Flow/cubist_{m}{conf}"), runs.get(f"Flow/opencv_{peer}")
        if not mine or not cv:
            continue
        a, b = per_pair(mine), per_pair(cv)
        cv_text, vs = both(b), ratio(a, b)
        alone = runs.get("Flow/opencv_dis") if conf else None
        if alone:
            c = per_pair(alone)
            cv_text = f"DIS and the confidence: {both(b)}; DIS alone: {both(c)}"
            vs += f"; against DIS alone {ratio(a, c)}"
        rows.append([label, both(a), cv_text, vs, fmt_time(a[0] - b[0]), fmt_faults(ctx, mine)])
    if not rows:
        return None
    first = runs.get("Flow/cubist_dis") or runs.get("Flow/cubist_farneback")
    return (f"### Optical flow per frame pair ({ctx.get('flow_cube')} colour cube, "
            f"{int(first['pairs'])} pairs, medians of {reps(first)})\n\n"
            + table(["method", "cubist computeFlow", f"OpenCV {ctx.get('opencv_version')} alone",
                     "cubist / OpenCV", "cubist's overhead", "cubist's page faults (run)"], rows)
            + "\n\ncubist: `computeFlow` of the whole cube divided by its frame pairs (it reads "
            "each frame's luma straight from the colour grid's leaves, 8-bit sRGB, and stores the "
            "\"flow\" grid a slab of 8 frames at a time, blocks of one value as tiles, the store of a "
            "slab overlapped with the next slab's flows). OpenCV: `DISOpticalFlow::calc` / "
            "`calcOpticalFlowFarneback` alone on the same 8-bit grey frames, converted before timing; "
            "for the default, DIS plus the change confidence in OpenCV calls (absdiff, boxFilter, the "
            "noise estimate through filter2D and integral). Checked before timing: the two give the "
            "same flow of frame 0 (within 1e-3 px; with the confidence too). "
            f"OpenCV threads: {ctx.get('opencv_threads')}. Real time, and CPU time of all threads. "
            "Page faults as in the importance table.")


def scales(ctx, runs):
    entries = sorted((e for k, e in runs.items() if k.startswith("Scale/")),
                     key=lambda e: e["spatial_sigma"])
    if not entries:
        return None
    base = next((e for e in entries if e["spatial_sigma"] == 2), None)
    rows = []
    for e in entries:
        n = int(e["frames"])
        rows.append([f"{e['spatial_sigma']:g}" + (" (default)" if e is base else ""),
                     fmt_time(seconds(e)), fmt_time(seconds(e) * FULL_FRAMES / n),
                     fmt_ratio(seconds(e) / seconds(base)) if base else "",
                     f"{e['grating_max_deg']:.2f} / {e['grating_mean_deg']:.2f}",
                     f"{e['noisy_max_deg']:.2f} / {e['noisy_mean_deg']:.2f}",
                     f"{e['edge_within_3'] * 100:.1f}%", f"{e['edge_band_90']:g}",
                     fmt_faults(ctx, e)])
    n = int(entries[0]["frames"])
    return (f"### Smoothing scale: cost against effect (importance + orientation, "
            f"{ctx.get('scale_cube')} colour cube, medians of {reps(entries[0])})\n\n"
            + table(["spatialSigma", f"time per run ({n} frames)",
                     f"scaled to {FULL_FRAMES} frames", "vs default",
                     "grating error, max / mean (deg)", "noisy grating, max / mean (deg)",
                     "edge importance within 3 voxels", "band holding 90% (voxels)",
                     "page faults"], rows)
            + f"\n\nderivativeSigma 1, temporalSigma 1. Time: `computeImportanceAndOrientation` "
            f"on {n} frames, scaled linearly to {FULL_FRAMES}. Grating: 0.5 + 0.4 sin(2 pi "
            "(x cos a + y sin a) / 9), 192x192x3, a = 0, 17, 45, 71, 90, 133, 165 degrees; error "
            "of the middle frame's orientation against a + 90 degrees over the 128x128 interior "
            "pixels (max and mean over all angles); noisy: plus uniform noise of +-0.2 per pixel "
            "and frame. Edge: 0.1 | 0.9 at x = 32 + 2t in 128x16x16, frames 2..13: the fraction "
            "of the importance within 3 voxels of the edge, and the half-width that holds 90%. "
            "Page faults as in the importance table.")


def fmt_fps(entry):
    return f"{1.0 / seconds(entry):.0f}"


def fps_target(entry, fps):
    return target(1.0 / seconds(entry) >= fps, f">= {fps} frames/s")


def render_paint(ctx, runs):
    entries = sorted((e for k, e in runs.items() if k.startswith("Paint/")), key=lambda e: e["strokes"])
    if not entries:
        return None
    goals = {20000: 60, 60000: 30}
    brush = float(ctx.get("brush_coverage", "nan"))
    rows = []
    for e in entries:
        n = int(e["strokes"])
        rows.append([f"{n:,}", f"{e['footprint_frames']:.1f}", f"{e['footprint_frames'] * brush:.1f}",
                     fmt_time(seconds(e)), fmt_fps(e), fps_target(e, goals[n]) if n in goals else ""])
    return (f"### Paint strokes: stroke count against frame time ({ctx.get('frame')}, "
            f"medians of {reps(entries[0])})\n\n"
            + table(["strokes", "footprints cover (frames)", "paint laid down (frames)", "time per frame",
                     "frames/s", "target"], rows)
            + f"\n\nOne frame: `Style::frame(T, list)` plus `Rasteriser::draw` into a reused list and image, T advancing "
            f"one frame per iteration. Worm solids of {ctx.get('worms')}, present in every frame; "
            f"PaintParams defaults except importance_scale 1 and a stroke of {ctx.get('stroke')} pixels "
            f"for every count (with size jitter 0.25; the built-in brushes' mean opacity is "
            f"{ctx.get('brush_coverage')}: paint laid down = footprints x that). TBB, {ctx.get('tbb_threads')} threads.")


def render_voronoi(ctx, runs):
    entries = [e for k, e in runs.items() if k.startswith("Voronoi/")]
    if not entries:
        return None
    # bounded radii ascending, unbounded (0) last
    entries.sort(key=lambda e: e["radius"] if e["radius"] > 0 else float("inf"))
    rows = []
    for e in entries:
        r = e["radius"]
        rows.append([f"{r:g}" if r > 0 else "unbounded (default)", fmt_time(seconds(e)), fmt_fps(e),
                     f"{e['tests_per_pixel']:.1f}", f"{e['differ'] * 100:.2f}%",
                     fps_target(e, 60) if r <= 0 else ""])
    return (f"### Voronoi cells: cone radius against time and exactness ({int(entries[0]['cells']):,} worms, "
            f"{ctx.get('frame')}, medians of {reps(entries[0])})\n\n"
            + table(["radius (px)", "time per frame", "frames/s", "distance tests per pixel",
                     "pixels unlike the exact diagram", "target"], rows)
            + "\n\nVoronoiParams defaults (extend both, extent 3) apart from the radius. Pixels unlike the "
            f"exact diagram: the frame at T = {ctx.get('voronoi_check_t')} whose RGB differ from the unbounded "
            "diagram of `nearestCellsBruteForce` (every pixel against every cell; checked before timing: "
            "the unbounded rasteriser gives it exactly); a bounded cone leaves far pixels at the background.")


def render_shards(ctx, runs):
    entries = [e for k, e in runs.items() if k.startswith("Shards/")]
    if not entries:
        return None
    by = {(int(e["ring"]), int(e["spread"])): e for e in entries}
    rows = []
    for n in sorted({r for r, _ in by}):
        a, b = by.get((n, 0)), by.get((n, 1))
        row = [f"{n}" + (" (default)" if n == 8 else ""), f"{(2 * n + 1) * 640 * 480 * 12 / 1e6:.0f} MB"]
        for e in (a, b):
            row += ([fmt_time(seconds(e)), fmt_fps(e), f"{e['loads_per_frame']:.2f}, {e['load_ms']:.1f} ms"]
                    if e else ["", "", ""])
        row.append(fps_target(a, 60) if a and n == 8 else "")
        rows.append(row)
    first = entries[0]
    return (f"### Shards: ring size against frame time ({int(first['lines'])} key-framed cutting lines over the "
            f"{ctx.get('video_cube')} colour cube, medians of {reps(first)})\n\n"
            + table(["ring N", "ring at most (2N+1 frames)", "time per frame", "frames/s",
                     "ring loads per frame, their time", "time per frame, time_jitter N", "frames/s",
                     "ring loads per frame, their time", "target (N 8)"], rows)
            + "\n\nShardParams defaults apart from the ring; the second set of columns also sets "
            "time_jitter = N, so that the shards take their frames from the whole window t - N .. t + N. "
            "T plays the cube back and forth, one frame per iteration; the ring loads a frame from the "
            "cube (`cubeFrames`, a 640x480 slice of the colour grid) when its window moves. About "
            f"{int(first['primitives'])} shards per frame.")


def render_mosaic_tiles(ctx, runs):
    out = []
    m = runs.get("Mosaic")
    if m:
        out.append(f"### Mosaic ({ctx.get('video_cube')} colour cube, medians of {reps(m)})\n\n"
                   + table(["style", "tiles", "time per frame", "frames/s", "ring loads per frame, their time"],
                           [["MosaicParams defaults (6 x 4, ring 8, time jitter 4)", int(m["tiles"]),
                             fmt_time(seconds(m)), fmt_fps(m),
                             f"{m['loads_per_frame']:.2f}, {m['load_ms']:.1f} ms"]]))
    tiles = sorted((e for k, e in runs.items() if k.startswith("Tiles/")), key=lambda e: e["depth"])
    if tiles:
        rows = [[f"{e['depth']:g}", int(e["primitives"]), fmt_time(seconds(e)), fmt_fps(e),
                 fps_target(e, 60) if e["depth"] == 8 else ""] for e in tiles]
        out.append(f"### Tiles: kd-tree depth against frame time ({ctx.get('kd_cube')} cube, medians of "
                   f"{reps(tiles[0])})\n\n"
                   + table(["depth", "primitives (cells and dividing lines)", "time per frame", "frames/s",
                            "target"], rows)
                   + "\n\nKd-tree solids of depth 8 (`buildKdTree` from the summed-area table of a synthetic "
                   "importance, the luma gradient plus a floor, with the cube's colour means), built once; "
                   "TileParams defaults apart from the depth. A fractional depth draws the next level "
                   "over its parents.")
    return "\n\n".join(out) if out else None


def render_planes(ctx, runs):
    styles = ["Paint", "Voronoi", "Shards", "Mosaic", "Tiles"]
    rows = []
    first = None
    for st in styles:
        e = {k: runs.get(f"{st}Plane/{k}") for k in (0, 1, 2)}
        if not e[0]:
            continue
        first = first or e[0]
        t0 = seconds(e[0])
        row = [st.lower(), fmt_time(t0)]
        ok = True
        for k in (1, 2):
            if e[k]:
                r = seconds(e[k]) / t0
                ok = ok and r <= 1.5
                row += [fmt_time(seconds(e[k])), fmt_ratio(r)]
            else:
                row += ["", ""]
        loads = e[1].get("loads_per_frame") if e[1] else None
        row.append(f"{loads:.0f}" if loads is not None else "")
        row.append(target(ok, "<= 1.5x"))
        rows.append(row)
    if not rows:
        return None
    return (f"### Every style on any plane (640x480, medians of {reps(first)})\n\n"
            + table(["style", "time plane", "oblique (1,0,1)", "vs time", "x-t (y = 240)", "vs time",
                     "frames read per oblique frame", "target"], rows)
            + "\n\n`Style::frame(plane, T)` plus drawing, per frame, on the scenes of the tables above: paint 20,000 "
            "worms, voronoi 2,000 worms (unbounded radius), shards 32 lines (ring 8), the mosaic, tiles at depth 8. "
            "The time plane takes the style's time path; the others cut the solids: paint at each trajectory's "
            "crossings, voronoi by the exact nearest trajectory in 3D, shards, mosaic and tiles per pixel.")


def render_split(ctx, runs):
    names = [("paint_20000", "paint, 20,000 strokes", "Paint/20000"),
             ("paint_60000", "paint, 60,000 strokes", "Paint/60000"),
             ("voronoi_2000", "Voronoi, 2,000 worms, unbounded", "Voronoi/0"),
             ("shards_ring8", "shards, 32 lines, ring 8", "Shards/8/0"),
             ("mosaic", "mosaic", "Mosaic"),
             ("tiles_depth8", "tiles, depth 8", "Tiles/80")]
    rows = []
    for key, label, full in names:
        f, d = runs.get(f"FrameOnly/{key}"), runs.get(f"DrawOnly/{key}")
        if not f or not d:
            continue
        whole = runs.get(full)
        rows.append([label, fmt_time(seconds(whole)) if whole else "", fmt_time(seconds(f)),
                     fmt_time(seconds(d)), fmt_time(seconds(f) + seconds(d))])
    if not rows:
        return None
    empty = runs.get("DrawOnly/empty")
    out = [f"### Where a frame's time goes (medians of {reps(runs[f'FrameOnly/{names[0][0]}'])})\n\n"
           + table(["frame", "whole frame", "`Style::frame` alone", "`Rasteriser::draw` alone", "the two added"],
                   rows)
           + "\n\n`Style::frame` alone fills one reused draw list with T advancing as in a whole frame "
           f"(ring loads included); `draw` alone cycles through the lists of 8 frames made before timing."
           + (f" An empty 640x480 list draws in {fmt_time(seconds(empty))} (background and copy-out)."
              if empty else "")]
    pd = {int(e["variant"]): e for k, e in runs.items() if k.startswith("PaintDraw/")}
    if pd:
        labels = {0: "as drawn (brush mask and \"edges\" modulation)", 1: "without the modulation texture",
                  2: "solid parallelograms (no mask, no modulation)"}
        base = pd.get(0)
        prow = [[labels[v], fmt_time(seconds(e)), fmt_ratio(seconds(e) / seconds(base)) if base else ""]
                for v, e in sorted(pd.items())]
        out.append(f"### What a stroke's pixels cost (`draw` alone, 20,000 strokes, medians of "
                   f"{reps(next(iter(pd.values())))})\n\n"
                   + table(["strokes", "time per frame", "vs as drawn"], prow))
    return "\n\n".join(out)


def coherence(ctx, runs):
    entries = [e for k, e in runs.items() if k.startswith("StyleCoherence/") and "warp_style" in e]
    skipped = sorted(e.get("error_message", k) for k, e in runs.items()
                     if k.startswith("StyleCoherence/") and "warp_style" not in e)
    if not entries and not skipped:
        return None
    clips = {0: "box.mp4", 1: "vtest", 2: "generated"}
    styles = {0: "paint", 1: "voronoi", 2: "tiles"}
    variants = {0: "", 1: ", fade_frames 0", 2: ", not held still (before)"}
    entries.sort(key=lambda e: (e["clip"], e["style"], e["variant"]))
    rows, sizes = [], {}
    for e in entries:
        c, st, v = int(e["clip"]), int(e["style"]), int(e["variant"])
        sizes[c] = f"{clips[c]}: {int(e['width'])}x{int(e['height'])}, {int(e['frames'])} frames, " \
                   f"{e['static_fraction'] * 100:.0f}% of pixels static"
        warp_ratio = e["warp_style"] / e["warp_reseeded"]
        static_ratio = e["static_style"] / e["static_source"] if e["static_source"] > 0 else float("nan")
        worms = st in (0, 1)
        rows.append([clips[c], styles[st] + variants[v],
                     fmt_sci(e["warp_style"]), fmt_sci(e["warp_reseeded"]), fmt_sci(e["warp_source"]),
                     f"{warp_ratio:.3f}", target(warp_ratio <= 0.1, "<= 0.1") if st == 0 else "",
                     f"{e['static_style']:.2f}", f"{e['static_reseeded']:.1f}", f"{e['static_source']:.2f}",
                     fmt_ratio(static_ratio),
                     target(static_ratio <= 1.5, "<= 1.5x") if st == 0 and v != 2 and c in (1, 2) else "",
                     f"{int(e['births_static'])} / {int(e['deaths_static'])} of "
                     f"{int(e['births'])} / {int(e['deaths'])}" if worms else "",
                     f"{int(e['short_lived'])}" if worms else ""])
    out = ("### Temporal coherence: the styles against re-seeded strokes and the source (issues 5 and 12)\n\n"
           + table(["clip", "style", "warping error", "re-seeded", "source", "ratio", "target",
                    "static-background change (levels)", "re-seeded", "source", "vs source", "target",
                    "births / ends on the static background, of all", "born and ended inside 8 frames"], rows)
           + "\n\nClips, cut to stay quick: " + "; ".join(sizes[c] for c in sorted(sizes)) + " (generated: "
           "tests/support/static_clip.h, a flat static background with block and sensor noise before a moving "
           "textured disc). Each style with its defaults (the pipeline's recipe: paint's worms d_sep 6 down to 3 "
           "with importance, voronoi's 14; tiles' kd-tree of depth 6). Warping error (Lai et al. 2018): each output "
           "frame warped to the previous along the source's DIS (medium) optical flow, occlusions masked by a "
           "forward-backward check, mean squared sRGB difference over the unmasked pixels, averaged over the "
           "pairs; source: the source warped the same way (the floor). Static-background change "
           "(analysis::staticBackgroundChange): the output's mean |change| per frame in 8-bit sRGB levels on "
           "the pixels where the source's frame difference, box-filtered over 15x15, is below 2 levels; source: "
           "the source's own (its noise). Re-seeded (the flickering baseline of the same look): paint and "
           "voronoi, as many one-frame strokes as the style has alive, placed afresh at random on every frame, "
           "coloured, oriented and weighted from the video there; tiles, a kd-tree of the same depth whose cuts "
           "are drawn afresh at random on every frame, each cell its mean colour. Not held still: the worms "
           "grown and fitted with an empty growth::StillMask (births, ends and samples on the static background "
           "as before issue 12, item 2), same flow. Births / ends: worms that start after the first frame (end "
           "before the last) whose first (last) point lies on the static background of that frame pair; born and "
           "ended inside 8 frames: worms that do both within twice the default fade (they never reach full "
           "opacity: a blink at most). Targets: the warping error of paint at most a tenth of the re-seeded "
           "baseline's (issue 5), paint's static-background change at most 1.5x the source's on vtest and the "
           "generated clip (issue 12)."
           + (" Skipped: " + "; ".join(skipped) + "." if skipped else ""))
    cost = {int(e["held"]): e for k, e in runs.items() if k.startswith("GrowStillCost/") and "held" in e}
    if 0 in cost and 1 in cost:
        e0, e1 = cost[0], cost[1]
        out += (f"\n\n### What holding still costs the growth ({int(e1['width'])}x{int(e1['height'])}, "
                f"{int(e1['frames'])} frames of vtest, paint's recipe, medians of {reps(e1)})\n\n"
                + table(["growth", "time", "ratio"],
                        [["growCurves + makeWorms, no still mask", fmt_time(seconds(e0)), fmt_ratio(1.0)],
                         ["buildWorms with the defaults (the mask computed by growCurves and by makeWorms)",
                          fmt_time(seconds(e1)), fmt_ratio(seconds(e1) / seconds(e0))]]
                        + ([["one growth::StillMask alone", fmt_time(seconds(cost[2])),
                             fmt_ratio(seconds(cost[2]) / seconds(e0))]] if 2 in cost else []))
                + "\n\nThe fields (flow, importance, orientation) are in the cube before either is timed.")
    trade = flow_coherence(ctx, runs)
    if trade:
        out += "\n\n" + trade
    return out


def flow_coherence(ctx, runs):
    """Paint along each flow method and confidence (FlowCoherence/<clip>/<setting>)."""
    entries = [e for k, e in runs.items() if k.startswith("FlowCoherence/") and "warp_style" in e]
    if not entries:
        return None
    clips = {0: "box.mp4", 1: "vtest", 2: "generated"}
    presets = {0: "ultrafast", 1: "fast", 2: "medium"}
    confidences = {0: "none", 1: "change", 2: "change+structure"}
    entries.sort(key=lambda e: (e["clip"], e["method"], e["preset"] if e["method"] == 0 else 0, e["confidence"]))
    rows = []
    for e in entries:
        method = f"DIS {presets[int(e['preset'])]}" if e["method"] == 0 else "Farneback"
        default = e["method"] == 0 and e["preset"] == 1 and e["confidence"] == 1
        warp_ratio = e["warp_style"] / e["warp_reseeded"]
        static_ratio = e["static_style"] / e["static_source"] if e["static_source"] > 0 else float("nan")
        name = f"{method}, {confidences[int(e['confidence'])]}"
        rows.append([clips[int(e["clip"])], f"**{name} (default)**" if default else name,
                     f"{fmt_time(e['flow_pair_s'])} (CPU {fmt_time(e['flow_pair_cpu_s'])})",
                     f"{e['static_flow']:.3f} px",
                     fmt_sci(e["warp_style"]), f"{warp_ratio:.3f}",
                     f"{e['static_style']:.2f}", fmt_ratio(static_ratio),
                     f"{int(e['births_static'])} / {int(e['deaths_static'])} of "
                     f"{int(e['births'])} / {int(e['deaths'])}"])
    return ("### Temporal coherence: paint along each flow method and confidence (issue 12, the trade)\n\n"
            + table(["clip", "flow", "flow time per pair", "mean \\|flow\\| on the static background",
                     "paint's warping error", "vs re-seeded", "static-background change (levels)", "vs source",
                     "births / ends on the static background, of all"], rows)
            + "\n\nPaint with its defaults along the flow of each setting (FlowOptions otherwise the "
            "defaults), the clip's importance and orientation unchanged; clips, measures and re-seeded baseline as "
            "in the coherence table above (its paint rows are the default flow's). Flow time: `computeFlow` of "
            "the clip per frame pair, the median of 3 runs, real time and CPU time of all threads (the load moves "
            "them; the flow tables above time the methods with more repetitions); mean |flow|: over the issue's "
            "static background of every pair.")


def main(paths):
    sections, host = [], None
    for path in paths:
        ctx, runs = load(path)
        if host is None:
            load_avg = ", ".join(f"{x:.1f}" for x in ctx.get("load_avg", []))
            host = (f"{ctx.get('host_name')}: {ctx.get('num_cpus')} CPUs at "
                    f"{ctx.get('mhz_per_cpu')} MHz, load average {load_avg} at the start, "
                    f"{ctx.get('date')}")
        for make in (ingest, oblique, memory, interp, fields, sat, flow, scales, tracks, colour_fit, growth,
                     render_paint, render_voronoi, render_shards, render_mosaic_tiles, render_planes, render_split, coherence):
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
