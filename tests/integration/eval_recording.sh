# nirtrack-eval on a recorded bench run (sim with frames and oracle depth, the
# tracker, the recorder; the paper's tool test at 10 mm/s): the tool and every
# marker are aligned to the robot's path and evaluated, the optical tracker too;
# JSON, Markdown and SVG outputs are written. A recording without the robot
# reference, and a file that is not a recording, are clear errors. With the
# tracker predicting to the publish time, the lag at arrival is mostly gone.
# --tool-offset-unknown shifts the tool along a line path too. The tools that
# read the bench's ground truth (tools/truth_floor.py, compare_truth.py: the
# results' Table II) on the same recording, where node and tests/js are there.
source "$(dirname "$0")/lib.sh"
TRACK="$NIRTRACK_BIN/track/nirtrack-track"
EVAL="$NIRTRACK_BIN/eval/nirtrack-eval"
ROOT="$(dirname "$0")/../.."
fastdds shm clean >/dev/null 2>&1 || true
# The ideal preset: the bounds on the evaluation's figures were measured there
# (docs/history/2026-12-24-realistic-bench.md has the realistic ones).
start sim "$SIM" --preset ideal --domain "$DOMAIN" --output-dir "$WORK/bench" --set 'sim.gige_cameras=[]' \
  --set sim.publish_frames=true --set sim.oracle_depth=true --set motion.speed_mm_s=10 --duration 60
wait_for_log sim "bench running"
start rec "$RECORD" --domain "$DOMAIN" --out "$WORK/run.mcap" \
  --set 'record.topics=[tracking/markers,sim/robot,sim/optical_tracker,system/status,sim/ground_truth]'
wait_for_log rec "recording 5 topics"
C="$WORK/bench/calibration"
# The bench's fixture as the tool (tools.pose_z: z from its pose every frame), as in the experiments.
start track "$TRACK" --domain "$DOMAIN" --tools "$WORK/bench/fixture.yaml" \
  --set "calibration.files=[$C/nir.yaml,$C/nir_T_plenoptic.yaml,$C/world_T_nir.yaml]"
wait_for_log track "3D available" 20
sleep 12
kill -INT "$PID_rec"; wait "$PID_rec" || fail "recorder"
"$EVAL" "$WORK/run.mcap" --label "10 mm/s" --json "$WORK/e.json" --md "$WORK/e.md" --series "$WORK/s.csv" \
  --tools "$WORK/bench/fixture.yaml" >"$WORK/eval.txt" || fail "nirtrack-eval: $(cat "$WORK/eval.txt")"
cat "$WORK/eval.txt"
# The plot of the registered error (matplotlib; Debian's python3 has it).
"$ROOT/tools/plot_run.py" "$WORK/s.csv" "$WORK/plot" --title "10 mm/s" || fail "tools/plot_run.py"
python3 - "$WORK/e.json" "$WORK/e.md" "$WORK/plot.svg" "$WORK/s.csv" <<'PY' || fail "evaluation"
import csv, json, sys, xml.etree.ElementTree as ET
j = json.load(open(sys.argv[1]))
sysrows = {s["system"]: s for s in j["systems"]}
tool = sysrows["NIR-3D tool, at arrival"]
assert tool["samples"] > 150, tool
# 12 s of the path may still lie on one diagonal: then a shift across the line (lag kept), else Umeyama + ICP
al = tool["alignment"]
assert al["method"] == "translation across the line" or (al["method"] == "umeyama+icp" and al["icp_converged"]), al
assert 0.05 < tool["norm"]["rmse_mm"] < 2.0, tool["norm"]     # the paper: 1.61 mm at 1 mm/s
assert tool["spatial"]["rmse_mm"] <= tool["norm"]["rmse_mm"] + 1e-9
assert tool["norm"]["ci95_mm"] >= tool["norm"]["mean_mm"]
opt = sysrows["optical tracker"]
assert opt["samples"] > 300 and opt["norm"]["rmse_mm"] < 1.0, opt
assert len(j["markers"]) == 4 and len(j["tool_ids"]) == 4, j["tool_ids"]
assert j["single_marker_mean_mm"] > 0
# Rates and intensities (paper Figs. 6 and 7): 20 Hz NIR, every marker tracked, its blob's intensity.
assert 15.0 < j["marker_rate_hz"] <= 20.5, j["marker_rate_hz"]
assert 0 < j["all_3d_rate_hz"] <= j["marker_rate_hz"] + 1e-9, j["all_3d_rate_hz"]
assert len(j["marker_summary"]) == 4, j["marker_summary"]
for m in j["marker_summary"]:
    assert m["tracking_fraction"] > 0.9 and 100 <= m["mean_intensity_mean"] <= m["peak_intensity_mean"] <= 255, m
assert "nirtrack-track" in j["service_latency_p50_ms"], j["service_latency_p50_ms"]
# The registered error (no fit): the ideal bench's calibration is its truth, so at exposure it is
# the robot's own noise, interpolated (0.04 mm measured); at arrival the ~30 ms lag at 10 mm/s.
reg = j["registered"]
assert reg["robot_reference"] == "fixture" and reg["unmatched_ids"] == [], reg
assert sorted(m["id"] for m in reg["markers"]) == sorted(j["tool_ids"]), reg["markers"]
assert sorted(m["layout_points"][0] for m in reg["markers"]) == [0, 1, 2, 3], reg["markers"]
rt = reg["tool"]
assert rt["at_exposure"]["samples"] > 150 and rt["at_exposure"]["rmse_mm"] < 0.1, rt["at_exposure"]
assert rt["at_exposure"]["bias_norm_mm"] < 0.03 and rt["at_exposure"]["gross"] == 0, rt["at_exposure"]
assert 0.15 < rt["at_arrival"]["rmse_mm"] < 0.6, rt["at_arrival"]             # lag: behind the robot
assert rt["at_arrival"]["spread_norm_mm"] > rt["at_exposure"]["spread_norm_mm"], rt
for m in reg["markers"]:
    assert m["median_to_layout_mm"] < 0.1 and m["at_exposure"]["rmse_mm"] < 0.1, m
lat = j["latency_ms"]
assert 0 < lat["p50"] <= lat["p95"] <= lat["p99"] <= lat["max"] < 200, lat
for m in j["marker_summary"]:
    assert 0.9 < m["available_fraction"] <= 1.0, m
md = open(sys.argv[2]).read()
assert "| NIR-3D tool, at arrival |" in md and "| optical tracker |" in md, md
assert "| NIR-3D tool, at exposure | " in md.split("registered error, no fit")[1], md
svg = ET.parse(sys.argv[3]).getroot()
assert svg.tag.endswith("svg") and "registered error [mm]" in open(sys.argv[3]).read()
# The series: every registered sample, the tool's and each marker's, at both time bases.
rows = list(csv.DictReader(open(sys.argv[4])))
tool_rows = [r for r in rows if r["system"] == "NIR-3D tool" and r["time_base"] == "exposure"]
assert len(tool_rows) == rt["at_exposure"]["samples"], (len(tool_rows), rt["at_exposure"])
rms = (sum(float(r["error_mm"]) ** 2 for r in tool_rows) / len(tool_rows)) ** 0.5
assert abs(rms - rt["at_exposure"]["rmse_mm"]) < 1e-6, (rms, rt["at_exposure"])
assert {r["system"] for r in rows} == {"NIR-3D tool"} | {"marker %d" % i for i in j["tool_ids"]}, {r["system"] for r in rows}
print("tool %.2f mm (CI %.2f), optical tracker %.2f mm" % (tool["norm"]["rmse_mm"], tool["norm"]["ci95_mm"], opt["norm"]["rmse_mm"]))
PY
# The tool's offset from the robot's point unknown: on a line path also shifted along it (never worse).
"$EVAL" "$WORK/run.mcap" --tool-offset-unknown --json "$WORK/u.json" >"$WORK/ueval.txt" ||
  fail "nirtrack-eval --tool-offset-unknown: $(cat "$WORK/ueval.txt")"
python3 - "$WORK/e.json" "$WORK/u.json" <<'PY' || fail "--tool-offset-unknown"
import json, sys
tool = lambda f: {s["system"]: s for s in json.load(open(f))["systems"]}["NIR-3D tool, at exposure"]
kept, unknown = tool(sys.argv[1]), tool(sys.argv[2])
if kept["alignment"]["method"] == "translation across the line":
    assert unknown["alignment"]["method"] == "translation (path along a line)", unknown["alignment"]
    assert unknown["norm"]["rmse_mm"] <= kept["norm"]["rmse_mm"] + 1e-9, (unknown["norm"], kept["norm"])
else:  # rotated and ICP'd: the option changes nothing
    assert abs(unknown["norm"]["rmse_mm"] - kept["norm"]["rmse_mm"]) < 1e-9, (unknown["norm"], kept["norm"])
print("tool at exposure: %.3f mm, %.3f mm with --tool-offset-unknown (%s)" %
      (kept["norm"]["rmse_mm"], unknown["norm"]["rmse_mm"], unknown["alignment"]["method"]))
PY
if command -v node >/dev/null 2>&1 && [[ -d "$JS_TOOLS/node_modules/@mcap/core" ]]; then
  for t in sim/robot sim/ground_truth tracking/markers; do
    node "$JS_TOOLS/mcap_dump.mjs" "$WORK/run.mcap" "$t" >"$WORK/$(basename "$t").jsonl" || fail "mcap_dump $t"
  done
  # The rigid tool moves with the robot: a perfect measurement scores the robot's own noise (0.05 mm).
  python3 "$ROOT/tools/truth_floor.py" "$WORK/robot.jsonl" "$WORK/ground_truth.jsonl" --json >"$WORK/floor.json" ||
    fail "truth_floor.py: $(cat "$WORK/floor.json")"
  python3 "$ROOT/tools/compare_truth.py" "$WORK/markers.jsonl" "$WORK/ground_truth.jsonl" --skip-s 2 --json \
    >"$WORK/truth.json" || fail "compare_truth.py: $(cat "$WORK/truth.json")"
  python3 - "$WORK/floor.json" "$WORK/truth.json" <<'PY' || fail "the truth tools"
import json, sys
floor, truth = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
print("a perfect measurement: %.3f mm; the markers against the truth: %.3f mm" % (floor["norm_mm"], truth["rms_3d_mm"]))
assert floor["frames"] > 150 and 0.03 < floor["norm_mm"] < 0.09, floor  # noise 0.05 (+ sampling 0.05 at 10 mm/s)
assert truth["frames"] > 150 and truth["swaps"] == 0 and 0 < truth["rms_3d_mm"] < 2.0, truth
PY
else
  echo "the truth tools not checked: no node or tests/js (deploy/install-js-tools.sh)"
fi
# Bad input: no robot reference; not a recording.
"$RECORD" --domain "$DOMAIN" --instance rec2 --out "$WORK/norobot.mcap" --set 'record.topics=[tracking/markers]' \
  >"$WORK/rec2.log" 2>&1 &
r2=$!
sleep 3
kill -INT $r2; wait $r2 || fail "second recorder"
rc=0; "$EVAL" "$WORK/norobot.mcap" >"$WORK/e2.txt" 2>&1 || rc=$?
[[ $rc -eq 1 ]] && grep -q "no robot reference" "$WORK/e2.txt" || fail "no robot: exit $rc, $(cat "$WORK/e2.txt")"
echo "not mcap" >"$WORK/bad.mcap"
rc=0; "$EVAL" "$WORK/bad.mcap" >"$WORK/e3.txt" 2>&1 || rc=$?
[[ $rc -eq 1 ]] && grep -q "magic" "$WORK/e3.txt" || fail "not a recording: exit $rc, $(cat "$WORK/e3.txt")"
# The tracker predicting its positions to the publish time (track.predict_to_publish): the
# second time base is then the predicted stamp, and at arrival most of the lag is gone.
kill -INT "$PID_track"; wait "$PID_track" || fail "tracker exit"
start track2 "$TRACK" --domain "$DOMAIN" --tools "$WORK/bench/fixture.yaml" \
  --set "calibration.files=[$C/nir.yaml,$C/nir_T_plenoptic.yaml,$C/world_T_nir.yaml]" \
  --set track.predict_to_publish=true
wait_for_log track2 "3D available" 20
start rec3 "$RECORD" --domain "$DOMAIN" --instance rec3 --out "$WORK/predicted.mcap" \
  --set 'record.topics=[tracking/markers,sim/robot]'
wait_for_log rec3 "recording 2 topics"
sleep 12
kill -INT "$PID_rec3"; wait "$PID_rec3" || fail "recorder (predicted)"
"$EVAL" "$WORK/predicted.mcap" --json "$WORK/p.json" --tools "$WORK/bench/fixture.yaml" >"$WORK/peval.txt" || fail "nirtrack-eval (predicted): $(cat "$WORK/peval.txt")"
cat "$WORK/peval.txt"
python3 - "$WORK/e.json" "$WORK/p.json" <<'PY' || fail "evaluation of predicted positions"
import json, sys
# With the tool's pose z (a free marker's z would be the late depth's, whose error the alignment
# of a path with a turn spreads into X and Y): norm, X and Y.
rows = lambda f: {s["system"]: (s["norm"]["rmse_mm"], s["x"]["rmse_mm"], s["y"]["rmse_mm"])
                  for s in json.load(open(f))["systems"] if "x" in s}
plain, pred = rows(sys.argv[1]), rows(sys.argv[2])
a, x = "NIR-3D tool, at arrival", "NIR-3D tool, at exposure"
print("norm / X / Y at arrival: %.3f / %.3f / %.3f mm at the exposure's estimate, %.3f / %.3f / %.3f mm predicted "
      "(predicted, at its own time: %.3f / %.3f / %.3f mm)" % (plain[a] + pred[a] + pred[x]))
for k in range(3):
    assert pred[a][k] < 0.5 * plain[a][k], (pred, plain)   # the lag mostly gone at arrival ...
    assert pred[x][k] < 0.5 * plain[a][k], (pred, plain)   # ... and the predicted stamp is the positions' time
# The registered error, which no fit can hide: the prediction takes most of the lag at arrival away.
reg = lambda f: json.load(open(f))["registered"]["tool"]["at_arrival"]
rp, rl = reg(sys.argv[2]), reg(sys.argv[1])
print("registered at arrival: %.3f mm, %.3f mm predicted" % (rl["rmse_mm"], rp["rmse_mm"]))
assert rp["rmse_mm"] < 0.5 * rl["rmse_mm"], (rp, rl)
PY
echo PASS
