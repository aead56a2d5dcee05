# Identities of free markers (on no tool: no layout) through a fold of tissue
# that hides all four markers of the bench's tissue patch for 0.9 s while the
# patch moves 20 mm/s on a circle (about 200 px while hidden), through the
# bench and the tracker over DDS (the bench's depth, its true calibration
# files). Scored against the bench's truth (tools/compare_truth.py): no
# TRACKING frame of any marker may carry another marker's identity, every
# marker is TRACKING again once fully visible, and the tracker counted the
# suspected swaps (markers back where others could have been) and the
# candidates its markers' arrangement confirmed. With track.reidentify_free
# off, this run swapped identities for the rest of it.
source "$(dirname "$0")/lib.sh"
TRACK="$NIRTRACK_BIN/track/nirtrack-track"
SECONDS_RUN=${NIRTRACK_IDENTITY_SECONDS:-9}
# The ideal preset: on the realistic bench free markers are not re-acquired after the fold
# (docs/history/2026-12-24-realistic-bench.md).
start sim "$SIM" --preset ideal --domain "$DOMAIN" --output-dir "$WORK/bench" --set 'sim.gige_cameras=[]' \
  --set sim.publish_frames=true --set sim.oracle_depth=true --set scenario.seed=3 --set scene.kind=tissue \
  --set motion.path=circle --set motion.speed_mm_s=20 --set occlusion.kind=fold --set occlusion.start_s=2.76 \
  --set occlusion.duration_s=0.8 --set occlusion.fold_angle_deg=17 --set occlusion.fold_reach_mm=6.3 \
  --set occlusion.fold_speed_mm_s=28 --set occlusion.fold_thickness_mm=3.9 --duration $((SECONDS_RUN + 6))
wait_for_log sim "bench running"
C="$WORK/bench/calibration"
start track "$TRACK" --domain "$DOMAIN" "$@" \
  --set "calibration.files=[$C/nir.yaml,$C/nir_T_plenoptic.yaml,$C/world_T_nir.yaml]"
wait_for_log track "3D available" 20
score_against_truth "$SECONDS_RUN"
python3 - "$WORK/cmp.json" "$WORK/counters.json" <<'PY' || fail "identities of free markers through the fold"
import json, sys
r, c = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
cand = sum(m["states"].get("MARKER_CANDIDATE", 0) for m in r["markers"])
print("tissue, circle + fold over all four: %d frames, %d swaps, %d occlusions, recovery at most %s frames, "
      "3D RMS visible %.3f mm; %d candidate marker frames; tracker: %s suspected swaps, %s relabelled, %s confirmed" % (
      r["frames"], r["swaps"], r["occlusions"], r["max_recovery_frames"], r["rms_3d_visible_mm"], cand,
      c.get("tracking.suspected_swaps", 0), c.get("tracking.reidentified", 0), c.get("tracking.identity_confirmed", 0)))
assert r["frames"] >= 120 and r["occlusions"] >= 4, "the fold did not hide every marker: %s" % r
assert r["swaps"] == 0, "identity swaps: %s" % r
# All four come back from under it one by one: the arrangement needs three of them seen (measured: 5-7 frames).
assert r["unrecovered"] == 0 and r["max_recovery_frames"] is not None and r["max_recovery_frames"] <= 12, r
assert int(c.get("tracking.suspected_swaps", 0)) >= 1 and int(c.get("tracking.identity_confirmed", 0)) >= 1, c
PY
echo PASS
