# A recording of a bench run, replayed into a fresh tracker, gives the same
# markers as the live run. Live: bench (NIR frames, depth), tracker and
# recorder as separate processes. Replay: the recorded frames, depth and
# description -- not the markers -- go to a new tracker on another domain,
# whose markers a second recorder keeps. Both marker streams are read back
# with @mcap/core and compared frame by frame (tools/compare_markers.py).
# The 2D measurements are identical in every frame. 3D is identical once the
# filters have settled: which NIR frame first sees a depth frame depends on
# arrival order, which the live tracker and the recorder see a few ms apart,
# so the first seconds may differ by a fraction of a millimetre, and the free
# markers' learned layout and depth offsets (free.pose_z), which a depth frame
# updates when it arrives, by a few hundredths later on (docs/recording.md,
# "Replaying"). Both trackers run without the background
# model (blob.background_model): with it a centre depends on the frames the
# tracker saw before, and the replayed tracker also sees the frames recorded
# before the live one started (centres then differ by ~0.01 px). The replayed
# tracker starts on earlier frames, so it may number the same free markers
# otherwise (two blobs of a row 0.3 px apart in v: which is 0 is arbitrary);
# the ids are matched once, on the first common frame, by position
# (compare_markers.py --match-ids), and must then agree in every frame.
source "$(dirname "$0")/lib.sh"
need_js_tools
TRACK="$NIRTRACK_BIN/track/nirtrack-track"
LIVE=$DOMAIN
REPLAYED=$((DOMAIN + 1))
start sim "$SIM" --domain "$LIVE" --output-dir "$WORK/bench" --set 'sim.gige_cameras=[]' \
  --set sim.publish_frames=true --set sim.oracle_depth=true --duration 60
wait_for_log sim "bench running"
C="$WORK/bench/calibration"
CAL="calibration.files=[$C/nir.yaml,$C/nir_T_plenoptic.yaml,$C/world_T_nir.yaml]"
NO_MODEL="blob.background_model=false"
# The recorder first, so it sees every frame the tracker sees.
start rec "$RECORD" --domain "$LIVE" --out "$WORK/live.mcap" \
  --set 'record.topics=[nir/image,plenoptic/depth,plenoptic/description,tracking/markers,tracking/commands]'
wait_for_log rec "recording 5 topics"
start track "$TRACK" --domain "$LIVE" --set "$CAL" --set "$NO_MODEL"
wait_for_log track "3D available" 20
sleep 8
kill -INT "$PID_track"; wait "$PID_track" || fail "live tracker did not stop cleanly"
sleep 0.5
kill -INT "$PID_rec"; wait "$PID_rec" || fail "recorder did not stop cleanly"
kill -INT "$PID_sim"; wait "$PID_sim" || true

start track2 "$TRACK" --domain "$REPLAYED" --instance track-replayed --set "$CAL" --set "$NO_MODEL"
start rec2 "$RECORD" --domain "$REPLAYED" --instance rec-replayed --out "$WORK/replayed.mcap" \
  --set 'record.topics=[tracking/markers]'
wait_for_log rec2 "recording 1 topics"
"$REPLAY" --domain "$REPLAYED" "$WORK/live.mcap" --exclude '[tracking/markers]' \
  --set 'replay.wait_for_readers=[nir/image,plenoptic/depth]' >"$WORK/replay.log" 2>&1 || fail "replay"
grep -q "0 did not decode, 0 refused" "$WORK/replay.log" || fail "replay: $(tail -1 "$WORK/replay.log")"
sleep 1
kill -INT "$PID_track2"; wait "$PID_track2" || fail "replayed tracker did not stop cleanly"
sleep 0.5
kill -INT "$PID_rec2"; wait "$PID_rec2" || fail "second recorder did not stop cleanly"

node "$JS_TOOLS/mcap_dump.mjs" "$WORK/live.mcap" tracking/markers >"$WORK/live.jsonl" || fail "dump live"
node "$JS_TOOLS/mcap_dump.mjs" "$WORK/replayed.mcap" tracking/markers >"$WORK/replayed.jsonl" || fail "dump replayed"
python3 "$(dirname "$0")/../../tools/compare_markers.py" "$WORK/live.jsonl" "$WORK/replayed.jsonl" --match-ids >"$WORK/cmp.json"
cat "$WORK/cmp.json"
python3 - "$WORK/cmp.json" <<'PY' || fail "replayed markers differ from the live ones"
import json, sys
r = json.load(open(sys.argv[1]))
assert r["frames_a"] >= 120, r                      # 8 s at 20 Hz, live
assert len(r["id_map"]) >= 4, r                     # every marker of the first common frame matched
assert r["frames_common"] >= r["frames_a"] - 2, r   # every live frame tracked again
assert r["id_mismatch_frames"] <= 2, r              # at most the very first frames
assert r["markers_compared"] >= 3 * r["frames_common"], r
assert r["max_uv_diff_px"] < 1e-6, r                # the same 2D measurement
assert r["state_diffs"] == 0 and r["depth_source_diff_frames_settled"] == 0, r   # only at the start
assert r["markers_3d_compared"] > r["markers_compared"] * 0.8, r
# Settled: < 0.01 mm but for the free markers' learned layout and depth offsets, which a depth frame
# updates when it arrives (measured 0.038 mm where the two trackers saw one on either side of a frame).
assert r["max_xyz_diff_mm"] < 1.0 and r["max_xyz_diff_mm_settled"] < 0.1, r
PY
echo PASS
