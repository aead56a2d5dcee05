# Identities of free markers under an instrument shaft on the realistic bench: the shaft (16.8 mm
# above the tissue, 28.6 mm/s, 28 deg) crosses the tissue patch's four markers while the patch
# moves with breathing, through the bench and the tracker over DDS (the bench's depth, its true
# calibration files), scored against the bench's truth (tools/compare_truth.py). Wet tissue
# glints there; a hidden marker that took a glint 100 px away let a neighbour take its blob, and
# the four identities shifted by one for the rest of the run (372 swap frames, 7.2 mm 3D RMS).
# The plenoptic camera, from its own viewpoint, sees the shaft over a marker for frames after the
# NIR camera sees it again: that depth must not become the marker's. The same run without the
# shaft: 0.33 mm.
source "$(dirname "$0")/lib.sh"
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
TRACK="$NIRTRACK_BIN/track/nirtrack-track"
SECONDS_RUN=12
start sim "$SIM" --preset realistic --domain "$DOMAIN" --config "$ROOT/deploy/scenarios/breathing.yaml" \
  --output-dir "$WORK/bench" --set 'sim.gige_cameras=[]' --set sim.publish_frames=true --set sim.oracle_depth=true \
  --set scenario.seed=1 --set scene.kind=tissue --set occlusion.kind=tool_pass --set occlusion.tool_pass_start_s=5.965 \
  --set occlusion.tool_pass_speed_mm_s=28.623 --set occlusion.tool_pass_angle_deg=28.237 \
  --set occlusion.tool_pass_height_mm=16.778 --duration $((SECONDS_RUN + 6))
wait_for_log sim "bench running" 30
C="$WORK/bench/calibration"
start track "$TRACK" --domain "$DOMAIN" "$@" \
  --set "calibration.files=[$C/nir.yaml,$C/nir_T_plenoptic.yaml,$C/world_T_nir.yaml]"
wait_for_log track "3D available" 30
# The realistic bench's first depth frames start the filters in the first second or two.
score_against_truth "$SECONDS_RUN" 2
python3 - "$WORK/cmp.json" "$WORK/counters.json" <<'PY' || fail "identities of free markers under the shaft"
import json, sys
r, c = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
print("realistic tissue, breathing + shaft: %d frames, %d swaps, %d occlusions, recovery at most %s frames, "
      "3D RMS visible %.3f mm, 3 frames after full visibility %.3f mm; tracker: %s depth frames of the cover" % (
      r["frames"], r["swaps"], r["occlusions"], r["max_recovery_frames"], r["rms_3d_visible_mm"],
      r["rms_3d_reappeared_mm"], c.get("depth.marker_covered", 0)))
assert r["frames"] >= 160 and r["occlusions"] >= 3, "the shaft did not hide the markers: %s" % r
assert r["swaps"] == 0, "identity swaps: %s" % r
assert r["unrecovered"] == 0 and r["max_recovery_frames"] is not None and r["max_recovery_frames"] <= 3, r
# Measured 0.35 mm (0.33 without the shaft); 7.2 with the identities shifted.
assert r["rms_3d_visible_mm"] <= 0.6, r
PY
echo PASS
