#!/usr/bin/env python3
"""The experiment set's spread across seeds, presets side by side: reads the runs
deploy/experiments-seeds.sh wrote (ROOT/<preset>/seed-<n>/<condition>/eval.json, truth_markers.json
beside it where the run has one, and ROOT/<preset>/seed-<n>/meta.json) and writes OUT_DIR/seeds.md
and seeds.csv: for each condition and preset, the mean, the standard deviation and the range across
seeds of nirtrack-eval's figures -- the registered error (no fit on the run: bias, spread, RMSE,
p95, gross errors, at exposure and at arrival), availability, latency, the free markers' error
against the truth, the paper's protocol (at arrival and at exposure, and its reference floor),
the marker rate -- with the number of seeds; a change between presets within the seeds' spread is
marked so. Then the targets, each checked on the first preset's seeds: the mean, its spread, and
whether the bound is met, missed, or inside the spread.

usage: results_seeds.py ROOT OUT_DIR
"""
import csv
import json
import math
import pathlib
import sys

from paper_figures import PAPER_T1  # tools/, beside this script

def registered(e, when, key):
    """A figure of the tool's registered error (nirtrack-eval --tools): when is at_exposure or at_arrival."""
    return (((e.get("registered") or {}).get("tool") or {}).get(when) or {}).get(key)


def percent(v):
    return None if v is None else 100.0 * v


def least_available(e):
    fractions = [m.get("available_fraction") for m in e.get("marker_summary", []) if m.get("available_fraction") is not None]
    return percent(min(fractions)) if fractions else None


def floor_at(e, system):
    for s in e.get("systems", []):
        if s.get("system") == system and s.get("reference_floor"):
            return s["reference_floor"].get("floor_mm")
    return None


# What each figure is, where it is in eval.json, its unit and its decimals.
FIGURES = [
    ("Registered error at exposure: the tool's RMSE", "mm", 3, lambda e: registered(e, "at_exposure", "rmse_mm")),
    ("Registered error at arrival: the tool's RMSE", "mm", 3, lambda e: registered(e, "at_arrival", "rmse_mm")),
    ("Registered error at exposure: the bias's length", "mm", 3, lambda e: registered(e, "at_exposure", "bias_norm_mm")),
    ("Registered error at exposure: the spread", "mm", 3, lambda e: registered(e, "at_exposure", "spread_norm_mm")),
    ("Registered error at exposure: the 95th percentile", "mm", 3, lambda e: registered(e, "at_exposure", "p95_mm")),
    ("Gross errors at exposure (more than nirtrack-eval's --gross-mm, 1 mm)", "% of samples", 1,
     lambda e: percent(registered(e, "at_exposure", "gross_fraction"))),
    ("Availability: the least available marker's frames with 3D", "% of frames", 1, least_available),
    ("Latency from exposure to arrival, 95th percentile", "ms", 1, lambda e: (e.get("latency_ms") or {}).get("p95")),
    ("Free markers against the truth: 3D RMS (tools/compare_truth.py)", "mm", 3,
     lambda e: (e.get("truth_markers") or {}).get("rms_3d_mm")),
    ("NIR-3D tool RMSE at arrival (paper's protocol)", "mm", 2, lambda e: norm(e, "NIR-3D tool, at arrival")),
    ("NIR-3D tool RMSE at exposure (paper's protocol)", "mm", 2, lambda e: norm(e, "NIR-3D tool, at exposure")),
    ("The paper's protocol's reference floor at exposure", "mm", 3, lambda e: floor_at(e, "NIR-3D tool, at exposure")),
    ("marker rate", "Hz", 1, lambda e: e.get("marker_rate_hz")),
    ("Recorded run length (nirtrack-eval's duration)", "s", 1, lambda e: e.get("duration_s")),
]
# The experiment set's order (deploy/experiments.sh --list); others follow alphabetically.
ORDER = ["static", "1mm", "5mm", "10mm", "blood", "tissue", "patch", "patch-blood", "patch-tissue", "20mm",
         "50mm", "100mm", "cardiac"]
ORDER += [c + "-pred" for c in ORDER]


def norm(e, system):
    for s in e.get("systems", []):
        if s.get("system") == system and "norm" in s:
            return s["norm"]["rmse_mm"]
    return None


def spread(values):
    """(mean, standard deviation, min, max, n) of the values that exist; None when none do."""
    v = [x for x in values if x is not None and math.isfinite(x)]
    if not v:
        return None
    mean = sum(v) / len(v)
    sd = math.sqrt(sum((x - mean) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else 0.0
    return mean, sd, min(v), max(v), len(v)


def cell(s, digits):
    if s is None:
        return "—"
    mean, sd, lo, hi, n = s
    return "%.*f ± %.*f (%.*f–%.*f, %d)" % (digits, mean, digits, sd, digits, lo, digits, hi, n)


def paper_table1():
    """The seed paper's Table I NIR-3D norm RMSE by condition."""
    return {k: v[1][0] for k, v in PAPER_T1.items()}


def targets(runs, preset, seeds):
    """The targets, on `preset`'s seeds: each a per-seed value, its mean ± spread, and the bound."""
    def per_seed(f):
        return [f(runs[preset][s]) for s in seeds]

    def get(c, f):
        return lambda r: f(r[c]) if c in r else None

    def ratio(a, b):
        return lambda r: a(r) / b(r) - 1 if a(r) is not None and b(r) else None

    def floor_ratio(c, system):
        return lambda r: (norm(r[c], system) / floor_at(r[c], system)
                          if c in r and norm(r[c], system) is not None and floor_at(r[c], system) else None)

    at_arrival = lambda e: registered(e, "at_arrival", "rmse_mm")
    rows = [
        ("registered error at arrival, predicted (`static-pred`) ≤ 0.25 mm", "mm", 3, get("static-pred", at_arrival), 0.25),
        ("registered error at arrival, predicted (`10mm-pred`) ≤ 0.35 mm", "mm", 3, get("10mm-pred", at_arrival), 0.35),
        ("blood within 20 % of unoccluded (registered at arrival, `blood-pred` / `1mm-pred` − 1)", "%", 0,
         lambda r: percent(ratio(get("blood-pred", at_arrival), get("1mm-pred", at_arrival))(r)), 20.0),
        ("tissue within 20 % of unoccluded (`tissue-pred` / `1mm-pred` − 1)", "%", 0,
         lambda r: percent(ratio(get("tissue-pred", at_arrival), get("1mm-pred", at_arrival))(r)), 20.0),
        ("free markers on the tissue patch against the truth (`patch`) ≤ 0.5 mm", "mm", 3,
         get("patch", lambda e: (e.get("truth_markers") or {}).get("rms_3d_mm")), 0.5),
    ]
    for c, paper in paper_table1().items():
        rows.append(("the paper's protocol, `%s` at arrival ≤ a tenth of the paper's %.2f mm" % (c, paper), "mm", 3,
                     get(c, lambda e: norm(e, "NIR-3D tool, at arrival")), paper / 10))
    for c in ("static", "1mm", "5mm", "10mm", "20mm"):
        rows.append(("at exposure, `%s` within 10 %% of the reference floor (paper's protocol / floor)" % c, "×", 2,
                     floor_ratio(c, "NIR-3D tool, at exposure"), 1.1))
    rows.append(("predicted, `10mm-pred` at arrival ≤ 1.3 × its reference floor", "×", 2,
                 floor_ratio("10mm-pred", "NIR-3D tool, at arrival"), 1.3))
    lines = ["## Targets (%s preset)" % preset, "",
             "Each on every seed that ran the conditions it needs: the mean ± standard deviation across seeds "
             "(lowest–highest, seeds). *yes*: the highest seed is within the bound; *no*: the lowest is not; "
             "*not on every seed*: the bound is inside the seeds' range.", "",
             "| target | measured | met |", "|---|---|---|"]
    for name, unit, digits, f, bound in rows:
        s = spread(per_seed(f))
        if s is None:
            lines.append("| %s | not run | — |" % name)
            continue
        verdict = "yes" if s[3] <= bound else "**no**" if s[2] > bound else "not on every seed"
        lines.append("| %s | %s %s | %s |" % (name, cell(s, digits), unit, verdict))
    return lines + [""]


def main(argv):
    if len(argv) != 3:
        sys.exit(__doc__)
    root, out = pathlib.Path(argv[1]), pathlib.Path(argv[2])
    if not root.is_dir():
        sys.exit("results_seeds: %s is not a directory (deploy/experiments-seeds.sh writes the runs there)" % root)
    runs = {}  # preset -> seed -> condition -> eval
    metas, failed = [], []  # the runs, and those that failed (listed, not counted)
    for preset_dir in sorted(p for p in root.iterdir() if p.is_dir()):
        for seed_dir in sorted(preset_dir.glob("seed-*")):
            meta_path = seed_dir / "meta.json"
            if not meta_path.exists():
                continue
            meta = json.loads(meta_path.read_text())
            if meta.get("failed"):
                failed.append(meta)
                continue
            metas.append(meta)
            for ev in sorted(seed_dir.glob("*/eval.json")):
                try:
                    e = json.loads(ev.read_text())
                except (OSError, json.JSONDecodeError) as err:
                    print("results_seeds: %s: %s (skipped)" % (ev, err), file=sys.stderr)
                    continue
                truth = ev.parent / "truth_markers.json"
                if truth.is_file() and truth.read_text().strip():
                    try:
                        e["truth_markers"] = json.loads(truth.read_text())
                    except json.JSONDecodeError as err:
                        print("results_seeds: %s: %s (skipped)" % (truth, err), file=sys.stderr)
                runs.setdefault(meta["preset"], {}).setdefault(int(meta["seed"]), {})[ev.parent.name] = e
    if not runs:
        sys.exit("results_seeds: no runs under %s (deploy/experiments-seeds.sh writes them)" % root)
    presets = [p for p in ("realistic", "ideal") if p in runs] + sorted(set(runs) - {"realistic", "ideal"})
    conditions = sorted({c for p in runs.values() for s in p.values() for c in s},
                        key=lambda c: (ORDER.index(c) if c in ORDER else len(ORDER), c))
    seeds = {p: sorted(runs[p]) for p in presets}
    out.mkdir(parents=True, exist_ok=True)

    lines = ["# Results across seeds", ""]
    seconds = sorted({str(m.get("seconds")) for m in metas})
    calibrations = sorted({m.get("calibration", "?") for m in metas})
    depths = sorted({m.get("depth", "?") for m in metas})
    dates = sorted(m.get("date", "") for m in metas)
    lines.append("Generated by `deploy/experiments-seeds.sh` (runs from %s to %s) from %d runs of the whole "
                 "system: presets %s; seeds %s; %s s a condition; calibration: %s; depth: %s. Each cell: mean ± "
                 "standard deviation across seeds (lowest–highest, seeds). Metrics by `nirtrack-eval` "
                 "([docs/evaluation.md](../evaluation.md)). *Registered*: the published positions in the robot's "
                 "base frame, through the calibration in force, against where the robot put each marker, with no "
                 "fit on the run; at the sample's stamp (its exposure, or the time it was predicted to: the "
                 "`-pred` conditions, `track.predict_to_publish`) and at its arrival at the recorder. *The "
                 "paper's protocol*: each trajectory aligned to the robot's path on the run itself." % (
                     dates[0] if dates else "?", dates[-1] if dates else "?", len(metas),
                     ", ".join("%s" % p for p in presets),
                     "; ".join("%s %s" % (p, ",".join(str(s) for s in seeds[p])) for p in presets),
                     " / ".join(seconds), " / ".join(calibrations), " / ".join(depths)))
    for m in failed:
        lines.append("")
        lines.append("**%s seed %s failed** and is left out of every figure: %s" % (
            m.get("preset", "?"), m.get("seed", "?"), m["failed"]))
    lines.append("")
    rows = []
    lines += targets(runs, presets[0], seeds[presets[0]])
    for title, unit, digits, get in FIGURES:
        if not any(get(e) is not None for p in runs.values() for s in p.values() for e in s.values()):
            continue  # a figure none of the runs has (e.g. no free-marker condition ran)
        lines += ["## %s, %s" % (title, unit), ""]
        head = "| condition | " + " | ".join(presets) + (" | change |" if len(presets) == 2 else " |")
        lines += [head, "|" + "---|" * (len(presets) + 1 + (1 if len(presets) == 2 else 0))]
        for c in conditions:
            stats = [spread([get(runs[p][s][c]) if c in runs[p][s] else None for s in seeds[p]]) for p in presets]
            if all(x is None for x in stats):
                continue
            row = "| %s | %s" % (c, " | ".join(cell(s, digits) for s in stats))
            if len(presets) == 2:
                a, b = stats
                if a is None or b is None:
                    row += " | —"
                else:
                    delta = a[0] - b[0]
                    noise = max(a[1], b[1])
                    note = ("" if abs(delta) > noise else " (within the spread)") if min(a[4], b[4]) > 1 else \
                        " (one seed: no spread)"
                    row += " | %+.*f%s" % (digits, delta, note)
            lines.append(row + " |")
            for p, s in zip(presets, stats):
                rows.append([title, unit, c, p] + (list(s) if s else [None] * 5))
        lines.append("")
    (out / "seeds.md").write_text("\n".join(lines))
    with open(out / "seeds.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["figure", "unit", "condition", "preset", "mean", "sd", "min", "max", "seeds"])
        w.writerows([["" if v is None else v for v in r] for r in rows])
    print("results_seeds: %s and seeds.csv (%d runs)" % (out / "seeds.md", len(metas)), file=sys.stderr)


if __name__ == "__main__":
    main(sys.argv)
