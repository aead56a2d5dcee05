#!/usr/bin/env python3
"""Compares two streams of tracking/markers (JSON lines, one MarkerArray per
line, as `node tests/js/mcap_dump.mjs FILE tracking/markers` or `nirtrack echo
--json` print them): frames matched by header.stamp_ns, markers by id.

Prints a JSON report: frames in both / only in one, marker ids that differ,
the largest 2D (u, v) and 3D (position_nir_mm) differences -- overall and
after the first --settle seconds -- and how many markers changed state or
depth source (and in how many frames).

--match-ids: B's marker ids are mapped to A's on the first frame both have
markers in, each to the A marker at the same (u, v) (within 0.5 px), and
kept so for the rest of the run. Two trackers that start on different frames
may number the same free markers differently (which blob is 0 is arbitrary);
with the mapping, any later difference is a real one. The map is reported
(id_map).

--until STAMP_NS: compares only the frames stamped before STAMP_NS. A tracker
that skips a frame (its image reader keeps only the latest frame, so a busy
tracker skips) predicts the next one from another history; from there on the
two streams may differ by a fraction of a pixel.

usage: compare_markers.py A.jsonl B.jsonl [--settle SECONDS] [--match-ids] [--until STAMP_NS]
"""
import json
import math
import sys


def load(path):
    frames = {}
    for line in open(path):
        line = line.strip()
        if not line:
            continue
        d = json.loads(line)
        m = d.get("message", d)
        frames[int(m["header"]["stamp_ns"])] = {int(k["id"]): k for k in m["markers"]}
    return frames


def num(v):
    return float("nan") if v is None else float(v)


def main():
    args = sys.argv[1:]
    settle_s = 2.0
    if "--settle" in args:
        k = args.index("--settle")
        settle_s = float(args[k + 1])
        del args[k:k + 2]
    until = None
    if "--until" in args:
        k = args.index("--until")
        until = int(args[k + 1])
        del args[k:k + 2]
    match_ids = "--match-ids" in args
    if match_ids:
        args.remove("--match-ids")
    if len(args) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    a, b = load(args[0]), load(args[1])
    common = sorted(s for s in set(a) & set(b) if until is None or s < until)
    id_map = None
    with_markers = [s for s in common if a[s] and b[s]]
    if match_ids and with_markers:
        first_a, first_b = a[with_markers[0]], b[with_markers[0]]
        id_map = {}
        for ib, y in first_b.items():
            near = [ia for ia, x in first_a.items()
                    if math.hypot(num(x["u_px"]) - num(y["u_px"]), num(x["v_px"]) - num(y["v_px"])) < 0.5]
            if len(near) == 1 and near[0] not in id_map.values():
                id_map[ib] = near[0]
        b = {s: {id_map.get(i, -1 - i): m for i, m in f.items()} for s, f in b.items()}
    settled_from = (common[0] if common else 0) + int(settle_s * 1e9)
    depth_source_frames = set()
    r = {"frames_a": len(a), "frames_b": len(b), "frames_common": len(common), "id_mismatch_frames": 0,
         "markers_compared": 0, "max_uv_diff_px": 0.0, "max_xyz_diff_mm": 0.0, "state_diffs": 0,
         "depth_source_diffs": 0, "depth_source_diff_frames": 0, "markers_3d_compared": 0,
         "settle_s": settle_s, "max_xyz_diff_mm_settled": 0.0, "depth_source_diff_frames_settled": 0}
    for s in common:
        ma, mb = a[s], b[s]
        if set(ma) != set(mb):
            r["id_mismatch_frames"] += 1
        for i in set(ma) & set(mb):
            x, y = ma[i], mb[i]
            r["markers_compared"] += 1
            uv = math.hypot(num(x["u_px"]) - num(y["u_px"]), num(x["v_px"]) - num(y["v_px"]))
            r["max_uv_diff_px"] = max(r["max_uv_diff_px"], uv)
            if x["state"] != y["state"]:
                r["state_diffs"] += 1
            if x["depth_source"] != y["depth_source"]:
                r["depth_source_diffs"] += 1
                depth_source_frames.add(s)
            elif x["depth_source"] not in ("DEPTH_NONE", 0):
                pa, pb = x["position_nir_mm"], y["position_nir_mm"]
                d = math.dist([num(pa[k]) for k in "xyz"], [num(pb[k]) for k in "xyz"])
                r["markers_3d_compared"] += 1
                r["max_xyz_diff_mm"] = max(r["max_xyz_diff_mm"], d)
                if s >= settled_from:
                    r["max_xyz_diff_mm_settled"] = max(r["max_xyz_diff_mm_settled"], d)
    if id_map is not None:
        r["id_map"] = {str(k): v for k, v in sorted(id_map.items())}
    r["depth_source_diff_frames"] = len(depth_source_frames)
    r["depth_source_diff_frames_settled"] = sum(1 for s in depth_source_frames if s >= settled_from)
    print(json.dumps(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
