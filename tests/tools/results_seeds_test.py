#!/usr/bin/env python3
"""tools/results_seeds.py on synthetic runs with known numbers: each cell is the mean, the
standard deviation and the range across the seeds that exist, the presets side by side; a change
between presets within the seeds' spread is marked, one beyond it is not; a seed without a
condition counts only where it has it; no runs is a clear error.

usage: results_seeds_test.py   (exit 0: passed; prints what failed)
"""
import json
import pathlib
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "tools" / "results_seeds.py"
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)


def write_run(root, preset, seed, figures):
    d = root / preset / ("seed-%d" % seed)
    d.mkdir(parents=True)
    (d / "meta.json").write_text(json.dumps({"preset": preset, "seed": seed, "seconds": 15, "calibration": "truth",
                                             "depth": "service", "date": "2026-12-24"}))
    for condition, (arrival, rate) in figures.items():
        (d / condition).mkdir()
        systems = [{"system": "NIR-3D tool, at arrival", "norm": {"rmse_mm": arrival}},
                   {"system": "NIR-3D tool, at exposure", "norm": {"rmse_mm": arrival / 2}}]
        (d / condition / "eval.json").write_text(json.dumps({"systems": systems, "marker_rate_hz": rate}))


with tempfile.TemporaryDirectory() as tmp:
    tmp = pathlib.Path(tmp)
    runs, out = tmp / "runs", tmp / "out"
    # realistic: 1mm 1.0, 2.0, 3.0 (mean 2, sd 1); ideal: 0.1, 0.1, 0.1. 10mm: 0.3, 0.9 / 0.4: +0.2, within the spread.
    write_run(runs, "realistic", 1, {"1mm": (1.0, 19.0), "10mm": (0.3, 13.0)})
    write_run(runs, "realistic", 2, {"1mm": (2.0, 19.5), "10mm": (0.9, 14.0)})
    write_run(runs, "realistic", 3, {"1mm": (3.0, 20.0)})  # no 10mm on this seed
    write_run(runs, "ideal", 1, {"1mm": (0.1, 20.0), "10mm": (0.4, 20.0)})
    write_run(runs, "ideal", 2, {"1mm": (0.1, 20.0), "10mm": (0.4, 20.0)})
    write_run(runs, "ideal", 3, {"1mm": (0.1, 20.0), "10mm": (0.4, 20.0)})
    r = subprocess.run([sys.executable, str(SCRIPT), str(runs), str(out)], capture_output=True, text=True)
    check(r.returncode == 0, "exit %d: %s" % (r.returncode, r.stderr))
    md = (out / "seeds.md").read_text() if (out / "seeds.md").exists() else ""
    arrival = md.split("## NIR-3D tool RMSE at arrival")[1].split("##")[0] if "at arrival" in md else ""
    check("| condition | realistic | ideal | change |" in arrival, "presets side by side, realistic first")
    check("| 1mm | 2.00 ± 1.00 (1.00–3.00, 3) | 0.10 ± 0.00 (0.10–0.10, 3) | +1.90 |" in arrival,
          "1mm row: %s" % [l for l in arrival.splitlines() if l.startswith("| 1mm")])
    check("| 10mm | 0.60 ± 0.42 (0.30–0.90, 2) | 0.40 ± 0.00 (0.40–0.40, 3) | +0.20 (within the spread) |" in arrival,
          "10mm row (2 seeds, within the spread): %s" % [l for l in arrival.splitlines() if l.startswith("| 10mm")])
    exposure = md.split("## NIR-3D tool RMSE at exposure")[1].split("##")[0] if "at exposure" in md else ""
    check("| 1mm | 1.00 ± 0.50 (0.50–1.50, 3)" in exposure, "the exposure figures are their own")
    check("| 1mm | 19.5 ± 0.5 (19.0–20.0, 3)" in md, "the marker rate in Hz with one decimal")
    check("seeds realistic 1,2,3; ideal 1,2,3" in md and "calibration: truth" in md, "the header says what ran")
    rows = (out / "seeds.csv").read_text().splitlines()
    check(rows[0] == "figure,unit,condition,preset,mean,sd,min,max,seeds", "CSV header: %s" % rows[0])
    check(len(rows) == 1 + 3 * 2 * 2, "CSV rows: %d" % len(rows))
    # The registered error and the targets: static-pred at arrival 0.20, 0.22, 0.24 (met on every seed),
    # 10mm-pred 0.30, 0.40, 0.50 against 0.35 (not on every seed), and a bias figure of its own.
    reg = tmp / "reg"
    for seed, (s, t) in enumerate(((0.20, 0.30), (0.22, 0.40), (0.24, 0.50)), start=1):
        d = reg / "realistic" / ("seed-%d" % seed)
        d.mkdir(parents=True)
        (d / "meta.json").write_text(json.dumps({"preset": "realistic", "seed": seed, "seconds": 20,
                                                 "calibration": "service", "depth": "service", "date": "2026-12-25"}))
        for c, v in (("static-pred", s), ("10mm-pred", t)):
            (d / c).mkdir()
            tool = {w: {"rmse_mm": v, "bias_norm_mm": v / 2} for w in ("at_exposure", "at_arrival")}
            (d / c / "eval.json").write_text(json.dumps({"systems": [], "registered": {"tool": tool}}))
    r = subprocess.run([sys.executable, str(SCRIPT), str(reg), str(out)], capture_output=True, text=True)
    check(r.returncode == 0, "registered: exit %d: %s" % (r.returncode, r.stderr))
    md = (out / "seeds.md").read_text()
    check("| registered error at arrival, predicted (`static-pred`) ≤ 0.25 mm | 0.220 ± 0.020 (0.200–0.240, 3) mm | yes |"
          in md, "static-pred target: %s" % [l for l in md.splitlines() if "static-pred`) ≤" in l])
    check("| registered error at arrival, predicted (`10mm-pred`) ≤ 0.35 mm | 0.400 ± 0.100 (0.300–0.500, 3) mm | "
          "not on every seed |" in md, "10mm-pred target: %s" % [l for l in md.splitlines() if "10mm-pred`) ≤" in l])
    bias = md.split("the bias's length")[1].split("##")[0] if "the bias's length" in md else ""
    check("| static-pred | 0.110 ± 0.010 (0.100–0.120, 3) |" in bias, "the bias table: %s" % bias.splitlines()[:6])
    check("## marker rate" not in md, "a figure no run has is left out")
    # A seed that failed (meta.json "failed") is named in the header and left out of the figures.
    d = reg / "realistic" / "seed-4"
    d.mkdir(parents=True)
    (d / "meta.json").write_text(json.dumps({"preset": "realistic", "seed": 4, "seconds": 20, "calibration": "service",
                                             "depth": "service", "date": "2026-12-25",
                                             "failed": "calibrate-bench: the robot workflow failed"}))
    (d / "static-pred").mkdir()
    (d / "static-pred" / "eval.json").write_text(json.dumps({"systems": [], "registered": {"tool": {
        w: {"rmse_mm": 9.0} for w in ("at_exposure", "at_arrival")}}}))
    r = subprocess.run([sys.executable, str(SCRIPT), str(reg), str(out)], capture_output=True, text=True)
    md = (out / "seeds.md").read_text()
    check("**realistic seed 4 failed** and is left out of every figure: calibrate-bench: the robot workflow failed"
          in md, "the failed seed is named")
    check("0.220 ± 0.020 (0.200–0.240, 3) mm | yes |" in md, "the failed seed's 9 mm is not counted")
    # No runs: a clear error, not an empty page.
    empty = tmp / "empty"
    empty.mkdir()
    r = subprocess.run([sys.executable, str(SCRIPT), str(empty), str(out)], capture_output=True, text=True)
    check(r.returncode != 0 and "no runs under" in r.stderr, "no runs: exit %d, %s" % (r.returncode, r.stderr))

for f in failures:
    print("FAIL:", f)
print("results_seeds_test: %s" % ("PASS" if not failures else "%d failed" % len(failures)))
sys.exit(1 if failures else 0)
