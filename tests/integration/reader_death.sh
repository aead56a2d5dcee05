# No dying reader may stall the marker stream. The bench (2 MB NIR frames on
# DDS at 20 Hz) and the tracker run; beside them the readers that are not in
# the pipeline: the recorder (every topic, the NIR frames included), the
# console, the OpenIGTLink bridge and a robot client. Each of them in turn is
# killed with SIGKILL (and started again), then stopped with SIGSTOP -- for
# less than the DDS participant lease, or for longer, until the others have
# dropped it -- and continued. A second robot client watches
# tracking/markers the whole time: its largest gap between two samples must
# stay <= 0.25 s. REPEATS rounds (default 10: the fault was intermittent).
#   NIRTRACK_READER_DEATH_REPEATS=N   rounds
source "$(dirname "$0")/lib.sh"
REPEATS=${NIRTRACK_READER_DEATH_REPEATS:-10}
MAX_GAP_MS=${NIRTRACK_READER_DEATH_MAX_GAP_MS:-250}
CONSOLE="$NIRTRACK_BIN/console/nirtrack-console"
IGTL="$NIRTRACK_BIN/igtl/nirtrack-igtl"
[[ -x "$ROBOT" ]] || fail "no robot client at $ROBOT"
start_tracked_bench "--duration 3600" --tools "$WORK/bench/fixture.yaml"

# The readers, each started by name; a restart gets a fresh log.
declare -A READER_PID RUNS
launch_reader() {  # launch_reader NAME
  local name=$1 n=$((${RUNS[$1]:-0} + 1))
  RUNS[$1]=$n
  case "$name" in
    record) start "record_$n" "$RECORD" --domain "$DOMAIN" --out "$WORK/run_$n.mcap" ;;
    console) start "console_$n" "$CONSOLE" --domain "$DOMAIN" --port 0 --token "reader-death-test-token" ;;
    igtl) [[ -x "$IGTL" ]] || return 0
          start "igtl_$n" "$IGTL" --domain "$DOMAIN" --port $((29900 + DOMAIN)) ;;
    robot) start "robot_$n" "$ROBOT" --domain "$DOMAIN" --print-ms 100000 ;;
  esac
  READER_PID[$name]=${PIDS[-1]}
}
READERS=(record console robot)
[[ -x "$IGTL" ]] && READERS+=(igtl)
for r in "${READERS[@]}"; do launch_reader "$r"; done

start observer "$ROBOT" --domain "$DOMAIN" --print-ms 100000
OBSERVER_START=$(date +%s%N)
wait_for_log observer "FOLLOW" 20
sleep 2   # every reader matched and streaming

event() {  # the time is the observer's t (s since it started)
  local ms=$((($(date +%s%N) - OBSERVER_START) / 1000000))
  printf '%d.%03d %s\n' $((ms / 1000)) $((ms % 1000)) "$*" >>"$WORK/events.txt"
}
for round in $(seq "$REPEATS"); do
  # Half the stops outlast the participant lease (3 s): the others drop the stopped reader meanwhile.
  if ((round % 2)); then hold=1.0; else hold=3.5; fi
  for r in "${READERS[@]}"; do
    pid=${READER_PID[$r]}
    event "round $round: SIGKILL $r ($pid)"
    kill -KILL "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
    sleep 0.5
    launch_reader "$r"
    event "round $round: $r started again (${READER_PID[$r]})"
    sleep 1.0
    pid=${READER_PID[$r]}
    event "round $round: SIGSTOP $r ($pid) for $hold s"
    kill -STOP "$pid"
    sleep "$hold"
    kill -CONT "$pid"
    event "round $round: SIGCONT $r"
    sleep 0.5
  done
done
OBSERVER_END=$(date +%s%N)
kill -INT "$PID_observer"
wait "$PID_observer" || fail "observer exit status"
summary=$(grep "^summary: " "$WORK/observer.log") || fail "the observer printed no summary"
echo "observer: $summary"
grep -E "STOP|RESUME" "$WORK/observer.log" | head -40 || true
python3 - "$summary" "$MAX_GAP_MS" "$WORK/events.txt" $(((OBSERVER_END - OBSERVER_START) / 1000000)) <<'PY' || fail "the marker stream was interrupted"
import re, sys
m = re.search(r"(\d+) samples.*largest gap ([\d.]+) ms at t=([\d.]+)", sys.argv[1])
samples, gap, at = int(m.group(1)), float(m.group(2)), float(m.group(3))
run_s = int(sys.argv[4]) / 1000.0
events = [l.rstrip() for l in open(sys.argv[3])]
before = [e for e in events if float(e.split()[0]) <= at]
print("largest gap %.1f ms at t=%.3f s, after: %s" % (gap, at, before[-1] if before else "(no event)"))
# The tracker publishes at 20 Hz; the watcher must have had (nearly) every sample of the run.
assert samples >= 18 * run_s, "only %d marker samples in %.0f s" % (samples, run_s)
assert gap <= float(sys.argv[2]), "the markers stopped for %.0f ms (limit %s ms)" % (gap, sys.argv[2])
PY
# Every reader came back: the last of each is alive.
for r in "${READERS[@]}"; do kill -0 "${READER_PID[$r]}" 2>/dev/null || fail "$r did not survive its last round"; done
# The tracker stops cleanly on SIGINT, within seconds (its two DDS participants once deadlocked).
kill -INT "$PID_track"
for i in $(seq 100); do kill -0 "$PID_track" 2>/dev/null || break; sleep 0.1; done
if kill -0 "$PID_track" 2>/dev/null; then kill -KILL "$PID_track"; fail "the tracker did not stop within 10 s of SIGINT"; fi
wait "$PID_track" || fail "the tracker's exit status"
grep -q "stopped on signal" "$WORK/track.log" || fail "the tracker did not log its stop"
echo PASS
