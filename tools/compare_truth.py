#!/usr/bin/env python3
"""Compares tracked markers with the bench's ground truth (tests and benchmarks only).

  compare_truth.py MARKERS.jsonl TRUTH.jsonl [--skip-s S] [--stamp-tolerance-ms T] [--match-px P] [--json]

Both files are `nirtrack echo --json` or `node tests/js/mcap_dump.mjs RUN.mcap
TOPIC` output (one message per line) of tracking/markers and sim/ground_truth. Markers are paired with truth by the
exposure stamp: the truth sample whose stamp is nearest, within T ms (default: half the truth's median
period). A camera whose own clock the capture maps stamps its frames a few ms off the truth's host
time; the offsets are reported (stamp_offset_ms: the marker's stamp minus the truth's). Tracker ids
are matched to true ids once, by the nearest
pixel in the first paired frame, and every later frame is checked against
that match (an identity swap shows up as a large 2D error). A tracker id whose
first position is farther than P px (default 20) from every true marker tracks
something else (a specular glint of the realistic bench): it is in no
marker's error, and is counted (false_tracks, and their TRACKING frames). Prints per-marker
2D error (px) and 3D error (mm, NIR frame), RMS and max, the number of frames
per state, and swaps (TRACKING frames whose nearest true marker is not the matched one; a
MARKER_CANDIDATE, whose identity the tracker does not claim, is neither a swap nor in the 3D error).
The 3D error is also given over the fully visible TRACKING frames alone (rms_3d_visible_mm: what the
tracker measures) and over the frames where the marker is hidden (visibility < 0.5) and its position
is the filter's prediction (rms_3d_hidden_mm: what a robot that keeps following it gets).
Occlusions: for every episode where a true marker's visibility fell below 0.5,
the number of frames from its first fully visible frame (visibility >= 0.99)
until the tracker reports it TRACKING again ("recovery frames"), and its 3D error
3 frames after that first fully visible frame, if TRACKING then
(rms_3d_reappeared_mm, max_3d_reappeared_mm over `reappeared` episodes).
"""
import bisect
import json
import math
import sys


kReappearFrames = 3  # rms_3d_reappeared_mm: the error this many frames after a marker is fully visible again


def load(path):
    out = []
    with open(path) as f:
        for number, line in enumerate(f, 1):
            line = line.strip()
            if line.startswith("{"):
                try:
                    d = json.loads(line)
                except json.JSONDecodeError:
                    continue
                # `node tests/js/mcap_dump.mjs` wraps each message with its log and publish times,
                # and writes int64 stamps as strings: the header's stamp is made an int here, once.
                m = d["message"] if isinstance(d.get("message"), dict) else d
                h = m.get("header")
                if isinstance(h, dict) and "stamp_ns" in h:
                    h["stamp_ns"] = int(h["stamp_ns"])
                if "markers" in m and not isinstance(m["markers"], list):
                    sys.exit("compare_truth: %s:%d: 'markers' is not a list (a summarised array: record it "
                             "with a tool that writes every marker)" % (path, number))
                out.append(m)
    return out


def main(argv):
    if len(argv) < 3 or argv[1] in ("-h", "--help"):
        print(__doc__)
        return 0 if len(argv) > 1 else 2
    markers = load(argv[1])
    truth = sorted(load(argv[2]), key=lambda t: t["header"]["stamp_ns"])
    stamps = [t["header"]["stamp_ns"] for t in truth]
    skip_s = 0.0
    as_json = "--json" in argv
    if "--skip-s" in argv:
        skip_s = float(argv[argv.index("--skip-s") + 1])
    periods = sorted(b - a for a, b in zip(stamps, stamps[1:]) if b > a)
    tolerance_ns = periods[len(periods) // 2] // 2 if periods else 0
    if "--stamp-tolerance-ms" in argv:
        tolerance_ns = int(float(argv[argv.index("--stamp-tolerance-ms") + 1]) * 1e6)
    paired, offsets = [], []
    for m in markers:
        st = m["header"]["stamp_ns"]
        k = bisect.bisect_left(stamps, st)
        near = min((i for i in (k - 1, k) if 0 <= i < len(stamps)), key=lambda i: abs(stamps[i] - st), default=None)
        if near is not None and abs(stamps[near] - st) <= tolerance_ns:
            paired.append((m, truth[near]))
            offsets.append((st - stamps[near]) * 1e-6)
    if not paired:
        print(json.dumps({"error": "no tracked frame has a ground-truth sample within %.1f ms of its stamp" %
                          (tolerance_ns * 1e-6)}))
        return 1
    t0 = paired[0][0]["header"]["stamp_ns"]
    kept = [(p, o) for p, o in zip(paired, offsets) if (p[0]["header"]["stamp_ns"] - t0) * 1e-9 >= skip_s]
    paired, offsets = [p for p, _ in kept], [o for _, o in kept]
    if not paired:
        print(json.dumps({"error": "no paired frame after the first %.1f s" % skip_s}))
        return 1
    match_px = float(argv[argv.index("--match-px") + 1]) if "--match-px" in argv else 20.0
    match = {}
    false_tracks = {}  # tracker id -> its TRACKING frames
    stats = {}
    swaps = 0
    for m, t in paired:
        tm = {g["id"]: g for g in t["markers"]}
        for mk in m["markers"]:
            if mk["id"] not in match:
                best = min(tm.values(), key=lambda g: math.hypot(g["u_px"] - mk["u_px"], g["v_px"] - mk["v_px"]))
                near = math.hypot(best["u_px"] - mk["u_px"], best["v_px"] - mk["v_px"]) <= match_px
                match[mk["id"]] = best["id"] if near else None
            if match[mk["id"]] is None:  # a track of something else (a glint): no marker's error
                f = false_tracks.setdefault(mk["id"], 0)
                false_tracks[mk["id"]] = f + (1 if mk["state"] == "MARKER_TRACKING" else 0)
                continue
            g = tm.get(match[mk["id"]])
            if g is None:
                continue
            s = stats.setdefault(mk["id"], {"true_id": g["id"], "frames": 0, "states": {}, "e2": [], "e3": [],
                                             "ez": [], "e3v": [], "e3h": [], "e3r": [], "sources": {}, "hidden": False,
                                             "waiting": None, "since_visible": None,
                                             "recoveries": []})
            # Occlusion episodes and recovery.
            if g["visibility"] < 0.5:
                s["hidden"] = True
                s["waiting"] = None
            elif s["hidden"] and g["visibility"] >= 0.99:
                s["hidden"] = False
                s["waiting"] = 0
                s["since_visible"] = 0
            elif s["since_visible"] is not None:
                s["since_visible"] += 1
            if s["waiting"] is not None:
                if mk["state"] == "MARKER_TRACKING":
                    s["recoveries"].append(s["waiting"])
                    s["waiting"] = None
                else:
                    s["waiting"] += 1
            s["frames"] += 1
            s["states"][mk["state"]] = s["states"].get(mk["state"], 0) + 1
            s["sources"][mk["depth_source"]] = s["sources"].get(mk["depth_source"], 0) + 1
            if mk["state"] == "MARKER_TRACKING" and g["visibility"] > 0.99:
                s["e2"].append(math.hypot(mk["u_px"] - g["u_px"], mk["v_px"] - g["v_px"]))
                nearest = min(tm.values(), key=lambda q: math.hypot(q["u_px"] - mk["u_px"], q["v_px"] - mk["v_px"]))
                if nearest["id"] != g["id"]:
                    swaps += 1
            # A candidate (a blob whose identity the tracker does not claim yet) is no position of its id.
            if mk["depth_source"] != "DEPTH_NONE" and mk["state"] not in ("MARKER_LOST", "MARKER_CANDIDATE"):
                p, q = mk["position_nir_mm"], g["position_nir_mm"]
                s["e3"].append(math.sqrt((p["x"] - q["x"]) ** 2 + (p["y"] - q["y"]) ** 2 + (p["z"] - q["z"]) ** 2))
                s["ez"].append(p["z"] - q["z"])
                # The 3rd frame after it is fully visible again: is its position right by then?
                if s["since_visible"] == kReappearFrames and mk["state"] == "MARKER_TRACKING":
                    s["e3r"].append(s["e3"][-1])
                if mk["state"] == "MARKER_TRACKING" and g["visibility"] > 0.99:
                    s["e3v"].append(s["e3"][-1])
                elif g["visibility"] < 0.5:
                    s["e3h"].append(s["e3"][-1])
    rms = lambda v: math.sqrt(sum(x * x for x in v) / len(v)) if v else float("nan")
    report = {"frames": len(paired), "swaps": swaps, "markers": [], "false_tracks": len(false_tracks),
              "false_track_frames": sum(false_tracks.values()),
              "stamp_offset_ms": {"mean": sum(offsets) / len(offsets), "max_abs": max(abs(o) for o in offsets),
                                  "exact": sum(1 for o in offsets if o == 0)}}
    for mid, s in sorted(stats.items()):
        report["markers"].append({
            "id": mid, "true_id": s["true_id"], "frames": s["frames"], "states": s["states"], "sources": s["sources"],
            "rms_2d_px": rms(s["e2"]), "max_2d_px": max(s["e2"]) if s["e2"] else float("nan"),
            "rms_3d_mm": rms(s["e3"]), "max_3d_mm": max(s["e3"]) if s["e3"] else float("nan"),
            "rms_3d_visible_mm": rms(s["e3v"]), "rms_3d_hidden_mm": rms(s["e3h"]),
            "mean_z_error_mm": sum(s["ez"]) / len(s["ez"]) if s["ez"] else float("nan"),
            "occlusions": len(s["recoveries"]) + (1 if s["waiting"] is not None or s["hidden"] else 0),
            "recovery_frames": s["recoveries"], "unrecovered": s["waiting"] is not None})
    all2 = [e for s in stats.values() for e in s["e2"]]
    all3 = [e for s in stats.values() for e in s["e3"]]
    report["rms_2d_px"] = rms(all2)
    report["rms_3d_mm"] = rms(all3)
    report["rms_3d_visible_mm"] = rms([e for s in stats.values() for e in s["e3v"]])
    report["rms_3d_hidden_mm"] = rms([e for s in stats.values() for e in s["e3h"]])
    report["hidden_3d_frames"] = sum(len(s["e3h"]) for s in stats.values())
    reappeared = [e for s in stats.values() for e in s["e3r"]]
    report["rms_3d_reappeared_mm"] = rms(reappeared)
    report["max_3d_reappeared_mm"] = max(reappeared) if reappeared else float("nan")
    report["reappeared"] = len(reappeared)
    rec = [f for s in stats.values() for f in s["recoveries"]]
    report["occlusions"] = sum(r["occlusions"] for r in report["markers"])
    report["max_recovery_frames"] = max(rec) if rec else None
    report["unrecovered"] = sum(1 for r in report["markers"] if r["unrecovered"])
    if as_json:
        print(json.dumps(report))
    else:
        so = report["stamp_offset_ms"]
        print(f"stamps against the truth's: mean {so['mean']:+.2f} ms, at most {so['max_abs']:.2f} ms ({so['exact']} exact)")
        print(f"{report['frames']} frames, {swaps} identity swaps, 2D RMS {report['rms_2d_px']:.3f} px, "
              f"3D RMS {report['rms_3d_mm']:.3f} mm (fully visible and tracked {report['rms_3d_visible_mm']:.3f} mm, "
              f"hidden {report['rms_3d_hidden_mm']:.3f} mm over {report['hidden_3d_frames']} frames), {report['occlusions']} occlusions, max recovery "
              f"{report['max_recovery_frames']} frames, {report['unrecovered']} unrecovered; "
              f"{report['false_tracks']} tracks of no marker ({report['false_track_frames']} TRACKING frames); "
              f"3 frames after reappearing: 3D RMS {report['rms_3d_reappeared_mm']:.3f} mm, at most "
              f"{report['max_3d_reappeared_mm']:.3f} mm over {report['reappeared']}")
        for r in report["markers"]:
            print(f"  marker {r['id']} (true {r['true_id']}): {r['frames']} frames {r['states']} {r['sources']} "
                  f"2D rms {r['rms_2d_px']:.3f} max {r['max_2d_px']:.3f} px, 3D rms {r['rms_3d_mm']:.3f} "
                  f"max {r['max_3d_mm']:.3f} mm, mean z error {r['mean_z_error_mm']:+.3f} mm, recovery {r['recovery_frames']}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
