# nirtrack-capture on a camera whose ranges are not ours: Aravis's own fake
# GigE Vision camera (arv-fake-gv-camera-0.8; its gain range is [0, 10], so
# the paper's gain 40 is out of it). With nothing configured the capture
# streams with the camera's current exposure and gain; an explicit value out
# of the camera's range is a clear error (feature, value and range named,
# exit 1), and one in range is applied.
source "$(dirname "$0")/lib.sh"
ensure_bench_network
FAKE=$(command -v arv-fake-gv-camera-0.8 || true)
[[ -n "$FAKE" ]] || { echo "SKIP: no arv-fake-gv-camera-0.8 (aravis-tools)"; exit 77; }
ADDR=127.0.0.15
start fake "$FAKE" -i "$ADDR" -s DEFAULTS1
for i in $(seq 50); do arv-tool-0.8 -a "$ADDR" control GainRaw >/dev/null 2>&1 && break; sleep 0.1; done
camera_value() {  # camera_value FEATURE: what the camera reports
  arv-tool-0.8 -a "$ADDR" control "$1" | awk -F'= ' '{print $2}' | awk '{print $1}'
}
exposure0=$(camera_value ExposureTimeAbs)
gain0=$(camera_value GainRaw)
[[ -n "$exposure0" && -n "$gain0" ]] || fail "cannot read the fake camera's exposure and gain"
echo "the fake camera has exposure $exposure0 us and gain $gain0"

# 1. Nothing configured: streams, with the camera's own values.
start cap "$CAPTURE" --domain "$DOMAIN" --camera "$ADDR" --set camera.frame_rate_hz=10 --set camera.width_px=256 \
  --set camera.height_px=128
wait_for_log cap "streaming from" 15
"$CLI" echo nir/image --domain "$DOMAIN" --count 3 --json --timeout 10 >"$WORK/frames.jsonl" || fail "no frames with the camera's defaults"
python3 - "$WORK/frames.jsonl" "$exposure0" "$gain0" <<'PY' || fail "frames do not carry the camera's exposure and gain"
import json, sys
exposure, gain = float(sys.argv[2]), float(sys.argv[3])
for line in open(sys.argv[1]):
    f = json.loads(line)
    assert abs(f["exposure_us"] - exposure) < 1e-3 and abs(f["gain"] - gain) < 1e-3, (f["exposure_us"], f["gain"])
print("frames at the camera's exposure %g us and gain %g" % (exposure, gain))
PY
kill -INT "$PID_cap"; wait "$PID_cap" || fail "capture exit status"

# 2. An explicit gain outside the camera's range: exit 1, the feature, value and range named.
rc=0
"$CAPTURE" --domain "$DOMAIN" --camera "$ADDR" --gain 40 >"$WORK/bad_gain.log" 2>&1 || rc=$?
[[ $rc == 1 ]] || fail "gain 40 on a [0, 10] camera: exit $rc, expected 1: $(tail -3 "$WORK/bad_gain.log")"
grep -q "Gain 40 is outside" "$WORK/bad_gain.log" || fail "no clear gain error: $(tail -3 "$WORK/bad_gain.log")"
grep -q "\[0, 10\]" "$WORK/bad_gain.log" || fail "the gain error does not give the range: $(tail -3 "$WORK/bad_gain.log")"
rc=0
"$CAPTURE" --domain "$DOMAIN" --camera "$ADDR" --exposure 5 >"$WORK/bad_exposure.log" 2>&1 || rc=$?
[[ $rc == 1 ]] && grep -q "ExposureTime 5 us is outside \[10, " "$WORK/bad_exposure.log" ||
  fail "exposure 5 us on a camera whose least is 10 us: exit $rc: $(tail -3 "$WORK/bad_exposure.log")"
[[ $(camera_value GainRaw) == "$gain0" ]] || fail "a refused configuration changed the camera's gain"

# 3. An explicit value in range is applied.
start cap2 "$CAPTURE" --domain "$DOMAIN" --camera "$ADDR" --gain 3 --exposure 8000 --set camera.frame_rate_hz=10 \
  --set camera.width_px=256 --set camera.height_px=128
wait_for_log cap2 "streaming from" 15
grep -Eq "exposure 8000(\.0+)? us, gain 3(\.0+)?" "$WORK/cap2.log" || fail "configured values not applied: $(grep streaming "$WORK/cap2.log")"
"$CLI" echo nir/image --domain "$DOMAIN" --count 2 --json --timeout 10 >"$WORK/set.jsonl" || fail "no frames with set values"
python3 -c "
import json, sys
for l in open(sys.argv[1]):
    f = json.loads(l)
    assert f['exposure_us'] == 8000.0 and f['gain'] == 3.0, (f['exposure_us'], f['gain'])
" "$WORK/set.jsonl" || fail "frames do not carry the configured values"
echo PASS
