#!/usr/bin/env python3
"""The live view of tracked markers for a terminal: reads MarkerArray samples as JSON lines
(`nirtrack echo tracking/markers --json`) on stdin and shows every Nth frame.

On a terminal: one table (a row per marker) refreshed in place. Otherwise (a pipe, a log, CI):
a short heading line per shown frame and one row per marker. Rows fit 100 columns either way.

  nirtrack echo tracking/markers --json | tools/live_markers.py [--every N] [--frame FRAME]
                                                                [--tty auto|yes|no]

--every N     show every Nth frame (default 10: twice a second at 20 Hz)
--frame NAME  the base frame's name, for the heading (default: the sample's base_frame)
--tty         in place (yes) or one block per shown frame (no); auto: whether stdout is a terminal
A line that is not a MarkerArray is counted and skipped; the count is printed at the end.
"""
import json
import sys

HEAD = "%3s  %-9s%10s%10s%10s  %-10s %9s" % ("id", "state", "x [mm]", "y [mm]", "z [mm]", "depth", "depth age")


def rows(sample):
    out = []
    for m in sample.get("markers", []):
        state = str(m.get("state", "")).replace("MARKER_", "").lower()
        src = str(m.get("depth_source", "")).replace("DEPTH_", "").lower()
        p = m.get("position_base_mm") if sample.get("base_frame") and m.get("base_valid", True) else None
        p = p or m.get("position_nir_mm") or {}
        xyz = "".join("%10.2f" % p[k] if isinstance(p.get(k), (int, float)) else "%10s" % "—" for k in "xyz")
        age = m.get("depth_age_ns")
        out.append("%3d  %-9s%s  %-10s %6s ms" % (m.get("id", -1), state[:9], xyz, src[:10],
                                                  "%.0f" % (age / 1e6) if isinstance(age, (int, float)) else "—"))
    return out


def heading(sample, frame):
    h = sample.get("header", {})
    base = frame or sample.get("base_frame") or "nir"
    lat = sample.get("processing_latency_ns")
    return "frame %s  %d markers  in '%s'  tracker %s ms" % (
        h.get("seq", "?"), len(sample.get("markers", [])), base,
        "%.2f" % (lat / 1e6) if isinstance(lat, (int, float)) else "—")


def main(argv):
    every, frame, tty = 10, None, "auto"
    args = argv[1:]
    while args:
        a = args.pop(0)
        if a in ("-h", "--help"):
            print(__doc__)
            return 0
        if a == "--every" and args:
            every = max(1, int(args.pop(0)))
        elif a == "--frame" and args:
            frame = args.pop(0)
        elif a == "--tty" and args and args[0] in ("auto", "yes", "no"):
            tty = args.pop(0)
        else:
            print("live_markers: unknown argument '%s' (see --help)" % a, file=sys.stderr)
            return 2
    in_place = sys.stdout.isatty() if tty == "auto" else tty == "yes"
    shown, skipped, last_lines = 0, 0, 0
    for k, line in enumerate(sys.stdin):
        try:
            sample = json.loads(line)
            if not isinstance(sample, dict) or "markers" not in sample:
                raise ValueError("no 'markers'")
        except ValueError:
            skipped += 1
            continue
        if k % every:
            continue
        block = [heading(sample, frame), HEAD] + rows(sample)
        if in_place:
            # Back to the previous block's first line and clear to the end of the screen.
            sys.stdout.write(("\x1b[%dF" % last_lines if last_lines else "") + "\x1b[J" + "\n".join(block) + "\n")
            last_lines = len(block)
        else:
            sys.stdout.write("\n".join(block) + "\n")
        sys.stdout.flush()
        shown += 1
    if skipped:
        print("live_markers: %d line(s) were not marker samples and were skipped" % skipped, file=sys.stderr)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv))
    except BrokenPipeError:  # the reader went away (e.g. | head): nothing left to show
        sys.exit(0)
