#!/usr/bin/env python3
"""Compares a calibration directory (nirtrack-calibrate output) with the bench's true calibration.

usage: compare_calibration.py CALIBRATION_VERSION_DIR BENCH_OUTPUT_DIR [--json]

Reads OpenCV FileStorage YAML and the plenoptic description files with the standard library only.
Prints the errors the calibration targets are stated in:
focal length (%), principal point (px), reprojection RMS, nir_T_plenoptic translation (mm) and
rotation (deg), world_T_nir, and the metric depth model against the true thin-lens model over the
30 mm volume (mm).
"""
import json
import math
import re
import sys


def parse_yaml_like(path):
    """Just enough YAML for our flat files: scalars, [lists], and OpenCV matrices (data: [...])."""
    text = open(path).read()
    text = re.sub(r"^%YAML.*\n", "", text)
    text = text.replace("!!opencv-matrix", "")
    out = {}
    parents = [(-1, out)]
    # Fold multi-line flow lists.
    lines, buf = [], ""
    for line in text.splitlines():
        if buf:
            buf += " " + line.strip()
            if buf.count("[") == buf.count("]"):
                lines.append(buf)
                buf = ""
            continue
        if "[" in line and line.count("[") != line.count("]"):
            buf = line
            continue
        lines.append(line)
    for line in lines:
        if not line.strip() or line.strip().startswith("#") or line.strip() == "---":
            continue
        indent = len(line) - len(line.lstrip())
        key, _, value = line.strip().partition(":")
        value = value.strip()
        while parents and parents[-1][0] >= indent:
            parents.pop()
        target = parents[-1][1]
        if value == "":
            node = {}
            target[key] = node
            parents.append((indent, node))
            continue
        if value.startswith("["):
            target[key] = [float(x) for x in value.strip("[]").split(",") if x.strip()]
        else:
            v = value.strip('"')
            try:
                target[key] = float(v)
            except ValueError:
                target[key] = v
    return out


def matrix(node):
    return node["data"] if isinstance(node, dict) else node


def mat4(node):
    d = matrix(node)
    return [d[0:4], d[4:8], d[8:12], d[12:16]]


def rot_angle_deg(a, b):
    # angle of R_a^T R_b
    tr = sum(a[k][i] * b[k][i] for i in range(3) for k in range(3))
    return math.degrees(math.acos(max(-1.0, min(1.0, (tr - 1) / 2))))


def main():
    args = [a for a in sys.argv[1:] if a != "--json"]
    if "-h" in args or "--help" in args:
        print(__doc__)
        return
    if len(args) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    cal, bench = args
    report = {}
    est = parse_yaml_like(cal + "/nir.yaml")
    true = parse_yaml_like(bench + "/calibration/nir.yaml")
    ke, kt = matrix(est["camera_matrix"]), matrix(true["camera_matrix"])
    report["nir_fx_error_pct"] = 100 * (ke[0] - kt[0]) / kt[0]
    report["nir_fy_error_pct"] = 100 * (ke[4] - kt[4]) / kt[4]
    report["nir_cx_error_px"] = ke[2] - kt[2]
    report["nir_cy_error_px"] = ke[5] - kt[5]
    report["nir_rms_px"] = est["reprojection_rms_px"]
    # The fit's own standard deviations (report.yaml), when the calibration wrote them.
    try:
        quality = parse_yaml_like(cal + "/report.yaml").get("quality", {})
        for key in ("std_fx_px", "std_cx_px", "std_cy_px"):
            if "nir." + key in quality:
                report["nir_" + key] = float(quality["nir." + key])
    except (FileNotFoundError, AttributeError, ValueError):
        pass
    desc = parse_yaml_like(bench + "/plenoptic_description.yaml")
    try:
        pe = parse_yaml_like(cal + "/plenoptic.yaml")
        kp = matrix(pe["camera_matrix"])
        report["plenoptic_fx_error_pct"] = 100 * (kp[0] - desc["virtual_fx_px"]) / desc["virtual_fx_px"]
        report["plenoptic_fy_error_pct"] = 100 * (kp[4] - desc["virtual_fy_px"]) / desc["virtual_fy_px"]
        report["plenoptic_cx_error_px"] = kp[2] - desc["virtual_cx_px"]
        report["plenoptic_cy_error_px"] = kp[5] - desc["virtual_cy_px"]
        report["plenoptic_rms_px"] = pe["reprojection_rms_px"]
    except FileNotFoundError:
        pass
    for name in ("nir_T_plenoptic", "world_T_nir"):
        try:
            e = mat4(parse_yaml_like(cal + "/%s.yaml" % name)["transform"])
        except FileNotFoundError:
            continue
        t = mat4(parse_yaml_like(bench + "/calibration/%s.yaml" % name)["transform"])
        report[name + "_translation_error_mm"] = math.dist([e[i][3] for i in range(3)], [t[i][3] for i in range(3)])
        report[name + "_rotation_error_deg"] = rot_angle_deg([r[:3] for r in e[:3]], [r[:3] for r in t[:3]])
    try:
        fitted = parse_yaml_like(cal + "/plenoptic_description.yaml")["metric"]
        tm = desc["metric"]
        worst = 0.0
        for i in range(301):
            z = 185.0 + 30.0 * i / 300
            # true model inverse: v = (beta - z) / (gamma z - alpha)
            v = (tm["beta"] - z) / (tm["gamma"] * z - tm["alpha"])
            zf = (fitted["alpha"] * v + fitted["beta"]) / (fitted["gamma"] * v + 1)
            worst = max(worst, abs(zf - z))
        report["metric_model_max_error_mm"] = worst
        report["metric_fit_rms_mm"] = fitted.get("fit_rms_mm", 0.0)
    except FileNotFoundError:
        pass
    if "--json" in sys.argv:
        print(json.dumps(report))
    else:
        for k, v in report.items():
            print("%-40s %9.4f" % (k, v))


if __name__ == "__main__":
    main()
