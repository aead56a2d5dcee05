# Marker identities through an instrument crossing while the markers move:
# the bench's tool_pass shaft crosses the paper's four-marker fixture on
# cardiac-like motion (10 mm peak to peak, 75 beats a minute), through the
# bench and the tracker over DDS (the bench's depth, its true calibration
# files: the test is of the tracking). Scored against the bench's truth
# (tools/compare_truth.py): no TRACKING frame of any marker may carry another
# marker's identity, every marker is TRACKING again within 3 frames of being
# fully visible, and the tracker counted the candidates and relabellings it
# made. Without re-identification on the tool's layout (tools.reidentify) this
# scenario kept two markers swapped for the rest of the run.
source "$(dirname "$0")/lib.sh"
TRACK="$NIRTRACK_BIN/track/nirtrack-track"
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
SECONDS_RUN=${NIRTRACK_IDENTITY_SECONDS:-14}
start sim "$SIM" --domain "$DOMAIN" --config "$ROOT/deploy/scenarios/cardiac.yaml" --output-dir "$WORK/bench" \
  --set 'sim.gige_cameras=[]' --set sim.publish_frames=true --set sim.oracle_depth=true \
  --set occlusion.kind=tool_pass --set occlusion.tool_pass_start_s=2 --set occlusion.tool_pass_speed_mm_s=20 \
  --duration $((SECONDS_RUN + 6))
wait_for_log sim "bench running"
C="$WORK/bench/calibration"
start track "$TRACK" --domain "$DOMAIN" --tools "$WORK/bench/fixture.yaml" \
  --set "calibration.files=[$C/nir.yaml,$C/nir_T_plenoptic.yaml,$C/world_T_nir.yaml]"
wait_for_log track "3D available" 20
n=$((SECONDS_RUN * 20))
"$CLI" echo tracking/markers --domain "$DOMAIN" --json --count $n --timeout $((SECONDS_RUN + 10)) >"$WORK/markers.jsonl" &
m=$!
"$CLI" echo sim/ground_truth --domain "$DOMAIN" --json --count $n --timeout $((SECONDS_RUN + 10)) >"$WORK/truth.jsonl" || fail "no truth"
wait $m || fail "no markers"
c=$(counters nirtrack-track) || fail "the tracker's counters"
python3 "$ROOT/tools/compare_truth.py" "$WORK/markers.jsonl" "$WORK/truth.jsonl" --skip-s 1 --json >"$WORK/cmp.json" ||
  fail "compare_truth: $(cat "$WORK/cmp.json")"
python3 - "$WORK/cmp.json" "$c" <<'PY' || fail "identities through the crossing"
import json, sys
r, c = json.load(open(sys.argv[1])), json.loads(sys.argv[2])
cand = sum(m["states"].get("MARKER_CANDIDATE", 0) for m in r["markers"])
print("cardiac + tool_pass: %d frames, %d swaps, %d occlusions, recovery at most %s frames, 2D RMS %.3f px, "
      "3D RMS %.3f mm; %d candidate marker frames; tracker: %s relabelled, %s confirmed" % (
      r["frames"], r["swaps"], r["occlusions"], r["max_recovery_frames"], r["rms_2d_px"], r["rms_3d_mm"], cand,
      c.get("tracking.reidentified", 0), c.get("tracking.identity_confirmed", 0)))
assert r["frames"] >= 150 and r["occlusions"] >= 2, "the shaft did not hide the markers: %s" % r
assert r["swaps"] == 0, "identity swaps: %s" % r
assert r["unrecovered"] == 0 and r["max_recovery_frames"] is not None and r["max_recovery_frames"] <= 3, r
assert int(c.get("tracking.identity_confirmed", 0)) >= 1, c
PY
echo PASS
