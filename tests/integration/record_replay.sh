# A recording of a bench run, replayed into a fresh tracker, gives the same
# markers as the live run. Live: bench (NIR frames, depth), tracker and
# recorder as separate processes. Replay: the recorded frames, depth and
# description -- not the markers -- go to a new tracker on another domain,
# whose markers a second recorder keeps. Both marker streams are read back
# with @mcap/core and compared frame by frame (tools/compare_markers.py).
# The recorder starts before the live tracker, so the replay starts where the
# live tracker did (--start: the NIR frame of its first markers), with the
# description that held there (replay gives a state topic's last sample
# before the start first; one recorded after the start is replayed in its place, as the live
# tracker got it). Both trackers then start on the same frame with
# the same history: the same ids, the same background model
# (blob.background_model, on), the same 2D measurement in every frame. 3D is
# identical once the filters have settled: which NIR frame first sees a depth
# frame depends on arrival order, which the live tracker and the recorder see
# a few ms apart, so the first seconds may differ by a fraction of a
# millimetre, and the free markers' learned layout and depth offsets
# (free.pose_z), which a depth frame updates when it arrives, by a few
# hundredths later on (docs/recording.md, "Replaying"). A tracker that skips
# a frame (a busy one does) has another history from there on: the streams
# are identical up to the first frame either skipped, and close after it.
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
# The recorder first, so it sees every frame the tracker sees.
start rec "$RECORD" --domain "$LIVE" --out "$WORK/live.mcap" \
  --set 'record.topics=[nir/image,plenoptic/depth,plenoptic/description,tracking/markers,tracking/commands]'
wait_for_log rec "recording 5 topics"
start track "$TRACK" --domain "$LIVE" --set "$CAL"
wait_for_log track "3D available" 20
sleep 8
kill -INT "$PID_track"; wait "$PID_track" || fail "live tracker did not stop cleanly"
sleep 0.5
kill -INT "$PID_rec"; wait "$PID_rec" || fail "recorder did not stop cleanly"
kill -INT "$PID_sim"; wait "$PID_sim" || true

start track2 "$TRACK" --domain "$REPLAYED" --instance track-replayed --set "$CAL"
start rec2 "$RECORD" --domain "$REPLAYED" --instance rec-replayed --out "$WORK/replayed.mcap" \
  --set 'record.topics=[tracking/markers]'
wait_for_log rec2 "recording 1 topics"
# Where the live tracker started: the log time of the NIR frame of its first
# markers, from the file's first message.
for t in nir/image/meta plenoptic/description plenoptic/depth tracking/markers; do
  node "$JS_TOOLS/mcap_dump.mjs" "$WORK/live.mcap" "$t" >"$WORK/live-$(echo "$t" | tr / _).jsonl" || fail "dump $t"
done
START=$(python3 - "$WORK" <<'PY'
import glob, json, sys
w = sys.argv[1]
rows = {f: [json.loads(l) for l in open(f) if l.strip()] for f in glob.glob(w + "/live-*.jsonl")}
first = min(int(r["log_time"]) for rs in rows.values() for r in rs)
stamp = rows[w + "/live-tracking_markers.jsonl"][0]["message"]["header"]["stamp_ns"]
frame = [int(r["log_time"]) for r in rows[w + "/live-nir_image_meta.jsonl"] if r["message"]["header"]["stamp_ns"] == stamp]
assert frame, f"no recorded NIR frame stamped {stamp}"
start = (frame[0] - first) * 1e-9 - 0.001   # 1 ms before it (frames are 50 ms apart)
desc = [int(r["log_time"]) for r in rows[w + "/live-plenoptic_description.jsonl"]]
# Whether the recorder had the description before that frame (else it is replayed in its place).
print(f"{start:.6f} {int(bool(desc) and (desc[0] - first) * 1e-9 < start)}")
PY
) || fail "where the live tracker started"
read -r START DESC_BEFORE <<<"$START"
echo "replaying from $START s (the live tracker's first frame)"
"$REPLAY" --domain "$REPLAYED" "$WORK/live.mcap" --exclude '[tracking/markers]' --start "$START" \
  --set 'replay.wait_for_readers=[nir/image,plenoptic/depth]' >"$WORK/replay.log" 2>&1 || fail "replay"
grep -q "0 did not decode, 0 refused" "$WORK/replay.log" || fail "replay: $(tail -1 "$WORK/replay.log")"
if [[ $DESC_BEFORE == 1 ]]; then
  grep -q "(1 of them the state before the start)" "$WORK/replay.log" || fail "replay did not give the description first: $(tail -1 "$WORK/replay.log")"
else
  grep -q "(0 of them the state before the start)" "$WORK/replay.log" || fail "replay gave a state before the start that was recorded after it: $(tail -1 "$WORK/replay.log")"
fi
sleep 1
kill -INT "$PID_track2"; wait "$PID_track2" || fail "replayed tracker did not stop cleanly"
sleep 0.5
kill -INT "$PID_rec2"; wait "$PID_rec2" || fail "second recorder did not stop cleanly"

node "$JS_TOOLS/mcap_dump.mjs" "$WORK/live.mcap" tracking/markers >"$WORK/live.jsonl" || fail "dump live"
node "$JS_TOOLS/mcap_dump.mjs" "$WORK/replayed.mcap" tracking/markers >"$WORK/replayed.jsonl" || fail "dump replayed"
# A tracker that skips a frame (its image reader keeps the latest only, so a
# busy one skips) predicts the next from another history: from there on the
# 2D measurement may differ by a fraction of a pixel. So: identical up to the
# first frame either tracker skipped, close after it.
CMP="$(dirname "$0")/../../tools/compare_markers.py"
UNTIL=$(python3 - "$WORK" <<'PY'
import json, sys
w = sys.argv[1]
nir = sorted(int(json.loads(l)["message"]["header"]["stamp_ns"]) for l in open(w + "/live-nir_image_meta.jsonl") if l.strip())
skips = []
for name in ("live", "replayed"):
    got = {int(json.loads(l)["message"]["header"]["stamp_ns"]) for l in open(f"{w}/{name}.jsonl") if l.strip()}
    miss = [s for s in nir if min(got) < s < max(got) and s not in got]
    print(f"{name}: {len(got)} frames, skipped {len(miss)}", file=sys.stderr)
    skips += miss
print(min(skips) if skips else nir[-1] + 1)
PY
) || fail "which frames the trackers skipped"
python3 "$CMP" "$WORK/live.jsonl" "$WORK/replayed.jsonl" >"$WORK/cmp.json"
python3 "$CMP" "$WORK/live.jsonl" "$WORK/replayed.jsonl" --until "$UNTIL" >"$WORK/cmp-same.json"
cat "$WORK/cmp.json" "$WORK/cmp-same.json"
python3 - "$WORK/cmp.json" "$WORK/cmp-same.json" <<'PY' || fail "replayed markers differ from the live ones"
import json, sys
r = json.load(open(sys.argv[1]))
assert r["frames_a"] >= 100, r                      # 8 s at 20 Hz, live (fewer when the bench is loaded)
assert r["markers_compared"] >= 4 * (r["frames_common"] - 2), r   # the fixture's four, from the first frames
assert r["frames_common"] >= r["frames_a"] - 2, r   # every live frame tracked again
assert r["markers_compared"] >= 3 * r["frames_common"], r
assert r["markers_3d_compared"] > r["markers_compared"] * 0.8, r
assert r["id_mismatch_frames"] <= 3 and r["max_uv_diff_px"] < 0.5 and r["max_xyz_diff_mm"] < 1.0, r
# Up to the first skipped frame: the same first frame and history give the same ids and the same
# 2D measurement in every frame.
q = json.load(open(sys.argv[2]))
assert q["frames_common"] >= 40, q                  # at least 2 s before any skip
assert q["id_mismatch_frames"] == 0, q
assert q["max_uv_diff_px"] < 1e-6, q
assert q["state_diffs"] == 0 and q["depth_source_diff_frames_settled"] == 0, q   # only at the start
# Settled: < 0.01 mm but for the free markers' learned layout and depth offsets, which a depth frame
# updates when it arrives (measured 0.038 mm where the two trackers saw one on either side of a frame).
assert q["max_xyz_diff_mm"] < 1.0 and q["max_xyz_diff_mm_settled"] < 0.1, q
PY
echo PASS
