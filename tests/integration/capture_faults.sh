# nirtrack-capture when things go wrong: the camera is killed and comes back
# (streams again within 2 s, no restart, the gap reported); a slow consumer
# loses frames and the counters say exactly how many; bad cameras and values
# are errors that name the camera and the feature; a capture started while a
# killed one still holds the camera waits for it and streams.
source "$(dirname "$0")/lib.sh"
ensure_bench_network
bench=(--domain "$DOMAIN" --output-dir "$WORK/bench" --set 'sim.gige_cameras=[nir]' --set sim.nir_address=127.0.0.9
       --set sim.nir_serial=C9)
counter() {  # counter NAME: value of a capture counter from nirtrack status
  "$CLI" status --domain "$DOMAIN" --json --wait 1.5 >"$WORK/status.jsonl"
  python3 -c "
import json,sys
for l in open(sys.argv[1]):
    d=json.loads(l)
    if d['service']=='nirtrack-capture':
        print(next((c['value'] for c in d['counters'] if c['name']==sys.argv[2]), 0)); break" "$WORK/status.jsonl" "$1"
}

# --- bad input: exit codes and messages
set +e
"$CAPTURE" --domain "$DOMAIN" --camera 127.0.0.99 >/dev/null 2>"$WORK/err1.txt"; rc1=$?
"$CAPTURE" --domain "$DOMAIN" >/dev/null 2>"$WORK/err2.txt"; rc2=$?
"$CAPTURE" --domain "$DOMAIN" --camera x --set camera.pixel_format=RGB8 >/dev/null 2>"$WORK/err3.txt"; rc3=$?
set -e
[[ $rc1 == 1 ]] && grep -q "camera 'nir' (127.0.0.99): not found" "$WORK/err1.txt" || fail "unknown camera: $(cat "$WORK/err1.txt")"
[[ $rc2 == 2 ]] && grep -q "camera.id is required" "$WORK/err2.txt" || fail "missing camera.id"
[[ $rc3 == 2 ]] && grep -q "key 'camera.pixel_format': 'RGB8' is not one of" "$WORK/err3.txt" || fail "pixel format"
start sim "$SIM" "${bench[@]}"
wait_for_log sim "bench running"
set +e
"$CAPTURE" --domain "$DOMAIN" --camera 127.0.0.9 --exposure 2000000 >/dev/null 2>"$WORK/err4.txt"; rc4=$?
"$CAPTURE" --domain "$DOMAIN" --camera 127.0.0.9 --gain 900 >/dev/null 2>"$WORK/err5.txt"; rc5=$?
"$CAPTURE" --domain "$DOMAIN" --camera 127.0.0.9 --set camera.width_px=4000 >/dev/null 2>"$WORK/err6.txt"; rc6=$?
set -e
[[ $rc4 == 1 ]] && grep -q "bench-nir C9.*ExposureTime 2e+06 us is outside \[10, 1e+06\]" "$WORK/err4.txt" || fail "exposure range: $(cat "$WORK/err4.txt")"
[[ $rc5 == 1 ]] && grep -q "Gain 900 is outside \[0, 480\]" "$WORK/err5.txt" || fail "gain range: $(cat "$WORK/err5.txt")"
[[ $rc6 == 1 ]] && grep -q "Width 4000 Height 1088 does not fit the 2048x1088 sensor" "$WORK/err6.txt" || fail "region: $(cat "$WORK/err6.txt")"
sleep 3.5  # the refused clients' control privilege expires with their heartbeat

# --- the camera goes away and comes back
start cap "$CAPTURE" --domain "$DOMAIN" --camera C9
wait_for_log cap "streaming from"
"$CLI" echo nir/image --domain "$DOMAIN" --count 1 --json --timeout 10 >/dev/null || fail "no frames"
kill -9 "$PID_sim"
wait_for_log cap "no frame for 1000 ms; reconnecting" 5
# A participant killed with SIGKILL slows the discovery of *new* participants
# until its lease (3 s) expires (docs/architecture.md); data between live
# ones is not delayed. Wait it out before asking with a fresh nirtrack status.
sleep 2.5
"$CLI" status --domain "$DOMAIN" --wait 1.5 >"$WORK/st.txt"
cat "$WORK/st.txt"
grep -E "^nirtrack-capture .* ERROR .*camera 'nir'" "$WORK/st.txt" >/dev/null || fail "status does not say the camera is lost"
sleep 1
start sim2 "$SIM" "${bench[@]}"
wait_for_log sim2 "serving GigE Vision camera 'C9'"
"$CLI" echo nir/image --domain "$DOMAIN" --count 1 --json --timeout 10 >/dev/null || fail "no frames after the camera came back"
wait_for_log cap "camera back" 5
# From the camera's first answer (the bench's log) to the capture streaming from it again (the
# capture's log): the capture looks for a GigE camera it lost by discovery only, resent every 0.2 s.
took=$(python3 - "$WORK/sim2.log" "$WORK/cap.log" <<'PY'
import datetime, re, sys
def stamp(path, pattern):
    for line in open(path):
        if re.search(pattern, line):
            return datetime.datetime.fromisoformat(line.split()[0].rstrip("Z"))
    sys.exit("no '%s' in %s" % (pattern, path))
print("%.2f" % (stamp(sys.argv[2], "camera back") - stamp(sys.argv[1], "serving GigE Vision camera 'C9'")).total_seconds())
PY
) || fail "the camera's return in the logs"
echo "streaming again $took s after the camera answered"
python3 -c "import sys; sys.exit(0 if $took <= 2.0 else 1)" || fail "streaming again $took s after the camera answered (> 2 s)"
[[ $(counter camera.reconnects) == 1 ]] || fail "reconnect not counted"
[[ $(counter camera.lost) == 1 ]] || fail "loss not counted"
kill -INT "$PID_cap"; wait "$PID_cap" || true

# --- dropped frames: 2 buffers and a consumer slower than the camera. Every
# frame the camera served is either received (published or incomplete) or
# counted missing.
kill -INT "$PID_sim2"; wait "$PID_sim2" || true
start sim3 "$SIM" "${bench[@]}"
wait_for_log sim3 "bench running"
start slow "$CAPTURE" --domain "$DOMAIN" --camera C9 --instance slow --set camera.buffer_count=2 \
  --set debug.processing_delay_ms=90
wait_for_log slow "streaming from"
sleep 6
# Watch the statuses, stop the capture (its last status has the final
# counters; the camera then stops serving), and take the last row of each.
"$CLI" status --domain "$DOMAIN" --json --watch >"$WORK/watch.jsonl" 2>/dev/null &
W=$!; PIDS+=($W)
sleep 2
kill -INT "$PID_slow"; wait "$PID_slow" || fail "slow capture did not stop cleanly"
sleep 2.5
kill -INT $W; wait $W || true
python3 - "$WORK/watch.jsonl" >"$WORK/slow.jsonl" <<'PY'
import json, sys
last = {}
for l in open(sys.argv[1]):
    d = json.loads(l)
    last[d["instance"]] = l.strip()
print("\n".join(last.values()))
PY
python3 - "$WORK/slow.jsonl" <<'PY' || fail "drop counters wrong"
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
d = next(r for r in rows if r["instance"] == "slow")
assert d["state"] == "SERVICE_STOPPING", d["state"]
sim = next(r for r in rows if r["service"] == "nirtrack-sim")
c = {x["name"]: x["value"] for x in d["counters"]}
served = next(x["value"] for x in sim["counters"] if x["name"] == "camera.nir.frames_served")
received, missing, incomplete = c.get("frames.received", 0), c.get("frames.missing", 0), c.get("frames.incomplete", 0)
published = c.get("frames.published", 0)
print("served", served, "received", received, "published", published, "incomplete", incomplete, "missing", missing)
assert missing > 0
assert received == published + incomplete, c
# The first frame the capture sees may be the camera's second; the last may still be in Aravis.
# Every served frame was published or is counted missing (lost or incomplete);
# at the edges, the first frame the capture sees may be the camera's second,
# and frames served in the last ~0.3 s before AcquisitionStop (2 buffers, a
# 90 ms consumer) never reach it.
assert incomplete <= missing, c
assert served - 6 <= published + missing <= served, (served, published, missing)
PY
# --- a capture killed with SIGKILL and started again at once: the camera keeps the dead one as
# its controller until its heartbeat times out. With a camera left at 3 s (as a camera that
# another program set up may be), the new capture waits for the camera
# (reconnect.control_wait_ms) instead of exiting, and streams. With the 1 s that the capture
# sets by default, it streams within 2 s of the kill.
restart_after_kill() {  # NAME HEARTBEAT_MS: kill a streaming capture, start NAME_b; sets took (ms to streaming)
  start "$1_a" "$CAPTURE" --domain "$DOMAIN" --camera 127.0.0.9 --instance "$1-a" --set camera.heartbeat_timeout_ms=$2
  wait_for_log "$1_a" "streaming from" 10
  sleep 1
  local pid; pid=$(eval echo "\$PID_$1_a")
  kill -9 "$pid"; wait "$pid" 2>/dev/null || true
  local t0; t0=$(date +%s%N)
  start "$1_b" "$CAPTURE" --domain "$DOMAIN" --camera 127.0.0.9 --instance "$1-b"
  wait_for_log "$1_b" "streaming from" 10
  took=$((($(date +%s%N) - t0) / 1000000))
}
restart_after_kill held 3000
grep -q "another application controls the camera" "$WORK/held_b.log" || fail "the second capture did not wait for the camera: $(tail -3 "$WORK/held_b.log")"
echo "a capture started right after another was killed (camera heartbeat 3 s): it waited, streaming $took ms after the kill"
((took < 8000)) || fail "streaming only $took ms after the kill"
kill -INT "$PID_held_b"; wait "$PID_held_b" || fail "the second capture's exit status"
restart_after_kill quick 1000
echo "a capture started right after another was killed (the default 1 s heartbeat): streaming $took ms after the kill"
((took <= 2000)) || fail "streaming $took ms after the kill (> 2 s)"
kill -INT "$PID_quick_b"; wait "$PID_quick_b" || fail "the second capture's exit status"
echo PASS
