# The first version of nirtrack-depth in the pipeline: the bench publishes raw
# plenoptic and NIR frames on DDS, nirtrack-depth (targeted mode, from the
# tracker's depth requests) computes depth from the raw micro-images only,
# and nirtrack-track fuses it: depth at the plenoptic rate, markers with 3D.
# The depth around the markers lies on the fixture's plate (its median within
# 0.5 mm, 80 % of it within 2 mm), and the markers within 0.6 mm of the truth.
# Bad input: a description file that does not match the raw frames gets
# every frame rejected and counted, and the service keeps running.
source "$(dirname "$0")/lib.sh"
TRACK="$NIRTRACK_BIN/track/nirtrack-track"
DEPTH="$NIRTRACK_BIN/depth/nirtrack-depth"
start sim "$SIM" --domain "$DOMAIN" --output-dir "$WORK/bench" --set 'sim.gige_cameras=[]' --set sim.publish_frames=true \
  --set motion.path=static
wait_for_log sim "bench running"
start depth "$DEPTH" --domain "$DOMAIN" --mode targeted
wait_for_log depth "camera description from plenoptic/description"
B="$WORK/bench/calibration"
start track "$TRACK" --domain "$DOMAIN" --set "calibration.files=[$B/nir.yaml,$B/nir_T_plenoptic.yaml,$B/world_T_nir.yaml]"
wait_for_log track "3D available" 20
"$CLI" echo plenoptic/depth --domain "$DOMAIN" --json --full --count 8 --timeout 10 >"$WORK/depth.jsonl" || fail "no depth frames"
"$CLI" echo tracking/markers --domain "$DOMAIN" --json --count 40 --timeout 10 >"$WORK/markers.jsonl" &
m=$!
"$CLI" echo sim/ground_truth --domain "$DOMAIN" --json --count 40 --timeout 10 >"$WORK/truth.jsonl" &
t=$!
wait $m || fail "no markers"
wait $t || fail "no truth"
python3 - "$WORK/depth.jsonl" "$WORK/markers.jsonl" "$WORK/truth.jsonl" <<'PY' || fail "depth in the pipeline"
import json, math, statistics, sys
depth = [json.loads(l) for l in open(sys.argv[1])]
for d in depth:
    assert d["targeted"], {k: v for k, v in d.items() if not isinstance(v, list)}
    assert d["targeted"] and d["header"]["frame_id"] == "plenoptic"
    assert len(d["depth_mm"]) == d["width_px"] * d["height_px"]
stamps = [d["header"]["stamp_ns"] for d in depth]
# raw frames' exposure stamps (on the 200 ms grid); a loaded machine may drop some (drop-oldest queue)
assert all(b > a and (b - a) % 200_000_000 == 0 for a, b in zip(stamps, stamps[1:])), stamps
valid = [z for d in depth[-1:] for z in d["depth_mm"] if z is not None and not (isinstance(z, float) and math.isnan(z))]
assert len(valid) > 500, len(valid)      # around the 4 markers
# The fixture's plate, where the markers sit, in the plenoptic frame (the truth, read by this test only).
truth = json.loads(open(sys.argv[3]).read().splitlines()[-1])
plate = statistics.mean(m["position_plenoptic_mm"]["z"] for m in truth["markers"])
median = statistics.median(valid)
print("depth around the markers: median %.2f mm, the markers' plate %.2f mm; %.1f %% within 2 mm of it"
      % (median, plate, 100.0 * sum(abs(z - plate) < 2.0 for z in valid) / len(valid)))
assert abs(median - plate) < 0.5, (median, plate)                      # measured 0.03 mm
assert sum(abs(z - plate) < 2.0 for z in valid) > 0.8 * len(valid), plate  # measured 96 %
arrays = [json.loads(l) for l in open(sys.argv[2])]
last = arrays[-1]
assert last["depth_available"], last
assert all(m["depth_source"] in ("DEPTH_HYBRID", "DEPTH_FULL_3D") for m in last["markers"]), last["markers"]
print("depth frames ok:", len(depth), "valid pixels", len(valid))
PY
python3 "$(dirname "$0")/../../tools/compare_truth.py" "$WORK/markers.jsonl" "$WORK/truth.jsonl" --json >"$WORK/report.json" || fail "compare"
python3 - "$WORK/report.json" <<'PY' || fail "3D accuracy with computed depth"
import json, sys
r = json.load(open(sys.argv[1]))
print("3D RMS with nirtrack-depth: %.2f mm" % r["rms_3d_mm"])
assert r["swaps"] == 0 and r["rms_3d_mm"] < 0.6, r["rms_3d_mm"]   # measured 0.24 mm (realistic, static)
PY
# A description that does not match the frames: rejected and counted.
sed 's/^sensor_width_px: .*/sensor_width_px: 2000/' "$WORK/bench/plenoptic_description.yaml" >"$WORK/wrong.yaml"
start bad "$DEPTH" --domain "$DOMAIN" --instance depth-bad --description "$WORK/wrong.yaml" --set depth.raw_topic=plenoptic/raw
wait_for_log bad "does not match the description" 15
counters depth-bad >"$WORK/counters.json" || fail "depth-bad not in status"
python3 - "$WORK/counters.json" <<'PY' || fail "rejections not counted"
import json, sys
c = json.load(open(sys.argv[1]))
assert c.get("frames.rejected", 0) >= 1 and c.get("frames.processed", 0) == 0, c
PY
kill -0 "$PID_bad" || fail "nirtrack-depth died on bad frames"
echo PASS
