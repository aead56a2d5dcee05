# The robot-integration example against the running system: nirtrack-sim
# (frames on DDS, oracle depth), nirtrack-track (true calibration incl.
# world_T_nir, the fixture tool) and examples/robot_client. The client follows
# marker 0 in the robot's base frame (FOLLOW, near the bench's true position);
# when the tracker is killed (SIGKILL) it says STOP within the 100 ms deadline
# (plus the 20 ms of its loop); when a tracker runs again it resumes; a tool
# is followed by name; bad arguments are refused (exit 2).
source "$(dirname "$0")/lib.sh"
CLIENT="$NIRTRACK_BIN/../examples/nirtrack-robot-client"
# The ideal preset: the client's FOLLOW / HOLD / STOP logic needs a marker the tracker keeps; on the
# realistic bench it loses marker 0 over the moving, glinting fixture
# (docs/history/2026-12-24-realistic-bench.md).
start_tracked_bench "--preset ideal --set motion.speed_mm_s=5 --duration 90" --tools "$WORK/bench/fixture.yaml"
start client "$CLIENT" --domain "$DOMAIN" --marker 0 --print-ms 200 --duration 40
wait_for_log client "FOLLOW marker 0" 15
start tool "$CLIENT" --domain "$DOMAIN" --tool fixture --print-ms 200 --duration 40
wait_for_log tool "FOLLOW tool fixture" 15
sleep 1
# The position is in the robot's base frame and where the bench's marker is.
python3 - "$WORK/client.log" <<'PY' || fail "FOLLOW positions"
import re, sys
rows = [l for l in open(sys.argv[1]) if " FOLLOW " in l]
assert len(rows) >= 3, rows
for l in rows:
    m = re.search(r"move to \(([-\d.]+), ([-\d.]+), ([-\d.]+)\) mm in 'world', exposure (\d+) ms ago", l)
    assert m, l
    x, y, z, age = map(float, m.groups())
    assert 430 < x < 570 and -80 < y < 80 and 150 < z < 260, l   # the bench's work volume (world frame)
    assert age < 500, l
print("%d FOLLOW lines, last: %s" % (len(rows), rows[-1].strip()))
PY
# The tracker dies: STOP within the deadline.
kill -9 "$PID_track"
wait "$PID_track" 2>/dev/null || true
for _ in $(seq 30); do grep -q "STOP" "$WORK/client.log" && break; sleep 0.05; done
grep -q "STOP" "$WORK/client.log" || fail "no STOP after the tracker was killed"
python3 - "$WORK/client.log" <<'PY' || fail "STOP too late"
import re, sys
stop = next(l for l in open(sys.argv[1]) if " STOP" in l)
print(stop.strip())
assert "deadline" in stop or "150 ms" in stop or "liveliness" in stop, stop
# The tracker published at 20 Hz until the kill: STOP within the 100 ms
# deadline of its last sample (+ listener and scheduling on 2 busy cores).
age = float(re.search(r"last sample (\d+) ms ago", stop).group(1))
assert age <= 250, age
PY
grep -q "STOP" "$WORK/tool.log" || fail "the tool follower did not stop"
# A tracker again (hot swap): the client resumes by itself.
start track2 "$TRACK" "${TRACK_ARGS[@]}"
wait_for_log client "RESUME" 20
wait_for_log track2 "3D available" 20
following_again() { sed -n '/RESUME/,$p' "$WORK/client.log" | grep -q "FOLLOW marker 0"; }
for _ in $(seq 100); do following_again && break; sleep 0.1; done
following_again || fail "no FOLLOW after the tracker came back: $(tail -3 "$WORK/client.log")"
kill -INT "$PID_client" "$PID_tool"
wait "$PID_client" || fail "client exit"
grep -q "^summary: " "$WORK/client.log" || fail "no summary"
# Bad arguments: exit 2 with the reason.
set +e
"$CLIENT" --domain x 2>"$WORK/err1.txt"; rc1=$?
"$CLIENT" --marker 1 --tool fixture 2>"$WORK/err2.txt"; rc2=$?
"$CLIENT" --bogus 2>"$WORK/err3.txt"; rc3=$?
set -e
[[ $rc1 == 2 ]] && grep -q "\-\-domain 'x'" "$WORK/err1.txt" || fail "bad --domain: $rc1 $(cat "$WORK/err1.txt")"
[[ $rc2 == 2 ]] && grep -q "exclude each other" "$WORK/err2.txt" || fail "--marker with --tool: $rc2"
[[ $rc3 == 2 ]] && grep -q "unknown argument '--bogus'" "$WORK/err3.txt" || fail "unknown argument: $rc3"
"$CLIENT" --help | grep -q "usage: nirtrack-robot-client" || fail "--help"
"$CLIENT" --version | grep -q "0\.[0-9]" || fail "--version"
sed "s/^/  client: /" "$WORK/client.log" | tail -14
echo PASS
