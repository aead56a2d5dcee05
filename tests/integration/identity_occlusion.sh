# Marker identities through an instrument crossing while the markers move:
# the bench's tool_pass shaft crosses the paper's four-marker fixture on
# cardiac-like motion (10 mm peak to peak, 75 beats a minute), through the
# bench and the tracker over DDS (the bench's depth, its true calibration
# files: the test is of the tracking). Scored against the bench's truth
# (tools/compare_truth.py): no TRACKING frame of any marker may carry another
# marker's identity, every marker is TRACKING again within 3 frames of being
# fully visible, and the tracker counted the candidates and relabellings it
# made; the fully visible markers' 3D error stays near the unoccluded one and
# the hidden ones follow their tool. Without re-identification on the tool's
# layout (tools.reidentify) this scenario kept two markers swapped for the rest
# of the run.
source "$(dirname "$0")/lib.sh"
TRACK="$NIRTRACK_BIN/track/nirtrack-track"
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
SECONDS_RUN=${NIRTRACK_IDENTITY_SECONDS:-14}
# The ideal preset: the 3D bounds were measured there; on the realistic bench a rotating
# tool's markers are ~3 mm off in z (docs/history/2026-12-24-realistic-bench.md).
start sim "$SIM" --preset ideal --domain "$DOMAIN" --config "$ROOT/deploy/scenarios/cardiac.yaml" --output-dir "$WORK/bench" \
  --set 'sim.gige_cameras=[]' --set sim.publish_frames=true --set sim.oracle_depth=true \
  --set occlusion.kind=tool_pass --set occlusion.tool_pass_start_s=2 --set occlusion.tool_pass_speed_mm_s=20 \
  --duration $((SECONDS_RUN + 6))
wait_for_log sim "bench running"
C="$WORK/bench/calibration"
start track "$TRACK" --domain "$DOMAIN" --tools "$WORK/bench/fixture.yaml" \
  --set "calibration.files=[$C/nir.yaml,$C/nir_T_plenoptic.yaml,$C/world_T_nir.yaml]"
wait_for_log track "3D available" 20
score_against_truth "$SECONDS_RUN"
python3 - "$WORK/cmp.json" "$WORK/counters.json" <<'PY' || fail "identities through the crossing"
import json, sys
r, c = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
cand = sum(m["states"].get("MARKER_CANDIDATE", 0) for m in r["markers"])
print("cardiac + tool_pass: %d frames, %d swaps, %d occlusions, recovery at most %s frames, 2D RMS %.3f px, "
      "3D RMS %.3f mm (fully visible %.3f, hidden %.3f); %d candidate marker frames; tracker: %s relabelled, %s confirmed" % (
      r["frames"], r["swaps"], r["occlusions"], r["max_recovery_frames"], r["rms_2d_px"], r["rms_3d_mm"],
      r["rms_3d_visible_mm"], r["rms_3d_hidden_mm"], cand,
      c.get("tracking.reidentified", 0), c.get("tracking.identity_confirmed", 0)))
assert r["frames"] >= 150 and r["occlusions"] >= 2, "the shaft did not hide the markers: %s" % r
assert r["swaps"] == 0, "identity swaps: %s" % r
assert r["unrecovered"] == 0 and r["max_recovery_frames"] is not None and r["max_recovery_frames"] <= 3, r
assert int(c.get("tracking.identity_confirmed", 0)) >= 1, c
# Two of the four under the shaft: the pose with its rotation held keeps the seen ones' z (measured
# 0.16-0.19 mm; no shaft 0.10; without it 1.03) and places the hidden ones (1.9 mm; coasting 6.3).
assert r["rms_3d_visible_mm"] < 0.4 and r["rms_3d_hidden_mm"] < 4.0, r
PY
echo PASS
