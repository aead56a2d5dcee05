# Robot-to-camera registration on the bench as separate processes: nirtrack-sim
# (paper path at 10 mm/s, robot poses on sim/robot), nirtrack-depth
# (targeted), nirtrack-track (fixture file, NIR intrinsics and
# nir_T_plenoptic) and nirtrack-calibrate robot. Checks world_T_nir against
# the bench truth (target: <= 0.3 mm) and that the tracker, given it on the
# durable topic, publishes markers in the robot's base frame at the truth; a tracker
# predicting its positions (track.predict_to_publish) is refused, nothing saved.
source "$(dirname "$0")/lib.sh"
DEPTH="$NIRTRACK_BIN/depth/nirtrack-depth"
TRACK="$NIRTRACK_BIN/track/nirtrack-track"
CAL="$NIRTRACK_BIN/calibrate/nirtrack-calibrate"
ROOT="$(dirname "$0")/../.."
# The ideal preset: the registration bounds need the tracker's ideal-bench accuracy; on the
# realistic bench the rotating fixture's tracked markers are mm off and the registration fails
# its bounds (docs/history/2026-12-24-realistic-bench.md).
start sim "$SIM" --preset ideal --domain "$DOMAIN" --config "$ROOT/deploy/scenarios/paper-10mm.yaml" --output-dir "$WORK/bench" \
  --set 'sim.gige_cameras=[]' --set sim.publish_frames=true
wait_for_log sim "bench running"
B="$WORK/bench/calibration"
start depth "$DEPTH" --domain "$DOMAIN" --mode targeted
start track "$TRACK" --domain "$DOMAIN" --set "calibration.files=[$B/nir.yaml,$B/nir_T_plenoptic.yaml]" --tools "$WORK/bench/fixture.yaml"
wait_for_log track "3D available" 20
# The robot workflow takes the NIR intrinsics from the calibration directory.
mkdir -p "$WORK/cal/versions/board" && cp "$B/nir.yaml" "$WORK/cal/versions/board/" && ln -s versions/board "$WORK/cal/current"
rc=0
"$CAL" robot --domain "$DOMAIN" --dir "$WORK/cal" --fixture "$WORK/bench/fixture.yaml" --samples 120 --set robot.timeout_s=90 \
  >"$WORK/robot.log" 2>&1 || rc=$?
[[ $rc == 0 ]] || { cat "$WORK/robot.log" >&2; fail "robot workflow exit $rc"; }
grep "world_T_nir:" "$WORK/robot.log"
python3 "$ROOT/tools/compare_calibration.py" "$WORK/cal/current" "$WORK/bench" --json >"$WORK/cmp.json" || fail "compare"
python3 - "$WORK/cmp.json" <<'PY' || fail "robot registration accuracy"
import json, sys
r = json.load(open(sys.argv[1]))
print("world_T_nir error %.3f mm, %.4f deg" % (r["world_T_nir_translation_error_mm"], r["world_T_nir_rotation_error_deg"]))
assert r["world_T_nir_translation_error_mm"] <= 0.3 and r["world_T_nir_rotation_error_deg"] <= 0.1, r
PY
# The tracker got world_T_nir from calibration/registration: markers in the base frame
# (4 s of both streams: two new subscribers may start receiving a second apart).
wait_for_log track "world_T_nir: 2" 10
"$CLI" echo tracking/markers --domain "$DOMAIN" --json --count 80 --timeout 15 >"$WORK/markers.jsonl" &
m=$!
"$CLI" echo sim/ground_truth --domain "$DOMAIN" --json --count 80 --timeout 15 >"$WORK/truth.jsonl" || fail "no truth"
wait $m || fail "no markers"
python3 - "$WORK/markers.jsonl" "$WORK/truth.jsonl" <<'PY' || fail "markers in the base frame"
import json, math, sys
truth = {}
for l in open(sys.argv[2]):
    t = json.loads(l)
    truth[t["header"]["stamp_ns"]] = [m["position_world_mm"] for m in t["markers"]]
errs = []
for l in open(sys.argv[1]):
    a = json.loads(l)
    if a["header"]["stamp_ns"] not in truth:
        continue
    assert a["base_frame"] == "world", a["base_frame"]
    for m in a["markers"]:
        if not m["base_valid"]:
            continue
        p = m["position_base_mm"]
        errs.append(min(math.dist([p["x"], p["y"], p["z"]], [q["x"], q["y"], q["z"]]) for q in truth[a["header"]["stamp_ns"]]))
assert len(errs) >= 8, len(errs)
rms = math.sqrt(sum(e * e for e in errs) / len(errs))
print("markers in the world frame: RMS %.2f mm over %d" % (rms, len(errs)))
assert rms < 5.0, rms   # the depth service's 3D error; the registration adds <= 0.3 mm
PY
# A tracker predicting its positions to the publish time (track.predict_to_publish): the robot
# workflow refuses them with a clear error (not at the pixels' and the robot pose's time) and
# collects nothing; the calibration in force stays.
kill -INT "$PID_track"; wait "$PID_track" || fail "tracker exit"
start track2 "$TRACK" --domain "$DOMAIN" --set "calibration.files=[$B/nir.yaml,$B/nir_T_plenoptic.yaml]" \
  --tools "$WORK/bench/fixture.yaml" --set track.predict_to_publish=true
wait_for_log track2 "3D available" 20
before=$(readlink "$WORK/cal/current")
rc=0
"$CAL" robot --domain "$DOMAIN" --dir "$WORK/cal" --fixture "$WORK/bench/fixture.yaml" --samples 120 --set robot.timeout_s=5 \
  >"$WORK/robot2.log" 2>&1 || rc=$?
[[ $rc != 0 ]] || { cat "$WORK/robot2.log" >&2; fail "robot workflow on predicted positions succeeded"; }
grep -q "predicts its positions" "$WORK/robot2.log" && grep -q "predicted (track.predict_to_publish): refused" "$WORK/robot2.log" || { cat "$WORK/robot2.log" >&2; fail "no error about predicted positions"; }
[[ $(readlink "$WORK/cal/current") == "$before" ]] || fail "the calibration in force changed"
echo PASS
