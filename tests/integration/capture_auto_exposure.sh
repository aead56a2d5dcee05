# The automatic exposure path: with auto_exposure on, marker intensities on
# tracking/markers drive the camera's exposure. Here the markers come from a
# probe reporting a fixed peak of 220 DN, above a 100..150 band, so every
# step must lower the exposure (the closed loop with the real tracker is the
# tracking service's test). Switching it off by command stops the changes.
source "$(dirname "$0")/lib.sh"
ensure_bench_network
start sim "$SIM" --domain "$DOMAIN" --output-dir "$WORK/bench" --set 'sim.gige_cameras=[nir]' \
  --set sim.nir_address=127.0.0.12 --set sim.nir_serial=C12
wait_for_log sim "bench running"
start cap "$CAPTURE" --domain "$DOMAIN" --camera C12 --set auto_exposure.enabled=true \
  --set auto_exposure.target_min_dn=100 --set auto_exposure.target_max_dn=150 --set auto_exposure.interval_frames=10
wait_for_log cap "streaming from"
start markers "$PROBE" --mode publish --domain "$DOMAIN" --instance markers --set probe.image_rate_hz=0 \
  --set probe.duration_s=60
# Poll (a loaded machine may take longer than the nominal 0.5 s per step):
# the exposure must come down from 50 ms, then keep coming down.
exposure() { "$CLI" echo nir/image --domain "$DOMAIN" --count 1 --json --timeout 5 | python3 -c 'import json,sys; print(json.load(sys.stdin)["exposure_us"])'; }
a=50000
for i in $(seq 40); do a=$(exposure) || fail "no frame"; python3 -c "import sys; sys.exit(0 if $a < 50000 else 1)" && break; sleep 0.25; done
b=$a
for i in $(seq 40); do b=$(exposure) || fail "no frame"; python3 -c "import sys; sys.exit(0 if $b < $a else 1)" && break; sleep 0.25; done
echo "exposure $a us, then $b us"
python3 -c "import sys; sys.exit(0 if $a < 50000 and $b < $a else 1)" || fail "auto exposure did not lower the exposure ($a, $b)"
"$CLI" control nir --domain "$DOMAIN" --auto-exposure off --exposure 40000 >/dev/null || fail "control"
wait_for_log cap "exposure 40000"
sleep 1
"$CLI" echo nir/image --domain "$DOMAIN" --count 1 --json --timeout 5 >"$WORK/c.json" || fail "no frame"
grep -q '"exposure_us":40000.0' "$WORK/c.json" || fail "auto exposure still changing after off"
echo PASS
