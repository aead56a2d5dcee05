#!/usr/bin/env python3
"""What a perfect measurement of the markers would score against the robot
(benchmarks and docs only: it reads the bench's ground truth, which
nirtrack-eval never does).

  truth_floor.py ROBOT.jsonl TRUTH.jsonl [--skip-s S] [--json]

ROBOT.jsonl and TRUTH.jsonl are sim/robot and sim/ground_truth, one message
per line, as `node tests/js/mcap_dump.mjs RUN.mcap TOPIC` or `nirtrack echo
--json` print them. For every ground-truth frame in which all markers are in
view, the average of the markers' true positions (world frame) is compared
with the robot's sample closest in time, after removing the mean offset (the
tissue patch's markers sit on its surface, not at the robot's reference
point: nirtrack-eval --tool-offset-unknown). What is left is how far the
markers move other than the robot: on the tissue patch, its deformation. The
RMS is printed per axis of the NIR camera frame (the rotation from the truth's
world and NIR positions) and as a norm.
"""
import argparse
import bisect
import json
import math
import sys

from compare_truth import load  # JSON lines, with or without mcap_dump's wrapping; int header stamps


def sub(a, b):
    return [a[i] - b[i] for i in range(3)]


def dot(a, b):
    return sum(a[i] * b[i] for i in range(3))


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def unit(a):
    n = math.sqrt(dot(a, a))
    return [x / n for x in a]


def frame_of(p0, p1, p2):
    """Orthonormal axes (rows) from three points (Gram-Schmidt)."""
    e1 = unit(sub(p1, p0))
    v = sub(p2, p0)
    e2 = unit([v[i] - dot(v, e1) * e1[i] for i in range(3)])
    return [e1, e2, cross(e1, e2)]


def rotation(world, nir):
    """world -> NIR rotation from three non-collinear true markers seen in both frames (exact: truth)."""
    fw, fn = frame_of(*world[:3]), frame_of(*nir[:3])
    # R = Fn^T Fw (columns of Fn^T are the NIR axes' images)
    return [[sum(fn[k][i] * fw[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("robot", help="sim/robot, JSON lines")
    ap.add_argument("truth", help="sim/ground_truth, JSON lines")
    ap.add_argument("--skip-s", type=float, default=1.0, help="leave out the first seconds (default 1)")
    ap.add_argument("--json", action="store_true", help="print a JSON object")
    a = ap.parse_args(argv[1:])
    robot = []
    for msg in load(a.robot):
        if msg["base_T_tool"].get("child_frame") == "tool/flange":
            print("truth_floor: %s: the robot reports its flange (the realistic bench), not the fixture; this "
                  "comparison needs the fixture's pose: use the ideal preset" % a.robot, file=sys.stderr)
            return 2
        t = msg["base_T_tool"]["translation_mm"]
        robot.append((msg["header"]["stamp_ns"], (t["x"], t["y"], t["z"])))
    robot.sort()
    if len(robot) < 2:
        print("truth_floor: no robot samples in %s" % a.robot, file=sys.stderr)
        return 1
    stamps = [r[0] for r in robot]
    rot, diffs, first = None, [], None
    for msg in load(a.truth):
        stamp = msg["header"]["stamp_ns"]
        markers = msg.get("markers", [])
        if not markers or not all(k.get("in_view", False) for k in markers):
            continue
        if first is None:
            first = stamp
        w = [[k["position_world_mm"][c] for c in "xyz"] for k in markers]
        if rot is None and len(markers) >= 3:
            rot = rotation(w, [[k["position_nir_mm"][c] for c in "xyz"] for k in markers])
        if (stamp - first) * 1e-9 < a.skip_s:
            continue
        i = bisect.bisect_left(stamps, stamp)
        i = min(range(max(0, i - 1), min(len(stamps), i + 1)), key=lambda j: abs(stamps[j] - stamp))
        mean = [sum(p[c] for p in w) / len(w) for c in range(3)]
        diffs.append(sub(mean, robot[i][1]))
    if len(diffs) < 3 or rot is None:
        print("truth_floor: fewer than 3 frames with every marker in view (3 or more markers)", file=sys.stderr)
        return 1
    mu = [sum(d[c] for d in diffs) / len(diffs) for c in range(3)]
    d_nir = [[dot(rot[r], sub(d, mu)) for r in range(3)] for d in diffs]
    rms = [math.sqrt(sum(d[c] ** 2 for d in d_nir) / len(d_nir)) for c in range(3)]
    norm = math.sqrt(sum(dot(d, d) for d in d_nir) / len(d_nir))
    if a.json:
        print(json.dumps({"frames": len(d_nir), "x_mm": rms[0], "y_mm": rms[1], "z_mm": rms[2], "norm_mm": norm}))
    else:
        print("a perfect measurement of the markers' average, against the robot closest in time (%d frames): "
              "X %.3f Y %.3f Z %.3f mm (NIR frame), norm %.3f mm" % (len(d_nir), rms[0], rms[1], rms[2], norm))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
