# nirtrack-capture against the bench's GigE Vision NIR camera: frames of the
# right size, format, seq and stamps; a camera/control command changes
# exposure and the image intensity; Mono16, Mono12Packed and a region from the config; every
# frame published (0 lost). The camera stamps by its own clock (8 h of uptime,
# 23 ppm fast: the realistic preset) and says PtpStatus Disabled, so the
# capture maps its stamps from the frames' arrival after the 1 GbE transfer.
# Whole frames (18 ms on the link in 8192-byte packets) must land 0-15 ms after
# the exposure middles on the 50 ms grid: the bench sends a frame in one burst
# at the end of its transfer time, and the receiver's work on the burst (4-13 ms
# on this 2-core VM, depending on its load) looks like a later clock.
# A region's frames arrive when the bench has rendered the whole sensor, so
# theirs are not bounded.
source "$(dirname "$0")/lib.sh"
ensure_bench_network
start sim "$SIM" --domain "$DOMAIN" --output-dir "$WORK/bench" --set 'sim.gige_cameras=[nir]' \
  --set sim.nir_address=127.0.0.8 --set sim.nir_serial=C8
wait_for_log sim "bench running"
start cap "$CAPTURE" --domain "$DOMAIN" --camera 127.0.0.8 --set camera.width_px=512 --set camera.height_px=256 \
  --set camera.offset_x_px=768 --set camera.offset_y_px=416
wait_for_log cap "streaming from"
wait_for_log cap "time stamps: the camera's own clock"
sleep 1  # the offset estimate's window fills (it bounds from above: early frames are late)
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
    assert f["device_stamp_ns"] < 40_000 * 10**9, f["device_stamp_ns"]  # the camera's clock: hours since power-up
def off_grid_ms(stamp, half_exposure_ns):  # from the nearest exposure middle on the 50 ms grid
    r = (stamp + half_exposure_ns) % 50_000_000
    return min(r, 50_000_000 - r) / 1e6
seqs = [f["header"]["seq"] for f in before]
assert seqs == list(range(seqs[0], seqs[0] + 5)), seqs
stamps = [f["header"]["stamp_ns"] for f in before]
errors = [off_grid_ms(t, 25_000_000) for t in stamps]
print("a region's mapped stamps from the exposure middles: %s ms (not bounded: render-bound)" % ", ".join("%.2f" % e for e in errors))
# Consecutive frames are 50 ms apart on the camera's clock (23 ppm fast); a frame the bench could not
# render in time on a loaded host is skipped on the camera's side (sim counter nir.frames_skipped), so
# a gap is a whole number of periods.
device = [f["device_stamp_ns"] for f in before]
gaps = [(b - a) / 50_000_000 for a, b in zip(device, device[1:])]
assert all(abs(g - round(g)) < 1e-3 and round(g) >= 1 for g in gaps), device
assert any(round(g) == 1 for g in gaps), device
mean = lambda f: sum(f["data"]) / len(f["data"])
m0, m1 = mean(before[-1]), mean(after[-1])
assert after[-1]["exposure_us"] == 25000.0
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
# Whole frames: the camera's own clock mapped to 0-15 ms late (without the link's transfer time
# in the model, 18 ms more; with the wrong stamp reference, 12.5 ms earlier: early).
start capfull "$CAPTURE" --domain "$DOMAIN" --camera C8 --set camera.packet_size=8192
wait_for_log capfull "time stamps: the camera's own clock"
sleep 2
"$CLI" echo nir/image --domain "$DOMAIN" --count 10 --json --timeout 10 >"$WORK/full.jsonl" || fail "no whole frames"
python3 - "$WORK/full.jsonl" <<'PY' || fail "whole frames' stamps"
import json, sys
frames = [json.loads(l) for l in open(sys.argv[1])]
assert all(f["width_px"] == 2048 and f["height_px"] == 1088 for f in frames)
errors = []
for f in frames:  # the camera keeps the 25 ms exposure set above; > 0: the mapped stamp is late
    r = (f["header"]["stamp_ns"] + int(f["exposure_us"] * 500)) % 50_000_000
    errors.append((r if r < 25_000_000 else r - 50_000_000) / 1e6)
print("whole frames' mapped stamps from the exposure middles: %s ms" % ", ".join("%+.2f" % e for e in errors))
assert all(0 <= e < 15.0 for e in errors), errors
PY
kill -INT "$PID_capfull"; wait "$PID_capfull" || fail "capture did not stop cleanly"
# Mono16 from the config.
start cap16 "$CAPTURE" --domain "$DOMAIN" --camera C8 --set camera.pixel_format=Mono16
wait_for_log cap16 "streaming from"
"$CLI" echo nir/image --domain "$DOMAIN" --count 1 --json --timeout 10 >"$WORK/m16.json" || fail "no Mono16 frame"
grep -q '"width_px":2048,"height_px":1088,"encoding":"mono16","step_bytes":4096' "$WORK/m16.json" || fail "Mono16 frame"
kill -INT "$PID_cap16"; wait "$PID_cap16" || fail "capture did not stop cleanly"
# Mono12Packed (1.5 bytes a pixel on the link) published as mono16, the 12-bit value in the top bits:
# its high byte is the 8-bit reading, and its low 4 bits of the 12 are all in use.
start cap12 "$CAPTURE" --domain "$DOMAIN" --camera C8 --set camera.pixel_format=Mono12Packed \
  --set camera.width_px=512 --set camera.height_px=256 --set camera.offset_x_px=768 --set camera.offset_y_px=416
wait_for_log cap12 "streaming from"
"$CLI" echo nir/image --domain "$DOMAIN" --count 2 --json --full --timeout 10 >"$WORK/m12.jsonl" || fail "no Mono12Packed frame"
python3 - "$WORK/m12.jsonl" "$WORK/after.jsonl" <<'PY' || fail "Mono12Packed frames"
import json, sys
f = [json.loads(l) for l in open(sys.argv[1])][-1]
m8 = [json.loads(l) for l in open(sys.argv[2])][-1]
assert (f["width_px"], f["height_px"], f["encoding"], f["step_bytes"]) == (512, 256, "mono16", 1024), f["encoding"]
d = f["data"]
v = [d[2 * i] | d[2 * i + 1] << 8 for i in range(len(d) // 2)]
assert len(v) == 512 * 256
assert all(x & 15 == 0 for x in v), "the 12-bit value is not in the top bits"
assert len({(x >> 4) & 15 for x in v}) == 16, "not a 12-bit readout"
high = sum(x >> 8 for x in v) / len(v)
low8 = sum(m8["data"]) / len(m8["data"])
print("Mono12Packed as mono16: high-byte mean %.2f, the Mono8 region's at the same 25 ms exposure %.2f" % (high, low8))
assert 0.85 < high / low8 < 1.15, (high, low8)
PY
echo PASS
