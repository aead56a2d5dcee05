#!/usr/bin/env python3
"""tools/compare_truth.py's pairing on synthetic files: a marker frame pairs with the truth sample of
the nearest stamp within half the truth's period (a mapped camera clock is a few ms off the truth's
host time), the offsets are reported, and frames farther than that are left out; with no pair at
all it says so and exits 1; a track far from every true marker is counted apart; the error 3 frames after a marker reappears is reported; a summarised markers array is an error that names its line.

usage: compare_truth_test.py   (exit 0: passed; prints what failed)
"""
import json
import pathlib
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "tools" / "compare_truth.py"
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)


def truth(stamp, u):
    return {"header": {"stamp_ns": str(stamp)}, "markers": [
        {"id": 7, "u_px": u, "v_px": 100.0, "visibility": 1.0, "position_nir_mm": {"x": 0.0, "y": 0.0, "z": 250.0}}]}


def marker(stamp, u, z):
    return {"header": {"stamp_ns": str(stamp)}, "markers": [
        {"id": 0, "state": "MARKER_TRACKING", "u_px": u, "v_px": 100.0, "depth_source": "DEPTH_HYBRID",
         "position_nir_mm": {"x": 0.0, "y": 0.0, "z": z}}]}


def run(markers, truths, *args):
    with tempfile.TemporaryDirectory() as tmp:
        m, t = pathlib.Path(tmp) / "m.jsonl", pathlib.Path(tmp) / "t.jsonl"
        m.write_text("\n".join(json.dumps(x) for x in markers) + "\n")
        t.write_text("\n".join(json.dumps(x) for x in truths) + "\n")
        r = subprocess.run([sys.executable, str(SCRIPT), str(m), str(t), "--json", *args], capture_output=True, text=True)
        return r.returncode, json.loads(r.stdout) if r.stdout.strip() else {}


P = 50_000_000  # 20 Hz
truths = [truth(k * P, 10.0 + k) for k in range(10)]
# Frames 3 ms late (a mapped clock), one 30 ms late (no truth within 25 ms), z 1 mm off.
markers = [marker(k * P + 3_000_000, 10.0 + k + 0.5, 251.0) for k in range(9)] + [marker(9 * P + 30_000_000, 19.5, 251.0)]
rc, rep = run(markers, truths)
check(rc == 0, "exit %d" % rc)
check(rep.get("frames") == 9, "9 frames paired, the one 30 ms off left out: %s" % rep.get("frames"))
so = rep.get("stamp_offset_ms", {})
check(abs(so.get("mean", 0) - 3.0) < 1e-9 and abs(so.get("max_abs", 0) - 3.0) < 1e-9 and so.get("exact") == 0,
      "the offsets: %s" % so)
check(abs(rep.get("rms_2d_px", 0) - 0.5) < 1e-9, "2D against the paired truth: %s" % rep.get("rms_2d_px"))
check(abs(rep.get("rms_3d_mm", 0) - 1.0) < 1e-9, "3D against the paired truth: %s" % rep.get("rms_3d_mm"))
# Exact stamps pair exactly.
rc, rep = run([marker(k * P, 10.0 + k, 250.0) for k in range(5)], truths)
check(rep.get("frames") == 5 and rep.get("stamp_offset_ms", {}).get("exact") == 5, "exact stamps: %s" % rep)
# A tolerance given: 2 ms leaves the 3 ms frames out, and nothing pairs.
rc, rep = run(markers, truths, "--stamp-tolerance-ms", "2")
check(rc == 1 and "within 2.0 ms" in rep.get("error", ""), "no pair within 2 ms: exit %d, %s" % (rc, rep))
# A track of no marker (a glint 150 px from the only true one) is counted, and in no marker's error.
glint = [marker(k * P, 10.0 + k, 250.0) for k in range(5)]
for g in glint:
    g["markers"].append({"id": 9, "state": "MARKER_TRACKING", "u_px": 160.0, "v_px": 100.0,
                         "depth_source": "DEPTH_HYBRID", "position_nir_mm": {"x": 9.0, "y": 0.0, "z": 260.0}})
rc, rep = run(glint, truths)
check(rep.get("false_tracks") == 1 and rep.get("false_track_frames") == 5, "the glint's track: %s" % rep)
check(rep.get("swaps") == 0 and abs(rep.get("rms_3d_mm", 1)) < 1e-9, "the glint in no error: %s" % rep)
rc, rep = run(glint, truths, "--match-px", "200")
check(rep.get("false_tracks") == 0 and rep.get("rms_3d_mm", 0) > 1, "within --match-px 200 it is matched: %s" % rep)

# Hidden in frames 3-4, fully visible from frame 5: the error 3 frames later (frame 8) is the reappeared one.
hid = [truth(k * P, 10.0 + k) for k in range(12)]
for k in (3, 4):
    hid[k]["markers"][0]["visibility"] = 0.2
back = [marker(k * P, 10.0 + k, 251.5 if k == 8 else 250.0) for k in range(12)]
rc, rep = run(back, hid)
check(rep.get("reappeared") == 1 and abs(rep.get("rms_3d_reappeared_mm", 0) - 1.5) < 1e-9,
      "the error 3 frames after reappearing: %s" % {k: rep.get(k) for k in ("reappeared", "rms_3d_reappeared_mm")})

# A summarised markers array (an echo that cut it short) is an error naming the line, not a crash.
with tempfile.TemporaryDirectory() as tmp:
    m, t = pathlib.Path(tmp) / "m.jsonl", pathlib.Path(tmp) / "t.jsonl"
    cut = {"header": {"stamp_ns": "0"}, "markers": {"length": 23, "head": []}}
    m.write_text(json.dumps(marker(0, 10.0, 250.0)) + "\n" + json.dumps(cut) + "\n")
    t.write_text("\n".join(json.dumps(x) for x in truths) + "\n")
    r = subprocess.run([sys.executable, str(SCRIPT), str(m), str(t), "--json"], capture_output=True, text=True)
    check(r.returncode != 0 and "m.jsonl:2" in r.stderr and "not a list" in r.stderr,
          "summarised markers: exit %d, %s" % (r.returncode, r.stderr.strip()[-200:]))

for f in failures:
    print("FAIL:", f)
print("compare_truth_test: %s" % ("PASS" if not failures else "%d failed" % len(failures)))
sys.exit(1 if failures else 0)
