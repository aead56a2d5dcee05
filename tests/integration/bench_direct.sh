# The bench without the GigE path: frames straight on nir/image (20 Hz) and
# plenoptic/raw (5 Hz), references at 100 Hz (robot) and 60 Hz (optical
# tracker, which sees nothing through blood), the durable plenoptic
# description, and a clean stop on SIGINT.
source "$(dirname "$0")/lib.sh"
start sim "$SIM" --domain "$DOMAIN" --output-dir "$WORK/bench" --set 'sim.gige_cameras=[]' \
  --set sim.publish_frames=true --occlusion blood --duration 60
sleep 2
"$CLI" echo sim/optical_tracker --domain "$DOMAIN" --count 1 --timeout 10 --json >"$WORK/tracker.json"
grep -q '"visible":false' "$WORK/tracker.json" || fail "optical tracker sees through blood"
"$CLI" echo plenoptic/description --domain "$DOMAIN" --count 1 --timeout 10 --json >"$WORK/desc.json"
grep -q '"micro_image_pitch_px":11.655' "$WORK/desc.json" || fail "plenoptic/description"
"$CLI" echo nir/image --domain "$DOMAIN" --count 1 --timeout 10 --json >"$WORK/img.json"
grep -q '"width_px":2048,"height_px":1088,"encoding":"mono8"' "$WORK/img.json" || fail "nir/image"
for spec in "nir/image 20" "plenoptic/raw 5" "sim/robot 100" "sim/optical_tracker 60"; do
  set -- $spec
  "$CLI" hz "$1" --domain "$DOMAIN" --duration 2 --json >"$WORK/hz.jsonl" || fail "hz $1"
  python3 -c "
import json,sys
d=json.loads(open(sys.argv[1]).read().splitlines()[-1]); want=float(sys.argv[2])
print(sys.argv[3], round(d['rate_hz'],2), 'Hz')
assert abs(d['rate_hz']-want) < 0.1*want, d" "$WORK/hz.jsonl" "$2" "$1" || fail "$1 rate"
done
kill -INT "$PID_sim"
wait "$PID_sim" || fail "bench did not stop cleanly"
# With clock.duration_s the bench stops by itself, exit 0.
timeout 30 "$SIM" --domain "$DOMAIN" --output-dir "$WORK/bench2" --set 'sim.gige_cameras=[]' --duration 2 \
  >"$WORK/short.log" 2>&1 || fail "bench with --duration 2 did not end cleanly"
echo PASS
