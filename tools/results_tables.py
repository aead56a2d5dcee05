#!/usr/bin/python3
"""Builds docs/results/ from the evaluations deploy/experiments.sh wrote
(EXPERIMENTS_DIR/<condition>/eval.json): Table I and Table II beside the seed
paper's numbers (Markdown and CSV), the conditions beyond the paper, the error
against speed for both systems, the update rate against the number of
markers (paper Fig. 6) and the marker intensity over days (Fig. 7), each run's
registered-error plot (tools/plot_run.py's), and the targets checked. Plots with
matplotlib (Debian's python3-matplotlib, for /usr/bin/python3), as SVG and PNG.

usage: results_tables.py EXPERIMENTS_DIR RESULTS_DIR [--depth service|oracle] [--calibration service|optics|truth]
                        [--preset realistic|ideal] [--seed N]
"""
import csv
import datetime
import json
import math
import pathlib
import shutil
import sys

# Seed paper, Table I: Polaris norm, NIR-3D norm, X, Y, Z, spatial -- RMSE (CI), mm.
PAPER_T1 = {
    "static": ((0.29, 0.24), (1.42, 1.09), (0.50, 0.38), (0.50, 0.36), (1.23, 0.96), (0.87, 0.89)),
    "1mm": ((0.18, 0.14), (1.61, 1.27), (0.49, 0.37), (0.51, 0.39), (1.45, 1.15), (0.78, 0.80)),
    "5mm": ((0.39, 0.33), (5.82, 4.94), (1.82, 1.34), (1.76, 1.19), (5.24, 4.60), (2.61, 2.71)),
    "10mm": ((0.69, 0.61), (11.94, 11.00), (4.13, 3.38), (5.66, 5.01), (9.67, 9.19), (5.69, 6.01)),
    "blood": (None, (1.62, 1.28), (0.49, 0.38), (0.51, 0.39), (1.46, 1.15), (0.79, 0.81)),
    "tissue": (None, (1.71, 1.36), (0.49, 0.39), (0.50, 0.38), (1.56, 1.24), (0.89, 0.91)),
}
T1_NAMES = {"static": "Static test", "1mm": "1 mm/s", "5mm": "5 mm/s", "10mm": "10 mm/s",
            "blood": "Blood occlusion (1 mm/s)", "tissue": "Tissue occlusion (1 mm/s)"}
# Table II: NIR-3D norm, X, Y, Z, spatial; then the single-marker error row.
PAPER_T2 = {
    "patch": (((1.83, 1.49), (0.57, 0.44), (0.59, 0.46), (1.64, 1.35), (0.93, 0.95)), (1.62, 1.65)),
    "patch-blood": (((1.85, 1.52), (0.58, 0.45), (0.57, 0.45), (1.67, 1.38), (0.95, 0.97)), (1.59, 1.62)),
    "patch-tissue": (None, None),  # the paper's third row did not survive in our copy of the text
}
T2_NAMES = {"patch": "Unoccluded", "patch-blood": "Blood occlusion", "patch-tissue": "Tissue occlusion"}
SPEEDS = [("static", 0), ("1mm", 1), ("5mm", 5), ("10mm", 10), ("20mm", 20), ("50mm", 50), ("100mm", 100)]


def write_csv(path, header, rows):
    """One CSV of the results; None cells are written empty."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows([["" if v is None else v for v in row] for row in rows])


def fmt(v):
    return "—" if v is None else "%.2f (%.2f)" % v


def stat(s, key):
    return (s[key]["rmse_mm"], s[key]["ci95_mm"]) if s and key in s else None


def system(e, name):
    for s in e.get("systems", []):
        if s["system"] == name and "norm" in s:
            return s
    return None


def floor_of(t):
    f = (t or {}).get("reference_floor")
    return f["floor_mm"] if f else None


def floors(t, x):
    a, b = floor_of(t), floor_of(x)
    return "%.3f / %.3f" % (a, b) if a is not None and b is not None else "—"


def opt_note(e):
    for s in e.get("systems", []):
        if s["system"] == "optical tracker" and "error" in s:
            return s["error"]
    return None


def main():
    args = sys.argv[1:]
    opts = {"--depth": "service", "--calibration": "truth", "--preset": "realistic", "--seed": "1"}
    for flag in list(opts):
        if flag in args:
            k = args.index(flag)
            opts[flag] = args[k + 1]
            del args[k:k + 2]
    depth, calibration, preset, seed = opts["--depth"], opts["--calibration"], opts["--preset"], opts["--seed"]
    if len(args) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    exp, res = pathlib.Path(args[0]), pathlib.Path(args[1])
    if not exp.is_dir():
        print("results_tables: %s: no such directory" % exp, file=sys.stderr)
        return 2
    res.mkdir(parents=True, exist_ok=True)
    (res / "plots").mkdir(exist_ok=True)
    ev = {}
    unreadable = []  # files that are not JSON objects: named, what they hold left out, exit status 1

    def read_json(f):
        try:
            v = json.loads(f.read_text())
            if isinstance(v, dict):
                return v
            err = "not a JSON object"
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            err = str(e)
        unreadable.append(f)
        print("results_tables: %s: %s; left out" % (f, err), file=sys.stderr)
        return None

    for d in sorted(exp.iterdir()):
        f = d / "eval.json"
        if f.is_file():
            e = read_json(f)
            if e is None:
                continue
            ev[d.name] = e
            # Table II: what a perfect measurement scores (tools/truth_floor.py), and each marker's
            # error against its true position (tools/compare_truth.py).
            for key, name in (("truth_floor", "truth_floor.json"), ("truth_markers", "truth_markers.json")):
                f2 = d / name
                if f2.is_file() and f2.read_text().strip():
                    v = read_json(f2)
                    if v is not None:
                        ev[d.name][key] = v
            # Per-run plots for the accuracy conditions (the rate and intensity runs are static).
            for ext in ("svg", "png"):  # tools/plot_run.py's, of the runs with the registered error
                if (d / ("plot." + ext)).is_file() and not d.name.startswith(("rate-", "age-")):
                    shutil.copy(d / ("plot." + ext), res / "plots" / (d.name + "." + ext))
    md = []
    stamp = datetime.date.today().isoformat()
    md.append("# Results on the virtual bench\n")
    md.append("Bench: the **%s** preset (docs/simulation.md), seed %s. Both presets over seeds 1-5, with the "
              "spread across seeds: [seeds.md](seeds.md) (`deploy/experiments-seeds.sh`).\n" % (preset, seed))
    md.append("Regenerated by `deploy/experiments.sh` (%s; depth: %s; calibration: %s; each condition a separate "
              "run of the whole system; metrics by `nirtrack-eval`, [docs/evaluation.md](../evaluation.md)). Each "
              "cell: **ours** RMSE (95 %% one-sided CI) · paper's RMSE (CI), mm. Ours is the tool trajectory at "
              "arrival (the paper's time base); the optical tracker is the bench's Polaris model.\n" % (
                  stamp, depth, "the bench's true parameters, from files" if calibration == "truth" else
                  "nirtrack-calibrate (board + robot workflows, served on the durable topics%s)" % (
                      "; the metric model fitted on the still board's averaged frames, `--calibration optics`"
                      if calibration == "optics" else "")))
    cal = exp / "calibration" / "against-truth.json"
    if calibration != "truth" and cal.is_file():
        c = json.loads(cal.read_text())
        def g(k, f="%.3f"):
            return f % c[k] if isinstance(c.get(k), (int, float)) else "—"
        md.append("The calibration the runs used, against the bench's truth (`tools/compare_calibration.py`): NIR "
                  "fx %s %%, principal point %s / %s px, reprojection RMS %s px; nir_T_plenoptic %s mm / %s°; "
                  "world_T_nir %s mm / %s°; plenoptic metric model fit RMS %s mm, %s mm from the true thin lens "
                  "at worst over its range.\n" % (
                      g("nir_fx_error_pct"), g("nir_cx_error_px", "%.2f"), g("nir_cy_error_px", "%.2f"),
                      g("nir_rms_px"), g("nir_T_plenoptic_translation_error_mm"),
                      g("nir_T_plenoptic_rotation_error_deg"), g("world_T_nir_translation_error_mm"),
                      g("world_T_nir_rotation_error_deg"), g("metric_fit_rms_mm"), g("metric_model_max_error_mm", "%.2f")))

    # Table I
    rows = []
    md.append("## Table I — tool tests\n")
    md.append("| condition | optical tracker | NIR-3D norm | X | Y | Z | spatial | samples |")
    md.append("|---|---|---|---|---|---|---|---|")
    for key, name in T1_NAMES.items():
        e = ev.get(key)
        p = PAPER_T1[key]
        if not e:
            md.append("| %s | not run | | | | | | |" % name)
            continue
        t = system(e, "NIR-3D tool, at arrival")
        o = system(e, "optical tracker")
        ours = [stat(o, "norm")] + [stat(t, k) for k in ("norm", "x", "y", "z", "spatial")]
        cells = []
        for i, (a, b) in enumerate(zip(ours, p)):
            if i == 0 and a is None:
                cells.append("%s · %s" % (opt_note(e) or "—", "n/a" if b is None else fmt(b)))
            else:
                cells.append("**%s** · %s" % (fmt(a), "n/a" if b is None else fmt(b)))
        md.append("| %s | %s | %d |" % (name, " | ".join(cells), t["samples"] if t else 0))
        rows.append([key] + [x for a in ours for x in (a or (None, None))])
    write_csv(res / "table1.csv", ["condition", "optical_rmse", "optical_ci", "norm_rmse", "norm_ci", "x_rmse", "x_ci",
                                   "y_rmse", "y_ci", "z_rmse", "z_ci", "spatial_rmse", "spatial_ci"], rows)

    # Table II
    rows = []
    md.append("\n## Table II — markers on a tissue patch (1 mm/s)\n")
    md.append("The patch deforms (a 1.5 mm bulge every 4 s) and its markers with it, which the robot's path does "
              "not: *a perfect measurement* is what the markers' true average scores against the robot "
              "(norm, and Z; `tools/truth_floor.py` on the run's ground truth, which `nirtrack-eval` never reads). "
              "Their average is not the robot's reference point, so the tool is aligned along the path's line too "
              "(`nirtrack-eval --tool-offset-unknown`), as a single marker. *Against the truth*: each marker's 3D "
              "error against where it truly was, deformation and all (RMS over markers and frames, "
              "`tools/compare_truth.py`) — what tracking deforming tissue is about; the paper could not measure it.\n")
    md.append("| condition | NIR-3D norm | X | Y | Z | spatial | single-marker norm | a perfect measurement: norm / Z | "
              "markers against the truth |")
    md.append("|---|---|---|---|---|---|---|---|---|")
    for key, name in T2_NAMES.items():
        e = ev.get(key)
        p, ps = PAPER_T2[key]
        if not e:
            md.append("| %s | not run | | | | | | | |" % name)
            continue
        t = system(e, "NIR-3D tool, at arrival")
        ours = [stat(t, k) for k in ("norm", "x", "y", "z", "spatial")]
        cells = ["**%s** · %s" % (fmt(a), fmt(b) if p else "—") for a, b in zip(ours, p or [None] * 5)]
        single = e.get("single_marker_mean_mm")
        cells.append("**%s** · %s" % ("—" if single is None else "%.2f" % single, fmt(ps) if ps else "—"))
        tf = e.get("truth_floor")
        cells.append("%.2f / %.2f" % (tf["norm_mm"], tf["z_mm"]) if tf else "—")
        tm = e.get("truth_markers")
        cells.append("%.2f" % tm["rms_3d_mm"] if tm and tm.get("rms_3d_mm") is not None else "—")
        md.append("| %s | %s |" % (name, " | ".join(cells)))
        rows.append([key] + [x for a in ours for x in (a or (None, None))] + [single] +
                    ([tf["norm_mm"], tf["z_mm"]] if tf else [None, None]) + [tm.get("rms_3d_mm") if tm else None])
    write_csv(res / "table2.csv", ["condition", "norm_rmse", "norm_ci", "x_rmse", "x_ci", "y_rmse", "y_ci", "z_rmse",
                                   "z_ci", "spatial_rmse", "spatial_ci", "single_marker_rmse", "perfect_norm_rmse",
                                   "perfect_z_rmse", "markers_truth_rms"], rows)

    # Beyond the paper and the speed plot
    md.append("\n## Speed (beyond the paper: 20, 50, 100 mm/s) and cardiac-like motion\n")
    md.append("*floor*: what a measurement without any error would score against the robot's closest sample, "
              "at arrival / at exposure: the robot's own noise (estimated from its samples) and its sampling, "
              "the path's motion between a sample's time and the closest robot sample's "
              "([evaluation.md](../evaluation.md#what-it-measures-seed-paper-iif), item 8).\n")
    md.append("*predicted*: the same condition run with `track.predict_to_publish: true` (each estimate "
              "predicted to its publish time), at arrival; its floor at arrival in brackets.\n")
    md.append("| condition | NIR-3D at arrival | NIR-3D at exposure | floor | NIR-3D predicted, at arrival | spatial | optical tracker | latency mean / p95 [ms] |")
    md.append("|---|---|---|---|---|---|---|---|")
    pts = {"ours": [], "ours_exposure": [], "ours_predicted": [], "optical": [], "paper": [], "paper_polaris": [],
           "floor_arrival": [], "floor_exposure": []}
    for key, speed in SPEEDS + [("cardiac", None)]:
        e = ev.get(key)
        if not e:
            continue
        t = system(e, "NIR-3D tool, at arrival")
        x = system(e, "NIR-3D tool, at exposure")
        o = system(e, "optical tracker")
        pr = system(ev.get(key + "-pred", {}), "NIR-3D tool, at arrival")
        pr_floor = floor_of(pr)
        lat = e.get("latency_ms", {})
        md.append("| %s | %s | %s | %s | %s | %s | %s | %.1f / %.1f |" % (
            key, fmt(stat(t, "norm")), fmt(stat(x, "norm")), floors(t, x),
            ("%s [%.3f]" % (fmt(stat(pr, "norm")), pr_floor) if pr_floor else fmt(stat(pr, "norm"))) if pr else "not run",
            fmt(stat(t, "spatial")),
            fmt(stat(o, "norm")) if o else (opt_note(e) or "—"), lat.get("mean") or 0, lat.get("p95") or 0))
        if speed is not None:
            if t: pts["ours"].append((speed, t["norm"]["rmse_mm"]))
            if x: pts["ours_exposure"].append((speed, x["norm"]["rmse_mm"]))
            if pr: pts["ours_predicted"].append((speed, pr["norm"]["rmse_mm"]))
            if o: pts["optical"].append((speed, o["norm"]["rmse_mm"]))
            if t: pts["floor_arrival"].append((speed, floor_of(t)))
            if x: pts["floor_exposure"].append((speed, floor_of(x)))
            if key in PAPER_T1:
                pts["paper"].append((speed, PAPER_T1[key][1][0]))
                if PAPER_T1[key][0]: pts["paper_polaris"].append((speed, PAPER_T1[key][0][0]))
    speed_plot(res / "speed", pts)
    md.append("\n![error against speed](speed.svg)\n")

    # Fig. 6: update rate against the number of markers.
    f6 = []
    for n in (1, 2, 4, 6, 8, 10):
        full, hybrid, fused = (ev.get("rate-%d-%s" % (n, m)) for m in ("full_3d", "hybrid", "fused"))
        if not full and not hybrid and not fused:
            continue
        lat = lambda e, svc: (e or {}).get("service_latency_p50_ms", {}).get(svc)
        f6.append((n, (full or {}).get("marker_rate_hz"), (hybrid or {}).get("all_3d_rate_hz"),
                   (fused or {}).get("marker_rate_hz"), (fused or {}).get("all_3d_rate_hz"),
                   lat(fused, "nirtrack-depth") or lat(hybrid, "nirtrack-depth") or lat(full, "nirtrack-depth"),
                   lat(fused, "nirtrack-track")))
    if f6:
        md.append("\n## Update rate against the number of markers (paper Fig. 6)\n")
        md.append("Static fixture with 1–10 markers, 15 s per run. *full 3D*: `track.mode: full_3d`, every "
                  "coordinate from the depth frame (the paper's full 3D, which fell to 1.9 Hz with 4 markers); "
                  "*hybrid*: `track.mode: hybrid`, the paper's eq. 4 (x and y from each NIR frame, z from the "
                  "latest depth frame; the paper's hybrid reached 19.6 Hz with 4 markers), frames with 3D for "
                  "every marker; *ours*: `fused` (the default: 3D at every NIR frame, late depth fused at its "
                  "exposure time). Depth: targeted `nirtrack-depth` on the CPU (one frame's p50 processing time "
                  "from its status).\n")
        md.append("| markers | full 3D [Hz] | hybrid: frames with 3D for every marker [Hz] | ours: marker frames [Hz] "
                  "| ours: frames with 3D for every marker [Hz] | depth per raw frame p50 [ms] "
                  "| tracker per NIR frame p50 [ms] |")
        md.append("|---|---|---|---|---|---|---|")
        hz = lambda x: "%.2f" % x if x is not None else "—"
        for n, a, h, b, c, dl, tl in f6:
            md.append("| %d | %s | %s | %s | %s | %s | %s |" % (n, hz(a), hz(h), hz(b), hz(c),
                                                                "%.1f" % dl if dl else "—",
                                                                "%.2f" % tl if tl else "—"))
        write_csv(res / "fig6.csv", ["markers", "full_3d_hz", "hybrid_all_3d_hz", "fused_marker_hz",
                                     "fused_all_3d_hz", "depth_p50_ms", "track_p50_ms"], f6)
        series = {"full 3D": [(n, a) for n, a, *_ in f6 if a is not None],
                  "hybrid, every marker in 3D": [(n, h) for n, _, h, *_ in f6 if h is not None],
                  "ours (fused), every marker in 3D": [(n, c) for n, _, _, _, c, *_ in f6 if c is not None],
                  "paper: full 3D (4 markers)": [(4, 1.9)], "paper: hybrid (4 markers)": [(4, 19.6)]}
        line_plot(res / "rate", "3D update rate against the number of markers", "markers",
                  "update rate [Hz]", series, [1, 2, 4, 6, 8, 10], ymin=0)
        md.append("\n![update rate against markers](rate.svg)\n")

    # Fig. 7: intensity over days.
    f7 = []
    for d in range(0, 8):
        e = ev.get("age-%dd" % d)
        if not e or not e.get("marker_summary"):
            continue
        ms = e["marker_summary"]
        mean = sum(m["mean_intensity_mean"] for m in ms) / len(ms)
        peak = sum(m["peak_intensity_mean"] for m in ms) / len(ms)
        tracked = sum(m["tracking_fraction"] for m in ms) / len(ms)
        t = system(e, "NIR-3D tool, at arrival")
        f7.append((d, mean, peak, tracked, t["norm"]["rmse_mm"] if t else None))
    if f7:
        md.append("\n## Marker intensity over days (paper Fig. 7)\n")
        md.append("Static fixture, the bench's markers aged 0–7 days (the dye fades as the paper measured: "
                  "−26 % in 7 days); 12 s per run. *mean*: the tracker's `mean_intensity` of a tracked blob "
                  "(the paper's average intensity, 0–255), averaged over markers and frames; the paper: "
                  "about 162 falling to 120, threshold 100 (`blob.gray_min`).\n")
        md.append("| day | mean intensity | peak intensity | tracked [% of frames] | tool RMSE [mm] |")
        md.append("|---|---|---|---|---|")
        for d, mean, peak, tracked, err in f7:
            md.append("| %d | %.1f | %.1f | %.1f | %s |" % (d, mean, peak, 100 * tracked, "%.2f" % err if err else "—"))
        if len(f7) >= 2 and f7[0][0] == 0:
            md.append("\nDay %d against day 0: mean intensity %+.0f %%." % (f7[-1][0], 100 * (f7[-1][1] / f7[0][1] - 1)))
        write_csv(res / "fig7.csv", ["day", "mean_intensity", "peak_intensity", "tracked_fraction", "tool_rmse_mm"], f7)
        series = {"mean intensity (ours)": [(d, m) for d, m, *_ in f7],
                  "peak intensity (ours)": [(d, p) for d, _, p, *_ in f7],
                  "paper: mean, day 0 and 7": [(0, 162.0), (7, 120.0)],
                  "threshold (blob.gray_min)": [(0, 100.0), (7, 100.0)]}
        line_plot(res / "intensity", "Marker intensity over days", "day", "intensity [0-255]", series,
                  list(range(8)), ymin=0)
        md.append("\n![intensity over days](intensity.svg)\n")

    # Targets
    md.append("## Targets (issue 9)\n")
    def rmse(key, name="NIR-3D tool, at arrival", axis="norm"):
        t = system(ev.get(key, {}), name)
        return t[axis]["rmse_mm"] if t else None
    norm = rmse
    checks = []
    s, s10, s1, b, ti = norm("static"), norm("10mm"), norm("1mm"), norm("blood"), norm("tissue")
    # The reference's floor (what a measurement without error scores): static, 10 mm/s at arrival / exposure.
    fs = floor_of(system(ev.get("static", {}), "NIR-3D tool, at arrival"))
    f10 = floor_of(system(ev.get("10mm", {}), "NIR-3D tool, at arrival"))
    f10x = floor_of(system(ev.get("10mm", {}), "NIR-3D tool, at exposure"))
    if s and s10:
        checks.append(("error at 10 mm/s ≤ 1.2 × static (paper: 8.4×)", "%.2f / %.2f = %.2f×" % (s10, s, s10 / s), s10 <= 1.2 * s))
        if fs and f10 and f10x:
            checks.append(("… what a measurement without any error would score (the reference's floor)",
                           "%.3f / %.3f = %.2f× at arrival, %.3f / %.3f = %.2f× at exposure" %
                           (f10, fs, f10 / fs, f10x, fs, f10x / fs), None))
    sp, s10p, s1p = norm("static-pred"), norm("10mm-pred"), norm("1mm-pred")
    f10p = floor_of(system(ev.get("10mm-pred", {}), "NIR-3D tool, at arrival"))
    if sp and s10p:
        checks.append(("… predicted to the publish time (`track.predict_to_publish`)",
                       "%.3f / %.3f = %.2f×%s" % (s10p, sp, s10p / sp,
                                                 " (floor %.2f×)" % (f10p / sp) if f10p else ""), s10p <= 1.2 * sp))
    if s:
        checks.append(("static error < the paper's 1.42 mm", "%.2f mm" % s, s < 1.42))
    for k, v, u, how in (("blood", b, s1, ""), ("tissue", ti, s1, ""),
                         ("blood", norm("blood-pred"), s1p, ", predicted"), ("tissue", norm("tissue-pred"), s1p, ", predicted")):
        if v and u:
            checks.append(("%s within 10 %% of unoccluded (1 mm/s%s; lower is not a miss)" % (k, how),
                           "%.3f vs %.3f mm (%+.0f %%)" % (v, u, 100 * (v / u - 1)), v / u - 1 <= 0.10))
    if norm("100mm"):
        checks.append(("100 mm/s reported", "%.2f mm" % norm("100mm"), True))
    md.append("| target | measured | met |")
    md.append("|---|---|---|")
    for name, val, ok in checks:
        md.append("| %s | %s | %s |" % (name, val, "—" if ok is None else "yes" if ok else "**no**"))
    # Where we are worse, stated plainly.
    md.append("\n## Where we are worse\n")
    worse = []
    for key in list(T1_NAMES) + ["20mm", "50mm", "100mm", "cardiac"]:
        e = ev.get(key)
        if not e:
            continue
        t, o = system(e, "NIR-3D tool, at arrival"), system(e, "optical tracker")
        if t and o and t["norm"]["rmse_mm"] > o["norm"]["rmse_mm"]:
            worse.append("- %s: %.2f mm against the optical tracker's %.2f mm." % (key, t["norm"]["rmse_mm"], o["norm"]["rmse_mm"]))
        if t and key in PAPER_T1 and t["norm"]["rmse_mm"] > PAPER_T1[key][1][0]:
            worse.append("- %s: %.2f mm against the paper's %.2f mm." % (key, t["norm"]["rmse_mm"], PAPER_T1[key][1][0]))
    for key in T2_NAMES:
        e = ev.get(key)
        t = system(e or {}, "NIR-3D tool, at arrival")
        p = PAPER_T2[key][0]
        if t and p and t["norm"]["rmse_mm"] > p[0][0]:
            worse.append("- %s: %.2f mm against the paper's %.2f mm." % (key, t["norm"]["rmse_mm"], p[0][0]))
        if t and not p and t["norm"]["rmse_mm"] > 2.0:
            worse.append("- %s: %.2f mm." % (key, t["norm"]["rmse_mm"]))
    md.extend(worse or ["- nowhere in these runs."])
    # The run-dependent figures of the explanations come from these runs.
    lat = [ev[k]["latency_ms"]["mean"] for k in ("static", "10mm", "50mm", "100mm")
           if k in ev and ev[k].get("latency_ms")]
    lat_ms = sum(lat) / len(lat) if lat else None
    exp10, exps = rmse("10mm", "NIR-3D tool, at exposure"), rmse("static", "NIR-3D tool, at exposure")
    lag_text = ("~%.0f ms from exposure to arrival (the NIR exposure ends, GigE transfer, tracking): %.2f mm at "
                "10 mm/s, %.1f and %.1f mm at 50 and 100 mm/s" % (lat_ms, 0.01 * lat_ms, 0.05 * lat_ms, 0.1 * lat_ms)
                if lat_ms else "the time from exposure to arrival")
    exp_text = (" At exposure 10 mm/s is %.2f mm, %.1f× static (the speed table's second column)." % (exp10, exp10 / exps)
                if exp10 and exps else "")
    ti_n, un_n = rmse("tissue", "NIR-3D tool, at arrival"), rmse("1mm", "NIR-3D tool, at arrival")
    ti_z, un_z = rmse("tissue", "NIR-3D tool, at arrival", "z"), rmse("1mm", "NIR-3D tool, at arrival", "z")
    tissue_pct = "%+.0f %%" % (100 * (ti_n / un_n - 1)) if ti_n and un_n else "n/a (tissue or 1mm not run)"
    tissue_z = "%.3f mm against %.3f mm unoccluded" % (ti_z, un_z) if ti_z and un_z else "not run"
    bl_n, bl_z = rmse("blood", "NIR-3D tool, at arrival"), rmse("blood", "NIR-3D tool, at arrival", "z")
    blood_pct = "%+.0f %%" % (100 * (bl_n / un_n - 1)) if bl_n and un_n else "n/a"
    blood_z = "%.3f against %.3f mm" % (bl_z, un_z) if bl_z and un_z else "n/a"
    pn = rmse("patch")
    pz = rmse("patch", "NIR-3D tool, at arrival", "z")
    patch_floor = (ev.get("patch") or {}).get("truth_floor")
    patch_truth = (ev.get("patch") or {}).get("truth_markers") or {}
    patch_text = ("%.2f mm (Z %.2f) is mostly the patch's own deformation: a perfect measurement of its markers "
                  "scores %.2f (Z %.2f) against the robot (Table II)" %
                  (pn, pz, patch_floor["norm_mm"], patch_floor["z_mm"])
                  if pn and pz and patch_floor else "%.2f mm" % pn if pn else "error")
    if patch_truth.get("rms_3d_mm") is not None:
        patch_text += ". Against their true positions they err by %.2f mm RMS" % patch_truth["rms_3d_mm"]
    else:
        patch_text += ". What else they err by is"
    pred_text = ""
    if sp and s10p:
        pred_text = (" Predicted to the publish time (`track.predict_to_publish: true`, the *predicted* column) the "
                     "lag goes: 10 mm/s %.3f mm at arrival against %.3f static, %.2f× (1 mm/s %s%s); what is left is "
                     "the prediction where the path turns, where no causal predictor can know the turn before it "
                     "sees it, and the pose z's noise, which passes into the predicted z through its velocity (more "
                     "under tissue, whose ratio to unoccluded grows as the lag goes from both). These tables' other columns measure the default, which publishes the estimate at "
                     "the exposure stamp (it keeps every position a measurement; `nirtrack-calibrate`'s robot "
                     "workflow needs that)." % (s10p, sp, s10p / sp, "%.3f" % s1p if s1p else "not run",
                                                 "; blood %+.0f %%, tissue %+.0f %% of it" % (
                                                     100 * (norm("blood-pred") / s1p - 1), 100 * (norm("tissue-pred") / s1p - 1))
                                                 if s1p and norm("blood-pred") and norm("tissue-pred") else ""))
    ce = rmse("cardiac", "NIR-3D tool, at exposure")
    cardiac_exp = "%.2f mm at exposure" % ce if ce else "not run here"
    floor_text = ""
    if fs and f10 and f10x:
        own = math.sqrt(max(0.0, (1.2 * fs) ** 2 - f10 ** 2))
        floor_text = (
            "- **The static error is the robot's.** The bench's robot reports its pose with 0.05 mm of white "
            "noise (the KUKA LWR 4+'s repeatability, `sim.robot_noise_mm`), and the protocol compares with its "
            "closest sample: a measurement without any error scores %.3f mm static (the speed table's *floor*), "
            "which is our static error. At 10 mm/s at arrival the floor is %.3f mm, %.2f× static (the closest "
            "robot sample is up to 5 ms away; how far depends on the latency's spread, 1.11–1.33× in the runs "
            "of 2026-12-15 and 2026-12-22), so the 1.2× target leaves a moving measurement %s of its own, lag included. At "
            "exposure a perfect measurement misses it: the robot's samples (100 Hz, at 0, 10, 20 … ms) fall "
            "5 ms from every exposure middle (25, 75 … ms), 0.05 mm at 10 mm/s, and the floor there is "
            "%.3f mm, %.2f× static.\n" % (fs, f10, f10 / fs, "%.3f mm" % own if own >= 0.0005 else "nothing",
                                          f10x, f10x / fs))
    md.append("\nWhy, where known:\n\n" + floor_text +
              "- **Lag is most of what is left at speed.** " + lag_text + "." +
              exp_text + pred_text + " No causal estimator can meet the 1.2× target at "
              "arrival with this camera: the exposure's second half (25 ms at the paper's 50 ms) and the frame's "
              "readout and transfer (~16 ms on the bench, ~18 ms for a real 2 MB frame on 1 GbE) put ≥ 40 ms "
              "between a position and its arrival, and where the paper's path turns (12 times a lap: 8 "
              "reversals at the box's corners, 4 changes of diagonal at its centre) even a predictor that knew "
              "the velocity exactly until each turn and saw the turn at once errs by 0.038 mm RMS at 42 ms "
              "(computed on the path at 10 mm/s; one that takes the velocity from the last two of perfect 20 Hz "
              "positions, 0.057 mm): with the floor, ≥ 1.3× static. 1.2× needs ≤ 31 ms and nothing else wrong; "
              "with a 20 ms exposure (26 ms) we measured 1.47× ([performance.md](../performance.md)).\n"
              "- **The tool's z comes from its pose in every NIR frame** (decision 24): the fixture's layout "
              "seen by the NIR camera gives its distance to ~0.05 mm at 20 Hz. Since 2026-12-15 that z is used as "
              "the NIR calibration and the layout give it (`tools.pose_anchor: calibration`, decision 29); until "
              "then it was tied to the plenoptic depth by an offset averaged over 60 s, which let the depth "
              "service's bias along the path in (1 mm/s Z 0.052 → 0.041 mm on one calibration, A/B). Before the "
              "pose z, z was the plenoptic depth's (5 Hz, 0.15 s late): static 0.18, 1 mm/s 0.30, 10 mm/s 0.60 mm "
              "at arrival, and 0.29 mm at 10 mm/s even with the bench's perfect oracle depth.\n"
              "- **Markers not on a tool** (the tissue patch, Table II) get z from the plenoptic depth alone "
              "(5 Hz), through a 3D filter whose acceleration noise along z is low (`fusion.free_accel_z_mm_s2`, "
              "10 mm/s²; across it stays 100). Their %s: `nirtrack-depth`'s error (0.42 mm RMSE over "
              "the whole depth range, `depth_bench --poses 48 --by-depth`; ~0.2 mm from frame to frame on the "
              "patch, correlated between its markers) and, where a marker nears the edge of the plenoptic "
              "camera's view and its ring of depth is cut, its z held.\n" % patch_text +
              ("- **Tissue over the tool** blurs the NIR centres by ~5 px of scatter, and the pose's z, which is "
              "the layout's size in the image (93 px for 8 mm at 250 mm: a centre bias of 0.02 px is 0.05 mm), "
              "takes their errors. Since 2026-12-14 the centroid window takes the blurred tails and each marker's "
              "pose z goes through a two-model IMM (decision 26); since 2026-12-15 the background under a blob is "
              "the plane of a circular ring about its centre, and, where the camera saw the static background "
              "under the marker before it came, a per-pixel model of that background (`blob.background_model`, "
              "decision 30). The tissue texture under a marker, which no plane through a ring can know, was the "
              "largest term of the pose's z in all three conditions (`tracking_bench --tool-only`, the tool's z "
              "RMS in process at 1 mm/s over 60 s: unoccluded 0.024 → 0.014, blood 0.035 → 0.018, tissue 0.050 → "
              "0.030 mm; since 2026-12-22 the IMM's smooth model is 0.5 mm/s², not 2: 0.013, 0.016, 0.027 mm, "
              "[tracking.md](../tracking.md#smoothing-the-pose-z-toolspose_smooth-on-by-default)). The tissue run is %s of unoccluded in this run, blood %s; what is left is Z (tissue "
              "%s; blood %s): under tissue the dimmer, blurred markers' centres carry more pixel noise (0.028 px "
              "against 0.013 px unoccluded, `tracking_bench`), and in a run's first ~5 s, before a marker has "
              "moved off the place it started on, the model has not seen under it and the plane stands in. As "
              "unoccluded gets better these ratios grow: the robot's 0.05 mm floor is in all three.\n"
              % (tissue_pct, blood_pct, tissue_z, blood_z)) +
              ("- **Cardiac motion**: 10 mm peak to peak along the camera axis with harmonics up to 3.75 Hz and "
              "peaks near 100 mm/s: at arrival it is the lag again (%s).\n" % cardiac_exp) +
              "- **The optical tracker** is the bench's model of a Polaris (0.35 mm noise, no lag modelled): "
              "NIR-3D beats it at arrival up to 5 mm/s and at exposure up to 50 mm/s; it cannot see markers "
              "under blood or tissue at all.\n"
              "- **Run-to-run spread**: the bench's noise is seeded, so at exposure a condition repeats to about "
              "±0.001 mm from run to run of the same code on the same calibration (tissue 0.0595 mm in two runs "
              "on 2026-12-22); at "
              "arrival the run's latency adds its own share (1 mm/s 0.065–0.070 mm at 39–41 ms mean on that "
              "day), which is as large as the 10 % margins of the occlusion targets. The bench models no "
              "plenoptic occlusion: blood and tissue change the NIR image only.\n"
              "- Runs of 45 s at 1 mm/s cover one straight piece of the path, aligned across it only "
              "([evaluation.md](../evaluation.md)).\n"
              "- Fixed on the way (2026-12-14): under tissue and at ≥ 50 mm/s the 3D track used to run away "
              "(21.9, 160, 27 and 68 mm): a marker whose depth was missing for a few seconds drifted along its "
              "ray and the depth search followed the wrong z; z is now held and the search widens along the ray "
              "([tracking.md](../tracking.md#fusion-fusion3dh)), and sharp reversals at speed no longer lose "
              "markers.\n")
    md.append("\nPer-run plots (the registered error over time, the spans without the tool shaded, and the "
              "trajectory against where the robot put it): `plots/<condition>.png` and `.svg`; "
              "per-run tables, JSON and recordings: `build/experiments/<condition>/`.\n")
    (res / "README.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))
    if unreadable:
        print("results_tables: %d file(s) could not be read (above); what they hold is left out" % len(unreadable),
              file=sys.stderr)
        return 1
    return 0


def _pyplot():
    """matplotlib's pyplot on the Agg backend (Debian's python3-matplotlib)."""
    try:
        import matplotlib
    except ImportError:
        sys.exit("results_tables: the plots need matplotlib (Debian: python3-matplotlib, deploy/install-deps.sh); "
                 "run this with /usr/bin/python3")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(fig, stem):
    """Writes stem.svg and stem.png."""
    for ext in ("svg", "png"):
        fig.savefig("%s.%s" % (stem, ext), dpi=110)


def line_plot(stem, title, xlabel, ylabel, series, xs, ymin=0.0):
    """A line plot with markers: series = {label: [(x, y), ...]} over the ticks xs; stem.svg and stem.png."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 4.6), constrained_layout=True)
    for label, pts in series.items():
        if not pts:
            continue
        pts = sorted(pts)
        ax.plot([x for x, _ in pts], [y for _, y in pts], marker="o", linewidth=1.6, label=label)
    ax.set_xticks(xs)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_ylim(bottom=ymin)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    _save(fig, stem)
    plt.close(fig)


SPEED_LABELS = {"ours": "NIR-3D (ours, at arrival)", "ours_exposure": "NIR-3D (ours, at exposure)",
                "ours_predicted": "NIR-3D (ours, predicted to publish, at arrival)",
                "optical": "optical tracker (bench)", "paper": "NIR-3D (paper)", "paper_polaris": "Polaris (paper)",
                "floor_arrival": "reference floor, at arrival", "floor_exposure": "reference floor, at exposure"}


def speed_plot(stem, pts):
    """The tool's error against speed (log-log: 1 to 100 mm/s), with the reference's floor; stem.svg, stem.png."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 4.8), constrained_layout=True)
    for key, series in pts.items():
        series = sorted((s, v) for s, v in series if s and v and s > 0 and v > 0)
        if not series:
            continue
        floor = key.startswith("floor")
        ax.plot([s for s, _ in series], [v for _, v in series], label=SPEED_LABELS[key],
                linestyle=(":" if key.endswith("exposure") else "--") if floor else "-", marker=None if floor else "o",
                color="black" if floor else None, alpha=0.6 if floor else 1.0, linewidth=1.2 if floor else 1.6)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xticks([1, 5, 10, 20, 50, 100])
    ax.get_xaxis().set_major_formatter(plt.matplotlib.ticker.ScalarFormatter())
    ax.set_xlabel("speed [mm/s]")
    ax.set_ylabel("tool RMSE to the robot point closest in time [mm]")
    ax.set_title("Tool error against speed (the paper's protocol; static not shown on a log axis)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    _save(fig, stem)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
