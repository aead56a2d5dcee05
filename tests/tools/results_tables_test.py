#!/usr/bin/env python3
"""tools/results_tables.py on synthetic evaluations with known numbers:
the tables carry what the eval.json files say, the registered error has its
table, the targets are judged right on both sides of each threshold, Fig. 6
has its three modes,
and conditions that were not run leave their rows out instead of failing.

usage: results_tables_test.py   (exit 0: passed; prints what failed)
"""
import csv
import json
import pathlib
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "tools" / "results_tables.py"
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)


def axis(rmse):
    return {"rmse_mm": rmse, "ci95_mm": 0.9 * rmse, "mean_mm": 0.8 * rmse, "std_mm": 0.3 * rmse, "max_mm": 2 * rmse}


def system(name, norm, floor=0.05):
    c = norm / 3 ** 0.5
    return {"system": name, "samples": 1000,
            "reference_floor": {"floor_mm": floor, "noise_mm": floor, "sampling_mm": 0.0},
            "norm": axis(norm), "x": axis(c), "y": axis(c), "z": axis(c), "spatial": axis(0.1 * norm),
            "alignment": {"method": "rough + ICP", "rough_rms_mm": norm, "icp_rms_mm": norm, "icp_converged": True}}


def evaluation(label, arrival, exposure=None, optical=0.35, rate=20.0, all_3d=20.0, markers=4):
    exposure = arrival if exposure is None else exposure
    return {"label": label, "recording": "/nowhere/%s/run.mcap" % label, "duration_s": 60.0,
            "marker_frames": 1200, "tool_frames": 1200, "tool_ids": list(range(markers)), "frame": "base",
            "latency_ms": {"mean": 40.0, "p95": 45.0}, "depth_sources": {"DEPTH_HYBRID": 4800},
            "optical": {"frames": 3600, "visible": 3600}, "marker_rate_hz": rate, "all_3d_rate_hz": all_3d,
            "marker_summary": [{"id": i, "frames": 1200, "tracking_fraction": 1.0, "with_3d_fraction": 1.0,
                                "peak_intensity_mean": 250.0, "mean_intensity_mean": 200.0} for i in range(markers)],
            "service_latency_p50_ms": {"nirtrack-depth": 25.0, "nirtrack-track": 0.4},
            "systems": [system("NIR-3D tool, at arrival", arrival), system("NIR-3D tool, at exposure", exposure),
                        system("optical tracker", optical)],
            "markers": [system("marker %d" % i, arrival * 1.1) for i in range(markers)],
            "single_marker_mean_mm": arrival * 1.1}


def with_registered(e, at_stamp, at_arrival=None):
    """The evaluation with the tool's registered error (nirtrack-eval --tools)."""
    at_arrival = at_stamp if at_arrival is None else at_arrival
    stats = lambda v: {"samples": 1000, "rmse_mm": v, "bias_mm": [0, 0, v * 0.8], "bias_norm_mm": v * 0.8,
                       "spread_mm": [0, 0, v * 0.6], "spread_norm_mm": v * 0.6, "p95_mm": v * 1.5, "max_mm": v * 2,
                       "gross": 10, "gross_fraction": 0.01}
    e["registered"] = {"tool": {"system": "NIR-3D tool", "at_exposure": stats(at_stamp), "at_arrival": stats(at_arrival)}}
    for m in e["marker_summary"]:
        m["available_fraction"] = 0.9
    return e


def run(conditions):
    with tempfile.TemporaryDirectory() as tmp:
        exp, res = pathlib.Path(tmp) / "experiments", pathlib.Path(tmp) / "results"
        for name, e in conditions.items():
            (exp / name).mkdir(parents=True)
            (exp / name / "eval.json").write_text(json.dumps(e))
        p = subprocess.run([sys.executable, str(SCRIPT), str(exp), str(res), "--depth", "service",
                            "--calibration", "truth"], capture_output=True, text=True)
        out = {"rc": p.returncode, "stderr": p.stderr}
        if p.returncode == 0:
            out["md"] = (res / "README.md").read_text()
            out["files"] = sorted(f.name for f in res.iterdir())
            for name in ("table1.csv", "fig6.csv"):
                if (res / name).is_file():
                    with open(res / name) as f:
                        out[name] = list(csv.DictReader(f))
        return out


def target_row(md, start):
    for line in md.splitlines():
        if line.startswith("| " + start):
            return line
    return None


# 1. Every Table I condition, 10 mm/s 1.4x the floor at exposure (a miss), static at the floor (met), the
#    predicted runs' registered error: static 0.20 (met), 10 mm/s 0.50 (a miss), blood +8 % (met), tissue +25 %
#    (a miss); Fig. 6 with all three modes.
conds = {"static": evaluation("static", 0.050), "1mm": evaluation("1mm", 0.065), "5mm": evaluation("5mm", 0.19),
         "10mm": evaluation("10mm", 0.40, exposure=0.07), "blood": evaluation("blood", 0.065 * 1.08),
         "tissue": evaluation("tissue", 0.065 * 1.15), "100mm": evaluation("100mm", 4.2),
         "static-pred": with_registered(evaluation("static-pred", 0.05), 0.18, 0.20),
         "10mm-pred": with_registered(evaluation("10mm-pred", 0.07), 0.30, 0.50),
         "1mm-pred": with_registered(evaluation("1mm-pred", 0.06), 0.10),
         "blood-pred": with_registered(evaluation("blood-pred", 0.06), 0.108),
         "tissue-pred": with_registered(evaluation("tissue-pred", 0.06), 0.125)}
for n in (1, 4):
    conds["rate-%d-full_3d" % n] = evaluation("rate-%d-full_3d" % n, 0.1, rate=5.0, all_3d=5.0, markers=n)
    conds["rate-%d-hybrid" % n] = evaluation("rate-%d-hybrid" % n, 0.1, rate=20.0, all_3d=19.5, markers=n)
    conds["rate-%d-fused" % n] = evaluation("rate-%d-fused" % n, 0.1, rate=20.0, all_3d=19.9, markers=n)
r = run(conds)
check(r["rc"] == 0, "full set: results_tables failed: %s" % r["stderr"][-2000:])
if r["rc"] == 0:
    md = r["md"]
    row = target_row(md, "registered error at arrival, predicted (`static-pred`)")
    check(row is not None and "0.200" in row and row.endswith("| yes |"), "static-pred 0.20 is met: %s" % row)
    row = target_row(md, "registered error at arrival, predicted (`10mm-pred`)")
    check(row is not None and "0.500" in row and row.endswith("| **no** |"), "10mm-pred 0.50 is a miss: %s" % row)
    row = target_row(md, "blood within 20 %")
    check(row is not None and "8 ±" in row and row.endswith("| yes |"), "blood +8 %% is met: %s" % row)
    row = target_row(md, "tissue within 20 %")
    check(row is not None and "25 ±" in row and row.endswith("| **no** |"), "tissue +25 %% is a miss: %s" % row)
    row = target_row(md, "at exposure, `10mm` within 10 %")
    check(row is not None and "1.40" in row and row.endswith("| **no** |"), "10 mm/s 1.4x the floor is a miss: %s" % row)
    row = target_row(md, "at exposure, `static` within 10 %")
    check(row is not None and "1.00" in row and row.endswith("| yes |"), "static at the floor is met: %s" % row)
    row = target_row(md, "the paper's protocol, `static` at arrival")
    check(row is not None and row.endswith("| yes |"), "static 0.05 mm against 0.142 is met: %s" % row)
    row = target_row(md, "static-pred | 0.180 |")
    check(row is not None and "| 0.200 | 90.0 | 45.0 |" in row, "the registered table's static-pred row: %s" % row)
    t1 = {row["condition"]: row for row in r.get("table1.csv", [])}
    check(set(t1) >= {"static", "1mm", "5mm", "10mm", "blood", "tissue"}, "table1.csv rows: %s" % sorted(t1))
    check(abs(float(t1.get("tissue", {}).get("norm_rmse", "nan")) - 0.065 * 1.15) < 1e-9,
          "table1.csv carries tissue's RMSE: %s" % t1.get("tissue"))
    f6 = {int(row["markers"]): row for row in r.get("fig6.csv", [])}
    check(sorted(f6) == [1, 4], "fig6.csv rows: %s" % sorted(f6))
    if 4 in f6:
        check(float(f6[4]["full_3d_hz"]) == 5.0 and float(f6[4]["hybrid_all_3d_hz"]) == 19.5 and
              float(f6[4]["fused_all_3d_hz"]) == 19.9, "fig6.csv 4 markers: %s" % f6[4])
    check("| 4 | 5.00 | 19.50 | 20.00 | 19.90 |" in md, "Fig. 6 table row for 4 markers")
    check("rate.svg" in r["files"] and "speed.svg" in r["files"], "plots written: %s" % r["files"])
    check("| Unoccluded | not run | | | | | | | |" in md, "Table II's rows read 'not run' without its runs")

# 2. The other side of each threshold: static-pred 0.30 a miss, 10mm-pred 0.30 met, 10 mm/s at exposure 1.08x
#    the floor met, the paper's protocol at 10 mm/s over a tenth of the paper's a miss.
conds = {"static": evaluation("static", 0.050), "1mm": evaluation("1mm", 0.065),
         "10mm": evaluation("10mm", 1.3, exposure=0.054), "blood": evaluation("blood", 0.060),
         "static-pred": with_registered(evaluation("static-pred", 0.05), 0.30),
         "10mm-pred": with_registered(evaluation("10mm-pred", 0.07), 0.30)}
r = run(conds)
check(r["rc"] == 0, "second set: results_tables failed: %s" % r["stderr"][-2000:])
if r["rc"] == 0:
    md = r["md"]
    row = target_row(md, "registered error at arrival, predicted (`static-pred`)")
    check(row is not None and row.endswith("| **no** |"), "static-pred 0.30 is a miss: %s" % row)
    row = target_row(md, "registered error at arrival, predicted (`10mm-pred`)")
    check(row is not None and row.endswith("| yes |"), "10mm-pred 0.30 is met: %s" % row)
    row = target_row(md, "at exposure, `10mm` within 10 %")
    check(row is not None and "1.08" in row and row.endswith("| yes |"), "10 mm/s 1.08x the floor is met: %s" % row)
    row = target_row(md, "the paper's protocol, `10mm` at arrival")
    check(row is not None and row.endswith("| **no** |"), "10 mm/s 1.3 mm against 1.194 is a miss: %s" % row)
    row = target_row(md, "tissue within 20 %")
    check(row is not None and "not run" in row, "tissue without its runs reads 'not run': %s" % row)
    check("## Update rate" not in md, "no Fig. 6 without its runs")

# 3. A malformed evaluation is named, not a traceback; the other conditions' tables are still written.
with tempfile.TemporaryDirectory() as tmp:
    exp, res = pathlib.Path(tmp) / "experiments", pathlib.Path(tmp) / "res"
    (exp / "1mm").mkdir(parents=True)
    (exp / "1mm" / "eval.json").write_text("{ not json")
    (exp / "static").mkdir(parents=True)
    (exp / "static" / "eval.json").write_text(json.dumps(evaluation("static", 0.05)))
    p = subprocess.run([sys.executable, str(SCRIPT), str(exp), str(res)], capture_output=True, text=True)
    check(p.returncode == 1 and "1mm/eval.json" in p.stderr and "Traceback" not in p.stderr,
          "malformed eval.json: rc %d, stderr %s" % (p.returncode, p.stderr[-500:]))
    md = (res / "README.md").read_text() if (res / "README.md").is_file() else ""
    row = target_row(md, "Static test |")
    check(row is not None and "| **0.05 (" in row, "the readable condition is still tabled: %s" % row)
    check("| 1 mm/s | not run |" in md, "the unreadable condition reads 'not run'")
    p = subprocess.run([sys.executable, str(SCRIPT), str(pathlib.Path(tmp) / "missing"), str(res)],
                       capture_output=True, text=True)
    check(p.returncode == 2 and "no such directory" in p.stderr, "a missing directory: rc %d %s" % (p.returncode, p.stderr))

if failures:
    print("results_tables_test: %d failed" % len(failures))
    for f in failures:
        print("  -", f)
    sys.exit(1)
print("results_tables_test: passed")
