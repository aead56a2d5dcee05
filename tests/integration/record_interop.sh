# The recorder on a live bench (sim with frames, depth and references; the
# tracker), every topic: the files are read by an independent reader,
# Foxglove's @mcap/core -- indexed (summary CRC, chunk and message indexes,
# chunk CRCs) and streaming -- and every message decodes with the protobuf
# descriptors stored in the file. Also: lz4 (zstd is the default), rotation by size (each file
# valid and starting with the state topics), and `nirtrack-record info`.
source "$(dirname "$0")/lib.sh"
need_js_tools
TRACK="$NIRTRACK_BIN/track/nirtrack-track"
start sim "$SIM" --domain "$DOMAIN" --output-dir "$WORK/bench" --set 'sim.gige_cameras=[]' \
  --set sim.publish_frames=true --set sim.oracle_depth=true --duration 60
wait_for_log sim "bench running"
C="$WORK/bench/calibration"
start track "$TRACK" --domain "$DOMAIN" --set "calibration.files=[$C/nir.yaml,$C/nir_T_plenoptic.yaml,$C/world_T_nir.yaml]"
wait_for_log track "3D available" 20
# One after the other: participants that start at the same instant on a loaded host can race
# for Fast DDS's shared-memory ports (eProsima/Fast-DDS#6117); one then never receives, and the
# reliable NIR writer's writes fail once its segment is full of frames for it (seen twice).
start rec "$RECORD" --domain "$DOMAIN" --out "$WORK/all.mcap" --set record.stats_file="$WORK/stats.json"
wait_for_log rec "recording 19 topics"
start lz4 "$RECORD" --domain "$DOMAIN" --instance rec-lz4 --out "$WORK/l.mcap" --compression lz4 \
  --set 'record.topics=[nir/image,plenoptic/description,tracking/markers]'
wait_for_log lz4 "recording 3 topics"
start split "$RECORD" --domain "$DOMAIN" --instance rec-split --directory "$WORK/split" --set record.prefix=part \
  --set record.split_mb=40 --set 'record.topics=[nir/image,plenoptic/description,calibration/camera]'
wait_for_log split "recording 3 topics"
sleep 6
kill -INT "$PID_rec" "$PID_lz4" "$PID_split"
wait "$PID_rec" || fail "recorder did not stop cleanly"
wait "$PID_lz4" || fail "lz4 recorder did not stop cleanly"
wait "$PID_split" || fail "splitting recorder did not stop cleanly"

node "$JS_TOOLS/mcap_check.mjs" "$WORK/all.mcap" >"$WORK/all.json" || fail "@mcap/core cannot read the recording"
"$RECORD" info "$WORK/all.mcap" --json >"$WORK/info.json" || fail "info"
"$RECORD" info "$WORK/all.mcap" >"$WORK/info.txt" || fail "info (text)"
python3 - "$WORK/all.json" "$WORK/info.json" "$WORK/stats.json" <<'PY' || fail "recording content"
import json, sys
js, info, stats = (json.load(open(p)) for p in sys.argv[1:4])
n = js["indexed"]["messages"]
assert n == js["indexed"]["statistics_messages"] == js["stream"]["messages"] == info["messages"], (js["indexed"], js["stream"], info["messages"])
assert js["stream"]["footer"] and js["stream"]["done"]
assert stats["messages_written"] == n and stats["dropped_queue_full"] == 0, stats
assert list(info["compression"]) == ["zstd"], info["compression"]   # the default
t = js["topics"]
want = {"nir/image": "foxglove.RawImage", "nir/image/meta": "nirtrack.pb.Image", "plenoptic/raw": "foxglove.RawImage",
        "plenoptic/depth": "nirtrack.pb.DepthImage", "plenoptic/description": "nirtrack.pb.PlenopticDescription",
        "tracking/markers": "nirtrack.pb.MarkerArray", "tracking/markers/foxglove": "foxglove.PosesInFrame",
        "tracking/depth_requests": "nirtrack.pb.DepthRequest", "sim/robot": "nirtrack.pb.RobotPose",
        "sim/ground_truth": "nirtrack.pb.GroundTruth", "system/status": "nirtrack.pb.ServiceStatus"}
for topic, schema in want.items():
    assert topic in t, (topic, sorted(t))
    assert t[topic]["schema"] == schema, (topic, t[topic]["schema"])
img = t["nir/image"]["first"]
assert (img["width"], img["height"], img["encoding"], img["data_bytes"]) == (2048, 1088, "mono8", 2048 * 1088), img
meta = t["nir/image/meta"]["first"]
assert meta["camera"] == "nir" and meta["exposure_us"] > 0 and meta["data"] == "", meta
# publish_time is the exposure stamp, log_time when the recorder got it
assert t["nir/image"]["first_publish_time"] == meta["header"]["stamp_ns"]
raw = t["plenoptic/raw"]["first"]
assert raw["data_bytes"] == raw["width"] * raw["height"] > 500_000, raw
mk = t["tracking/markers"]["first"]
assert len(mk["markers"]) >= 3, mk
rates = {c["topic"]: c["rate_hz"] for c in info["channels"]}
# a loaded 2-core host runs the bench a little slower than real time (frames skipped, counted)
assert 15 < rates["nir/image"] < 22 and 3.5 < rates["plenoptic/raw"] < 6 and 80 < rates["sim/robot"] < 110, rates
assert stats["topics"]["nir/image"]["received"] == t["nir/image"]["count"], stats["topics"]["nir/image"]
print("all topics:", n, "messages,", len(t), "channels; nir/image", rates["nir/image"], "Hz")
PY
grep -q "nir/image .*foxglove.RawImage" "$WORK/info.txt" || fail "info text lacks the channel table"

node "$JS_TOOLS/mcap_check.mjs" "$WORK/l.mcap" >"$WORK/l.json" || fail "@mcap/core cannot read the lz4 file"
"$RECORD" info "$WORK/l.mcap" --json | python3 -c "
import json,sys; d=json.load(sys.stdin); assert list(d['compression']) == ['lz4'], d['compression']" || fail "lz4 chunks"

ls "$WORK/split"/part-*.mcap >"$WORK/parts.txt"
[[ $(wc -l <"$WORK/parts.txt") -ge 3 ]] || fail "split by size: $(cat "$WORK/parts.txt")"
while read -r f; do
  node "$JS_TOOLS/mcap_check.mjs" "$f" >"$WORK/part.json" || fail "@mcap/core cannot read $f"
  python3 - "$WORK/part.json" <<'PY' || fail "split file $f"
import json, sys
d = json.load(open(sys.argv[1]))
assert d["topics"]["plenoptic/description"]["count"] >= 1, "state missing from a split file"
assert d["topics"]["nir/image"]["count"] >= 1
PY
done <"$WORK/parts.txt"
echo "split into $(wc -l <"$WORK/parts.txt") files"
echo PASS
