# Free markers on breathing tissue through the bench and the tracker over DDS:
# the four markers of the bench's tissue patch (no layout given) on the
# respiratory-like motion (10 mm peak to peak along the plenoptic axis, 4 s),
# the bench's depth and its true calibration files, scored against the bench's
# truth (tools/compare_truth.py). The markers' layout learned from the depth
# frames (free.pose_z) gives each marker a z in every NIR frame: the fully
# visible 3D RMS must stay within twice the figure in docs/performance.md
# ("Free markers on moving tissue", 0.09 mm on the ideal preset; without the
# learned layout the same run is 1.0 mm), with no swap, and the tracker must
# have made its poses.
source "$(dirname "$0")/lib.sh"
TRACK="$NIRTRACK_BIN/track/nirtrack-track"
SECONDS_RUN=${NIRTRACK_FREE_SECONDS:-10}
LIMIT_MM=${NIRTRACK_FREE_LIMIT_MM:-0.18}
start sim "$SIM" --preset ideal --domain "$DOMAIN" --output-dir "$WORK/bench" --set 'sim.gige_cameras=[]' \
  --set sim.publish_frames=true --set sim.oracle_depth=true --set scenario.seed=2 --set scene.kind=tissue \
  --set motion.path=breathing --set motion.periodic_amplitude_mm=10 --set motion.breathing_period_s=4 --duration $((SECONDS_RUN + 8))
wait_for_log sim "bench running"
C="$WORK/bench/calibration"
start track "$TRACK" --domain "$DOMAIN" "$@" \
  --set "calibration.files=[$C/nir.yaml,$C/nir_T_plenoptic.yaml,$C/world_T_nir.yaml]"
wait_for_log track "3D available" 20
sleep 2  # the layout's first depth frames (min_samples 3 at 5 Hz), out of the score
score_against_truth "$SECONDS_RUN"
python3 - "$WORK/cmp.json" "$WORK/counters.json" "$LIMIT_MM" <<'PY' || fail "free markers on breathing tissue"
import json, sys
r, c, limit = json.load(open(sys.argv[1])), json.load(open(sys.argv[2])), float(sys.argv[3])
z = [m["mean_z_error_mm"] for m in r["markers"]]
print("tissue, breathing: %d frames, %d swaps, 3D RMS visible %.3f mm (limit %.2f), mean z error per marker %s; "
      "tracker: %s free poses fused, %s layout updates" % (
      r["frames"], r["swaps"], r["rms_3d_visible_mm"], limit, " ".join("%+.3f" % v for v in z),
      c.get("free.pose_z", 0), c.get("free.layout_updates", 0)))
assert r["frames"] >= 150 and len(r["markers"]) == 4, "not the four markers over the run: %s" % r
assert r["swaps"] == 0, "identity swaps: %s" % r
assert r["rms_3d_visible_mm"] <= limit, "3D RMS %.3f mm > %.2f mm" % (r["rms_3d_visible_mm"], limit)
assert int(c.get("free.pose_z", 0)) >= 4 * 150 and int(c.get("free.layout_updates", 0)) >= 20, c
PY
echo PASS
