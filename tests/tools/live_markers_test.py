#!/usr/bin/env python3
"""tools/live_markers.py on synthetic marker samples: every Nth frame is shown, one row per marker
within 100 columns; on a terminal each block replaces the previous one (cursor up by its lines,
clear); a line that is not a marker sample is counted and skipped, never a traceback.

usage: live_markers_test.py   (exit 0: passed; prints what failed)
"""
import json
import pathlib
import subprocess
import sys

SCRIPT = pathlib.Path(__file__).resolve().parents[2] / "tools" / "live_markers.py"
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)


def sample(seq, n=4):
    return json.dumps({"header": {"seq": seq, "stamp_ns": 1}, "base_frame": "world", "processing_latency_ns": 1234567,
                       "markers": [{"id": i, "state": "MARKER_OCCLUDED" if i == 3 else "MARKER_TRACKING",
                                    "position_base_mm": {"x": -1234.5 + i, "y": 45.1, "z": 1250.25}, "base_valid": True,
                                    "depth_source": "DEPTH_TOOL_POSE", "depth_age_ns": 151000000} for i in range(n)]})


lines = [sample(s) for s in range(25)]
lines.insert(7, "not json")
lines.insert(9, json.dumps({"no": "markers"}))
text = "\n".join(lines) + "\n"
p = subprocess.run([sys.executable, str(SCRIPT), "--tty", "no", "--every", "10"], input=text, capture_output=True,
                   text=True)
check(p.returncode == 0, "exit %d: %s" % (p.returncode, p.stderr))
out = p.stdout.splitlines()
frames = [l for l in out if l.startswith("frame ")]
check(len(frames) == 3, "every 10th of 27 lines: %s" % frames)
check(all(len(l) <= 100 for l in out), "a line over 100 columns: %s" % max(out, key=len))
check(sum(1 for l in out if l.strip().startswith(("0 ", "1 ", "2 ", "3 "))) == 12, "4 rows a frame: %s" % out)
check(any("occluded" in l and "-1231.50" in l for l in out), "marker 3's row: state and x: %s" % out)
check("2 line(s) were not marker samples" in p.stderr and "Traceback" not in p.stderr, "skipped: %s" % p.stderr)
p = subprocess.run([sys.executable, str(SCRIPT), "--tty", "yes", "--every", "10"], input=text, capture_output=True,
                   text=True)
blocks = p.stdout.split("\x1b[J")
check(len(blocks) == 4 and blocks[0] == "", "three blocks, each after a clear: %r" % p.stdout[:200])
check(p.stdout.count("\x1b[6F") == 2, "the 2nd and 3rd blocks go up the 6 lines of the one before: %r" % p.stdout[:300])
p = subprocess.run([sys.executable, str(SCRIPT), "--bogus"], input="", capture_output=True, text=True)
check(p.returncode == 2 and "unknown argument" in p.stderr, "bad argument: %d %s" % (p.returncode, p.stderr))

for f in failures:
    print("FAIL:", f)
print("live_markers_test: %s" % ("PASS" if not failures else "%d failed" % len(failures)))
sys.exit(1 if failures else 0)
