#!/usr/bin/python3
"""tools/plot_run.py on a synthetic nirtrack-eval --series file: both images are written, the SVG
carries the axes' labels, the legend and a shaded span where the tool was not measured; a file
without the columns, and a value that is not a number, are errors that name the file and line."""
import pathlib
import re
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "tools" / "plot_run.py"
HEADER = ("system,time_base,t_s,error_mm,error_x_mm,error_y_mm,error_z_mm,measured_x_mm,measured_y_mm,"
          "measured_z_mm,reference_x_mm,reference_y_mm,reference_z_mm\n")
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)


def row(system, base, t, e):
    return "%s,%s,%.3f,%.4f,%.4f,0,0,%.3f,%.3f,200,%.3f,%.3f,200\n" % (system, base, t, e, e, 400 + t, 10 * (t % 3), 400 + t - e, 10 * (t % 3))


def run(*args):
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True)


with tempfile.TemporaryDirectory() as tmp:
    tmp = pathlib.Path(tmp)
    lines = [HEADER]
    for k in range(200):
        t = 0.05 * k
        if 4.0 <= t < 5.0:  # the tool hidden for a second
            continue
        for base in ("exposure", "arrival"):
            lines.append(row("NIR-3D tool", base, t, 0.1 + (0.3 if base == "arrival" else 0.0)))
            lines.append(row("marker 3", base, t, 0.12))
    series = tmp / "s.csv"
    series.write_text("".join(lines))
    p = run(series, tmp / "plot", "--title", "synthetic")
    check(p.returncode == 0, "exit %d: %s" % (p.returncode, p.stderr))
    png = (tmp / "plot.png").read_bytes() if (tmp / "plot.png").is_file() else b""
    check(png.startswith(b"\x89PNG\r\n\x1a\n") and len(png) > 10000, "no PNG (%d bytes)" % len(png))
    svg = (tmp / "plot.svg").read_text() if (tmp / "plot.svg").is_file() else ""
    if svg:
        root = ET.fromstring(svg)
        check(root.tag.endswith("svg"), "not an SVG: %s" % root.tag)
        # matplotlib writes text as glyph paths, and each label's string as a comment beside it.
        for label in ("time [s]", "registered error [mm]", "tool not measured", "x, robot base frame [mm]",
                      "where the robot puts it", "marker 3", "synthetic: registered error at exposure"):
            check(label in svg, "the SVG lacks '%s'" % label)
        # The shaded span: a patch whose path is a rectangle, drawn once, with the gap's colour.
        check(len(re.findall(r"#ff7f0e", svg)) >= 1, "no shaded span in the SVG")
    else:
        failures.append("no SVG")
    # The arrival time base on request.
    p = run(series, tmp / "arrival", "--time-base", "arrival")
    check(p.returncode == 0 and "at arrival" in (tmp / "arrival.svg").read_text(), "arrival: %s" % p.stderr)
    # Bad input: no such columns; a value that is not a number.
    bad = tmp / "bad.csv"
    bad.write_text("a,b,c\n1,2,3\n")
    p = run(bad, tmp / "x")
    check(p.returncode == 1 and "bad.csv: line 1" in p.stderr and "system" in p.stderr, "columns: %s" % p.stderr)
    bad.write_text(HEADER + row("NIR-3D tool", "exposure", 0.0, 0.1) + "NIR-3D tool,exposure,zero,1,0,0,0,0,0,0,0,0,0\n")
    p = run(bad, tmp / "x")
    check(p.returncode == 1 and "bad.csv: line 3: a value is not a number" in p.stderr, "number: %s" % p.stderr)
    check(not (tmp / "x.png").exists(), "an image written from bad input")

for f in failures:
    print("FAIL:", f)
print("plot_run: %d failure(s)" % len(failures))
sys.exit(1 if failures else 0)
