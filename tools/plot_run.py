#!/usr/bin/python3
# Debian's interpreter: python3-matplotlib is installed for it (deploy/install-deps.sh).
"""Plots one run's registered error, from `nirtrack-eval --tools FILE --series FILE.csv`.

Two panels, drawn with matplotlib, written as OUT.png and OUT.svg:
- the error over time of the tool and of each marker, with the spans in which the tool was not
  measured (an occlusion, a lost marker) shaded;
- the tool's measured trajectory against where the robot put it, in two projections of the
  robot's base frame (x-y and x-z).

usage: plot_run.py SERIES.csv OUT_PREFIX [--title TEXT] [--time-base exposure|arrival]

Exit status 1 with a message that names the file and line on malformed input.
"""
import argparse
import csv
import statistics
import sys

COLUMNS = ["system", "time_base", "t_s", "error_mm", "measured_x_mm", "measured_y_mm", "measured_z_mm",
           "reference_x_mm", "reference_y_mm", "reference_z_mm"]
NUMBERS = COLUMNS[2:]


def read_series(path, time_base):
    """Rows of one time base, grouped by system: {system: [dict of floats, ...]} sorted by time."""
    out = {}
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise ValueError("%s: line 1: not a nirtrack-eval --series file (no column %s)" % (path, ", ".join(missing)))
        for row in reader:
            if row["time_base"] != time_base:
                continue
            try:
                values = {k: float(row[k]) for k in NUMBERS}
            except (TypeError, ValueError):
                raise ValueError("%s: line %d: a value is not a number" % (path, reader.line_num)) from None
            out.setdefault(row["system"], []).append(values)
    if not out:
        raise ValueError("%s: no sample with time base '%s'" % (path, time_base))
    for rows in out.values():
        rows.sort(key=lambda r: r["t_s"])
    return out


def gaps(times, factor=2.5):
    """Spans between consecutive samples more than `factor` median intervals apart."""
    if len(times) < 3:
        return []
    step = statistics.median(b - a for a, b in zip(times, times[1:]))
    return [(a, b) for a, b in zip(times, times[1:]) if step > 0 and b - a > factor * step]


def plot(series, out_prefix, title, time_base):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tool = series.get("NIR-3D tool")
    fig = plt.figure(figsize=(12, 7.5), constrained_layout=True)
    grid = fig.add_gridspec(2, 2, height_ratios=[1.1, 1])
    ax = fig.add_subplot(grid[0, :])
    for name, rows in sorted(series.items(), key=lambda kv: (kv[0] != "NIR-3D tool", kv[0])):
        t = [r["t_s"] for r in rows]
        e = [r["error_mm"] for r in rows]
        if name == "NIR-3D tool":
            ax.plot(t, e, color="black", linewidth=1.4, label=name, zorder=3)
        else:
            ax.plot(t, e, linewidth=0.7, alpha=0.8, label=name)
    shaded = False
    if tool:
        for a, b in gaps([r["t_s"] for r in tool]):
            ax.axvspan(a, b, color="tab:orange", alpha=0.25, label=None if shaded else "tool not measured")
            shaded = True
    ax.set_xlabel("time [s]")
    ax.set_ylabel("registered error [mm]")
    ax.set_ylim(bottom=0)
    ax.set_title("%s: registered error at %s (no fit on the run)" % (title, time_base))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8, ncol=3)
    rows = tool or next(iter(series.values()))
    for k, (i, j) in enumerate([("x", "y"), ("x", "z")]):
        p = fig.add_subplot(grid[1, k])
        p.plot([r["reference_%s_mm" % i] for r in rows], [r["reference_%s_mm" % j] for r in rows],
               color="grey", linewidth=3, alpha=0.5, label="where the robot puts it")
        p.plot([r["measured_%s_mm" % i] for r in rows], [r["measured_%s_mm" % j] for r in rows],
               color="tab:red", linewidth=0.8, label="measured (%s)" % ("tool" if tool else "marker"))
        p.set_xlabel("%s, robot base frame [mm]" % i)
        p.set_ylabel("%s, robot base frame [mm]" % j)
        p.set_aspect("equal", adjustable="datalim")
        p.grid(True, alpha=0.3)
        p.legend(loc="best", fontsize=8)
    for ext in ("png", "svg"):
        fig.savefig("%s.%s" % (out_prefix, ext), dpi=110)
    plt.close(fig)


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("series", help="the CSV nirtrack-eval --series wrote")
    ap.add_argument("out_prefix", help="writes OUT_PREFIX.png and OUT_PREFIX.svg")
    ap.add_argument("--title", default="run")
    ap.add_argument("--time-base", default="exposure", choices=["exposure", "arrival"])
    a = ap.parse_args(argv)
    try:
        series = read_series(a.series, a.time_base)
    except (OSError, ValueError) as e:
        print("plot_run.py: %s" % e, file=sys.stderr)
        return 1
    plot(series, a.out_prefix, a.title, a.time_base)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
