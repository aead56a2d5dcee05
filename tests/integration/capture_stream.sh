# nirtrack-capture against the bench's GigE Vision NIR camera: frames of the
# right size, format, seq and stamps (exposure middle on the 50 ms grid); a
# camera/control command changes exposure and the image intensity; Mono16 and
# a region from the config; every frame published (0 lost).
source "$(dirname "$0")/lib.sh"
ensure_bench_network
start sim "$SIM" --domain "$DOMAIN" --output-dir "$WORK/bench" --set 'sim.gige_cameras=[nir]' \
  --set sim.nir_address=127.0.0.8 --set sim.nir_serial=C8
wait_for_log sim "bench running"
start cap "$CAPTURE" --domain "$DOMAIN" --camera 127.0.0.8 --set camera.width_px=512 --set camera.height_px=256 \
  --set camera.offset_x_px=768 --set camera.offset_y_px=416
wait_for_log cap "streaming from"
"$CLI" echo nir/image --domain "$DOMAIN" --count 5 --json --full --timeout 10 >"$WORK/before.jsonl" || fail "no frames"
"$CLI" control nir --domain "$DOMAIN" --exposure 25000 >/dev/null || fail "control command"
wait_for_log cap "exposure 25000"
sleep 0.3
"$CLI" echo nir/image --domain "$DOMAIN" --count 3 --json --full --timeout 10 >"$WORK/after.jsonl" || fail "no frames after"
python3 - "$WORK/before.jsonl" "$WORK/after.jsonl" <<'PY' || fail "frames wrong"
import json, sys
before = [json.loads(l) for l in open(sys.argv[1])]
after = [json.loads(l) for l in open(sys.argv[2])]
for f in before:
    assert (f["width_px"], f["height_px"], f["encoding"], f["step_bytes"]) == (512, 256, "mono8", 512), f["width_px"]
    assert len(f["data"]) == 512 * 256
    assert f["camera"] == "nir" and f["header"]["frame_id"] == "nir"
    assert f["exposure_us"] == 50000.0 and f["gain"] == 40.0
    assert (f["header"]["stamp_ns"] + 25_000_000) % 50_000_000 == 0, f["header"]["stamp_ns"]  # exposure middle (ends on the grid)
seqs = [f["header"]["seq"] for f in before]
assert seqs == list(range(seqs[0], seqs[0] + 5)), seqs
# Consecutive frames are 50 ms apart. A frame the bench could not render in
# time on a loaded host is skipped on the camera's side (sim counter
# nir.frames_skipped), so a gap must be a whole number of periods, and the
# stamps must advance exactly as the camera's own device stamps do.
stamps = [f["header"]["stamp_ns"] for f in before]
device = [f["device_stamp_ns"] for f in before]
gaps = [b - a for a, b in zip(stamps, stamps[1:])]
assert all(g > 0 and g % 50_000_000 == 0 for g in gaps), stamps
assert gaps == [b - a for a, b in zip(device, device[1:])], (stamps, device)
assert sum(g == 50_000_000 for g in gaps) >= 1, stamps
mean = lambda f: sum(f["data"]) / len(f["data"])
m0, m1 = mean(before[-1]), mean(after[-1])
assert after[-1]["exposure_us"] == 25000.0
assert (after[-1]["header"]["stamp_ns"] + 12_500_000) % 50_000_000 == 0   # middle of the shorter exposure
print("mean intensity at 50 ms %.2f, at 25 ms %.2f" % (m0, m1))
assert 0.4 < m1 / m0 < 0.6, (m0, m1)
PY
# An out-of-range command is rejected with the feature named; streaming goes on.
"$CLI" control nir --domain "$DOMAIN" --exposure 5000000 >/dev/null || fail "control command"
wait_for_log cap "ExposureTime 5e+06 us is outside"
"$CLI" echo nir/image --domain "$DOMAIN" --count 1 --json --timeout 5 >/dev/null || fail "stream stopped after a bad command"
# Loss: a subscriber counts every seq (20 Hz for 4 s).
"$PROBE" --mode subscribe --domain "$DOMAIN" --instance counter --count 80 --set probe.marker_rate_hz=0 \
  --set probe.check_pixels=false --report "$WORK/count.json" >"$WORK/probe.log" 2>&1 || fail "subscriber"
[[ $(json "$WORK/count.json" 'd["images"]["lost"]') == 0 ]] || fail "frames lost"
kill -INT "$PID_cap"; wait "$PID_cap" || fail "capture did not stop cleanly"
# Mono16 from the config.
start cap16 "$CAPTURE" --domain "$DOMAIN" --camera C8 --set camera.pixel_format=Mono16
wait_for_log cap16 "streaming from"
"$CLI" echo nir/image --domain "$DOMAIN" --count 1 --json --timeout 10 >"$WORK/m16.json" || fail "no Mono16 frame"
grep -q '"width_px":2048,"height_px":1088,"encoding":"mono16","step_bytes":4096' "$WORK/m16.json" || fail "Mono16 frame"
echo PASS
