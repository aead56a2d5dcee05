#!/usr/bin/env python3
"""Marker identities through occlusion while the markers move: a matrix of bench scenarios.

  bench/tracking/identity_scenarios.py [--seeds 1-5] [--motions paper,circle,breathing,cardiac]
      [--occluders tool_pass,splash,fold] [--scenes tool,tissue] [--jobs N] [--seconds S]
      [--out DIR] [--markdown FILE] [--track-set KEY=VALUE ...] [--preset realistic|ideal]
      [--lead-s S] [--skip-s S]

Each run is nirtrack-sim (frames on DDS, its oracle depth, the bench's true
calibration files: the run measures the tracking, not the calibration) and
nirtrack-track as separate processes over DDS; `nirtrack echo` records
tracking/markers and sim/ground_truth, and tools/compare_truth.py scores them.
Every scenario (motion x occluder x scene) runs once per seed with its own
occluder parameters, drawn from the seed (so no single case is tuned to), and
the paper path at 1, 5, 10, 20 and 40 mm/s for seeds 1 to 5:

  tool_pass  an instrument shaft, 15-60 mm/s, any direction, 15-40 mm above the markers;
  splash     a blood splash, 4-9 mm radius, 0.7-1.5 mm thick, on a marker or between two, 0.5-1.5 s;
  fold       a fold of tissue, 3-6 mm thick, its edge from any direction 3 mm short of the centre
             to 8 mm past it, at 20-60 mm/s, for 0.5-1.5 s.

The scenes: `tool`, the paper's four-marker fixture with its layout given to the
tracker (--tools); `tissue`, four free markers on the deforming tissue patch
(no layout). The same motion, scene and seed without an occluder is the
reference for the 3D error. Prints one Markdown table: per scenario the swaps,
the most frames from a marker's full visibility to TRACKING, and the 3D RMS
over fully visible TRACKING frames against the reference (mean over seeds and
the spread, min..max), with the 3D RMS of hidden markers' predictions.
"""
import argparse
import concurrent.futures
import json
import os
import random
import shutil
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PAPER_SPEEDS_MM_S = [1, 5, 10, 20, 40]  # seed 1..5 (then again): the paper path at several speeds
MOTIONS = {
    "paper": ["--config", "deploy/scenarios/paper-10mm.yaml"],  # and motion.speed_mm_s by the seed
    "circle": ["--set", "motion.path=circle", "--set", "motion.speed_mm_s=20"],
    "breathing": ["--config", "deploy/scenarios/breathing.yaml"],
    "cardiac": ["--config", "deploy/scenarios/cardiac.yaml"],
}


def occluder(kind, seed, scenario, lead_s=0.0):
    """The occluder's settings for this seed, and when its effect is over (s); lead_s later."""
    r = random.Random(f"{scenario}/{seed}")
    start = r.uniform(1.5, 3.0) + lead_s
    if kind == "none":
        return [], start
    if kind == "tool_pass":
        speed = r.uniform(15, 60)
        sets = {"occlusion.tool_pass_start_s": start, "occlusion.tool_pass_speed_mm_s": speed,
                "occlusion.tool_pass_angle_deg": r.uniform(0, 360), "occlusion.tool_pass_height_mm": r.uniform(15, 40)}
        end = start + 80.0 / speed  # 60 mm to the centre, then past the fixture and the shaft's radius
    elif kind == "splash":
        duration = r.uniform(0.5, 1.5)
        # On one marker of the 2 x 2 grid (8 mm spacing), or between two of them.
        cx, cy = r.choice([-4, 4]), r.choice([-4, 4])
        if r.random() < 0.5:
            cx = 0
        sets = {"occlusion.start_s": start, "occlusion.duration_s": duration, "occlusion.splash_x_mm": cx,
                "occlusion.splash_y_mm": cy, "occlusion.splash_radius_mm": r.uniform(4, 9),
                "occlusion.splash_thickness_mm": r.uniform(0.7, 1.5)}
        end = start + duration + 0.5
    else:  # fold
        duration, speed, reach = r.uniform(0.5, 1.5), r.uniform(20, 60), r.uniform(-3, 8)
        sets = {"occlusion.start_s": start, "occlusion.duration_s": duration,
                "occlusion.fold_angle_deg": r.uniform(0, 360), "occlusion.fold_reach_mm": reach,
                "occlusion.fold_speed_mm_s": speed, "occlusion.fold_thickness_mm": r.uniform(3, 6)}
        end = start + duration + 2 * (40 + reach) / speed
    args = ["--set", f"occlusion.kind={kind}"]
    for k, v in sets.items():
        args += ["--set", f"{k}={v:.3f}"]
    return args, end


def run_one(job):
    name, motion, occ, scene, seed, domain, seconds_cap, out, track_sets, preset, lead_s, skip_s = job
    work = os.path.join(out, name)
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    occ_args, end = occluder(occ, seed, f"{motion}/{occ}/{scene}", lead_s)
    seconds = min(seconds_cap + lead_s, max(6.0, end + 2.5)) if occ != "none" else seconds_cap + lead_s
    seconds = int(seconds + 0.999)
    b = os.path.join(ROOT, "build", "services")
    env = dict(os.environ, FASTRTPS_DEFAULT_PROFILES_FILE=os.path.join(ROOT, "deploy", "dds", "profiles.xml"))
    logs = []
    procs = []

    def start(cmd, log):
        f = open(os.path.join(work, log), "w")
        logs.append(f)
        p = subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT, env=env, cwd=ROOT)
        procs.append(p)
        return p

    motion_args = list(MOTIONS[motion])
    if motion == "paper":
        motion_args += ["--set", f"motion.speed_mm_s={PAPER_SPEEDS_MM_S[(seed - 1) % len(PAPER_SPEEDS_MM_S)]}"]
    sim = [os.path.join(b, "sim", "nirtrack-sim"), "--preset", preset, "--domain", str(domain)] + motion_args + [
        "--output-dir", os.path.join(work, "bench"), "--set", "sim.gige_cameras=[]", "--set", "sim.publish_frames=true",
        "--set", "sim.oracle_depth=true", "--set", f"scenario.seed={seed}", "--set", f"scene.kind={scene}",
        "--duration", str(seconds + 6), "--log-level", "warn"] + occ_args
    try:
        start(sim, "sim.log")
        cal = os.path.join(work, "bench", "calibration")
        for _ in range(100):
            if os.path.exists(os.path.join(cal, "world_T_nir.yaml")):
                break
            time.sleep(0.1)
        track = [os.path.join(b, "track", "nirtrack-track"), "--domain", str(domain), "--set",
                 f"calibration.files=[{cal}/nir.yaml,{cal}/nir_T_plenoptic.yaml,{cal}/world_T_nir.yaml]"] + track_sets
        if scene == "tool":
            track += ["--tools", os.path.join(work, "bench", "fixture.yaml")]
        start(track, "track.log")
        deadline = time.time() + 30
        while time.time() < deadline:
            with open(os.path.join(work, "track.log")) as f:
                if "3D available" in f.read():
                    break
            time.sleep(0.1)
        n = seconds * 20
        cli = os.path.join(b, "cli", "nirtrack")
        echo = lambda topic, path: start([cli, "echo", topic, "--domain", str(domain), "--json", "--count", str(n),
                                          "--timeout", str(seconds + 10)], path)
        m = echo("tracking/markers", "markers.jsonl")
        t = echo("sim/ground_truth", "truth.jsonl")
        m.wait()
        t.wait()
    finally:
        for p in procs:
            if p.poll() is None:
                p.send_signal(2)
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
        for f in logs:
            f.close()
    cmp = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "compare_truth.py"),
                          os.path.join(work, "markers.jsonl"), os.path.join(work, "truth.jsonl"), "--skip-s", str(skip_s),
                          "--json"], capture_output=True, text=True)
    try:
        r = json.loads(cmp.stdout)
    except json.JSONDecodeError:
        r = {"error": cmp.stdout + cmp.stderr}
    r.update({"name": name, "motion": motion, "occluder": occ, "scene": scene, "seed": seed, "seconds": seconds})
    if "markers" in r:
        r["candidate_frames"] = sum(m["states"].get("MARKER_CANDIDATE", 0) for m in r["markers"])
        del r["markers"]
    with open(os.path.join(work, "result.json"), "w") as f:
        json.dump(r, f)
    return r


def seeds_of(text):
    out = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


def spread(values, fmt="%.3f"):
    v = [x for x in values if x == x]
    if not v:
        return "n/a"
    mean = sum(v) / len(v)
    return (fmt % mean) + " (" + (fmt % min(v)) + ".." + (fmt % max(v)) + ")"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="1-5")
    ap.add_argument("--motions", default="paper,circle,breathing,cardiac")
    ap.add_argument("--occluders", default="tool_pass,splash,fold")
    ap.add_argument("--scenes", default="tool,tissue")
    ap.add_argument("--jobs", type=int, help="runs at a time (default: 1 on the realistic preset, whose render "
                    "and tracker fill 2 cores and drop frames beside another run; 2 on the ideal one)")
    ap.add_argument("--seconds", type=float, default=12.0, help="longest run, s (a run lasts until its occluder is gone + 2.5 s)")
    ap.add_argument("--out", default=os.path.join(ROOT, "build", "identity"))
    ap.add_argument("--markdown", help="also write the table to this file")
    ap.add_argument("--domain", type=int, default=120, help="first DDS domain (one per parallel job)")
    ap.add_argument("--track-set", action="append", default=[], help="a tracker setting for every run")
    ap.add_argument("--preset", choices=["realistic", "ideal"], default="realistic", help="the bench's preset")
    ap.add_argument("--lead-s", type=float, help="every occluder this much later and every run this much longer (default: "
                    "3 s on the realistic preset, whose bench starts ~2 s slower, so that the recording, which "
                    "begins when the tracker has 3D, holds the occluder; 0 on the ideal one)")
    ap.add_argument("--skip-s", type=float, help="seconds of each recording not scored (default: 2 on the realistic "
                    "preset, where the first depth frames start the filters in the first second; 1 on the ideal one)")
    a = ap.parse_args()
    if a.jobs is None:
        a.jobs = 1 if a.preset == "realistic" else 2
    if a.lead_s is None:
        a.lead_s = 3.0 if a.preset == "realistic" else 0.0
    if a.skip_s is None:
        a.skip_s = 2.0 if a.preset == "realistic" else 1.0
    for tool in ("sim/nirtrack-sim", "track/nirtrack-track", "cli/nirtrack"):
        if not os.access(os.path.join(ROOT, "build", "services", tool), os.X_OK):
            sys.exit(f"identity_scenarios: build/services/{tool} is missing: run deploy/build.sh first")
    track_sets = [x for kv in a.track_set for x in ("--set", kv)]
    seeds = seeds_of(a.seeds)
    jobs = []
    for motion in a.motions.split(","):
        if motion not in MOTIONS:
            sys.exit(f"identity_scenarios: unknown motion '{motion}' (one of {', '.join(MOTIONS)})")
        for scene in a.scenes.split(","):
            for occ in ["none"] + a.occluders.split(","):
                for seed in seeds:
                    jobs.append([f"{motion}-{occ}-{scene}-s{seed}", motion, occ, scene, seed])
    os.makedirs(a.out, exist_ok=True)
    results = []
    free = list(range(a.domain, a.domain + a.jobs))
    with concurrent.futures.ThreadPoolExecutor(max_workers=a.jobs) as pool:
        pending = {}
        queue = list(jobs)
        while queue or pending:
            while queue and free:
                j = queue.pop(0)
                d = free.pop(0)
                pending[pool.submit(run_one, j + [d, a.seconds, a.out, track_sets, a.preset, a.lead_s, a.skip_s])] = d
            done, _ = concurrent.futures.wait(pending, return_when=concurrent.futures.FIRST_COMPLETED)
            for f in done:
                free.append(pending.pop(f))
                r = f.result()
                results.append(r)
                print(f"{r['name']}: " + (r["error"] if "error" in r else
                      f"{r['swaps']} swaps, recovery {r['max_recovery_frames']}, 3D visible {r['rms_3d_visible_mm']:.3f} mm, "
                      f"hidden {r['rms_3d_hidden_mm']:.3f} mm, {r['candidate_frames']} candidate frames"), file=sys.stderr)
    with open(os.path.join(a.out, "results.json"), "w") as f:
        json.dump(results, f, indent=1)
    ref = {(r["motion"], r["scene"], r["seed"]): r for r in results if r["occluder"] == "none" and "error" not in r}
    lines = ["| motion | scene | occluder | runs | swaps | occlusions | most frames to re-acquire | unrecovered | "
             "3D RMS visible, mm | same without occluder, mm | ratio | 3D RMS hidden (predicted), mm | candidate frames |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for motion in a.motions.split(","):
        for scene in a.scenes.split(","):
            for occ in a.occluders.split(","):
                rs = [r for r in results if (r["motion"], r["scene"], r["occluder"]) == (motion, scene, occ)]
                ok = [r for r in rs if "error" not in r]
                if not rs:
                    continue
                base = [ref.get((motion, scene, r["seed"]), {}).get("rms_3d_visible_mm", float("nan")) for r in ok]
                ratio = [r["rms_3d_visible_mm"] / b if b == b and b > 0 else float("nan") for r, b in zip(ok, base)]
                rec = [r["max_recovery_frames"] for r in ok if r["max_recovery_frames"] is not None]
                lines.append(f"| {motion} | {scene} | {occ} | {len(ok)}/{len(rs)} | {sum(r['swaps'] for r in ok)} | "
                             f"{sum(r['occlusions'] for r in ok)} | {max(rec) if rec else '-'} | "
                             f"{sum(r['unrecovered'] for r in ok)} | {spread([r['rms_3d_visible_mm'] for r in ok])} | "
                             f"{spread(base)} | {spread(ratio, '%.2f')} | {spread([r['rms_3d_hidden_mm'] for r in ok], '%.2f')} | "
                             f"{sum(r['candidate_frames'] for r in ok)} |")
    table = "\n".join(lines)
    print(table)
    if a.markdown:
        with open(a.markdown, "w") as f:
            f.write(table + "\n")


if __name__ == "__main__":
    main()
