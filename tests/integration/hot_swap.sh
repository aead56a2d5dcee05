# Hot swap under `nirtrack launch`: the whole system on the bench (sim with
# GigE Vision cameras, capture x2, depth, calibration server, tracker,
# recorder) supervised by the launcher; each service is killed with SIGKILL
# while the others run, and the launcher restarts it:
#   - tracker: publishes again within 2 s of its restart, with the
#     calibration from the durable topics (it has no calibration files);
#   - depth: the tracker flags stale depth and holds z (markers keep a 3D
#     position, their depth ages grow), then returns to fresh depth;
#   - capture (NIR): the tracker re-acquires its markers;
#   - recorder: a new file is started, the old one stays readable (its
#     chunks are whole; `recover` indexes it);
#   - calibration service, plenoptic capture: each comes back;
# and nothing else restarts. A robot client watches the markers throughout:
# after each kill their largest gap is bounded (tracker 2.5 s, NIR capture 2 s,
# depth, calibration service, plenoptic capture and recorder 0.25 s). Then the
# launcher stops everything cleanly.
source "$(dirname "$0")/lib.sh"
ensure_bench_network
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
SHOW() { "$CLI" launch "$WORK/hot.yaml" --show 2>/dev/null || true; }
state() {  # state SERVICE FIELD: from the launcher's state file
  python3 -c "
import json,sys
s=json.load(open(sys.argv[1]))
print(next(e[sys.argv[3]] for e in s['services'] if e['name']==sys.argv[2]))" "$WORK/logs/launch-state.json" "$1" "$2"
}
# The calibration directory the server serves: the bench's true files as one version.
"$SIM" --domain "$DOMAIN" --output-dir "$WORK/bench" --set 'sim.gige_cameras=[]' --duration 0.2 >/dev/null 2>&1 || fail "bench files"
mkdir -p "$WORK/cal/versions/bench"
cp "$WORK"/bench/calibration/*.yaml "$WORK/cal/versions/bench/"
ln -s versions/bench "$WORK/cal/current"
# The ideal preset: the gaps measured here need a marker the tracker keeps throughout; on the
# realistic bench it loses free markers over the moving, glinting fixture
# (docs/history/2026-12-24-realistic-bench.md).
cat >"$WORK/hot.yaml" <<EOF
name: hot-swap
domain: $DOMAIN
working_dir: $ROOT
log_dir: $WORK/logs
bin_dirs: [$NIRTRACK_BIN]
restart: {policy: always, backoff_initial_s: 0.3, backoff_max_s: 2, stable_after_s: 5}
stop_timeout_s: 8
services:
  - {name: sim, exec: nirtrack-sim, args: [--preset, ideal, --output-dir, $WORK/bench, --set, sim.nir_address=127.0.0.13,
     --set, sim.plenoptic_address=127.0.0.14, --set, sim.nir_serial=HOT-NIR, --set, sim.plenoptic_serial=HOT-PLEN]}
  - {name: calibrate, exec: nirtrack-calibrate, args: [serve, --dir, $WORK/cal]}
  - {name: capture-nir, exec: nirtrack-capture, args: [--camera, HOT-NIR], start_after: [sim], start_delay_s: 1.5}
  - {name: capture-plenoptic, exec: nirtrack-capture, start_after: [sim], start_delay_s: 1.5,
     args: [--camera, HOT-PLEN, --name, plenoptic, --topic, plenoptic/raw, --set, camera.frame_rate_hz=5,
            --exposure, "20000", --gain, "10"]}
  # A slow restart, as when the GPU host reboots: the tracker's stale-depth state is seen.
  - {name: depth, exec: nirtrack-depth, args: [--mode, targeted], restart: {policy: always, backoff_initial_s: 3, backoff_max_s: 3}}
  - {name: track, exec: nirtrack-track, start_after: [calibrate]}
  - {name: record, exec: nirtrack-record, args: [--out, $WORK/run.mcap, --set, "record.topics=[tracking/markers, system/status]"]}
EOF
start launch "$CLI" launch "$WORK/hot.yaml" --status-every 0
wait_for_log launch "track: started" 15
LOGS="$WORK/logs"
for i in $(seq 200); do grep -q "3D available" "$LOGS/track.log" 2>/dev/null && break; sleep 0.1; done
grep -q "3D available" "$LOGS/track.log" || fail "the tracker never had 3D: $(tail -3 "$LOGS/track.log")"
grep -q "calibration/camera" "$LOGS/track.log" || fail "the tracker did not take the calibration from the topic"
starts_before=$(python3 -c "import json; print({e['name']: e['starts'] for e in json.load(open('$WORK/logs/launch-state.json'))['services']})")
# A robot client watches the markers through everything: every gap over 150 ms is logged with its
# end time, so that each kill's gap in the markers is measured (checked at the end).
start watcher "$ROBOT" --domain "$DOMAIN" --print-ms 100000 --report-gaps 150
wait_for_log watcher "FOLLOW" 20
killed_at() { echo "$1 $(date +%s%N)" >>"$WORK/kills.txt"; }  # killed_at SERVICE: when it was killed
markers() {  # markers COUNT OUT: tracking/markers samples as JSON lines
  "$CLI" echo tracking/markers --domain "$DOMAIN" --json --count "$1" --timeout 20 >"$2"
}

# --- tracker: SIGKILL; the launcher restarts it; it publishes again within 2 s, with the calibration from the topics.
# A subscriber that was there before (like a robot) sees the new tracker's samples.
"$CLI" echo tracking/markers --domain "$DOMAIN" --json --count 60 --timeout 20 >"$WORK/around_track.jsonl" &
echo_pid=$!
PIDS+=("$echo_pid")
sleep 1
# (Counted from before the kill: a service may already have been restarted once, e.g. a
# capture that came up before its camera was listed.)
track_starts=$(state track starts)
killed_at track; kill -9 "$(state track pid)"
for i in $(seq 100); do [[ $(state track starts) -gt $track_starts && $(state track state) == running ]] && break; sleep 0.05; done
[[ $(state track starts) -gt $track_starts ]] || fail "the launcher did not restart the tracker"
started=$(state track started_ns)
wait "$echo_pid" || fail "no markers around the tracker's restart"
for i in $(seq 60); do [[ $(grep -c "3D available" "$LOGS/track.log") -ge 2 ]] && break; sleep 0.1; done
python3 - "$WORK/around_track.jsonl" "$started" "$LOGS/track.log" <<'PY' || fail "tracker restart"
import datetime, json, sys
started = int(sys.argv[2])
after = [json.loads(l) for l in open(sys.argv[1])]
after = [m for m in after if m["header"]["stamp_ns"] > started]
assert after, "no sample from the restarted tracker"
dt = (after[0]["header"]["stamp_ns"] - started) / 1e9
def at(pattern):  # seconds from the restart to the restarted tracker's log line
    lines = [l for l in open(sys.argv[3]) if pattern in l]
    t = datetime.datetime.strptime(lines[-1][:23], "%Y-%m-%dT%H:%M:%S.%f").replace(tzinfo=datetime.timezone.utc)
    return t.timestamp() - started / 1e9
print("tracker: first markers %.2f s after its restart (frame stamp - process start); first frame %.2f s, "
      "calibration from the topics %.2f s, 3D %.2f s" % (dt, at("first frame"), at("calibration/registration world_T_nir"),
                                                         at("3D available")))
# A behaviour bound, not the figure: on this 2-core VM with the bench rendering it was 0.3-1.2 s
# (docs/deployment.md); a restart that waits for the dead tracker's lease (3 s) fails.
assert dt < 2.0, dt
PY
[[ $(grep -c "3D available" "$LOGS/track.log") -ge 2 ]] || fail "the restarted tracker has no 3D"
[[ $(grep -c "calibration/camera" "$LOGS/track.log") -ge 2 ]] || fail "the restarted tracker took no calibration from the topic"
echo "tracker: restarted with the calibration from calibration/camera and calibration/registration, 3D again"

# --- depth: SIGKILL; the tracker flags stale depth and holds z; fresh depth after the restart.
killed_at depth; kill -9 "$(state depth pid)"
wait_for_log logs/track "depth stale" 3
markers 10 "$WORK/stale.jsonl" || fail "no markers while depth is down"
for i in $(seq 150); do grep -q "depth back" "$LOGS/track.log" && break; sleep 0.1; done
grep -q "depth back" "$LOGS/track.log" || fail "the tracker did not get depth back after the depth restart"
markers 10 "$WORK/fresh.jsonl" || fail "no markers after the depth restart"
python3 - "$WORK/stale.jsonl" "$WORK/fresh.jsonl" <<'PY' || fail "depth restart"
import json, sys
stale = [json.loads(l) for l in open(sys.argv[1])]
fresh = [json.loads(l) for l in open(sys.argv[2])]
ages = [m["depth_age_ns"] / 1e6 for a in stale for m in a["markers"]]
assert ages and min(ages) > 1000, ("depth ages while depth is down (ms)", ages[:8])
for a in stale:
    for m in a["markers"]:
        assert m["depth_source"] in ("DEPTH_HYBRID", "DEPTH_PREDICTED") and abs(m["position_nir_mm"]["z"]) > 50, m
fresh_ages = [m["depth_age_ns"] / 1e6 for a in fresh[-5:] for m in a["markers"]]
assert fresh_ages and max(fresh_ages) < 800, ("depth ages after the restart (ms)", fresh_ages)
print("depth: ages %.0f-%.0f ms while down (z held), %.0f ms at most after the restart" % (min(ages), max(ages), max(fresh_ages)))
PY

# --- NIR capture: SIGKILL; after its restart the tracker tracks its markers again.
capture_starts=$(state capture-nir starts)
killed_at capture-nir; kill -9 "$(state capture-nir pid)"
sleep 1
for i in $(seq 200); do
  markers 1 "$WORK/cap.jsonl" 2>/dev/null && python3 -c "
import json,sys; a=json.loads(open(sys.argv[1]).readline())
sys.exit(0 if len(a['markers'])==4 and all(m['state']=='MARKER_TRACKING' for m in a['markers']) and a['header']['stamp_ns']>0 else 1)" "$WORK/cap.jsonl" && break
  sleep 0.2
done
[[ $(state capture-nir starts) -gt $capture_starts ]] || fail "the launcher did not restart the NIR capture"
python3 -c "
import json,sys; a=json.loads(open(sys.argv[1]).readline())
assert len(a['markers'])==4 and all(m['state']=='MARKER_TRACKING' for m in a['markers']), a['markers']" "$WORK/cap.jsonl" || fail "markers not re-acquired after the capture restart"
echo "capture: restarted; all 4 markers tracked again"

# --- calibration service and plenoptic capture: SIGKILL; each comes back, and neither is on the
# markers' path (the tracker keeps the calibration it has; depth waits for raw frames).
for svc in calibrate capture-plenoptic; do
  sleep 1
  before=$(state "$svc" starts)
  killed_at "$svc"; kill -9 "$(state "$svc" pid)"
  for i in $(seq 100); do [[ $(state "$svc" starts) -gt $before && $(state "$svc" state) == running ]] && break; sleep 0.05; done
  [[ $(state "$svc" starts) -gt $before ]] || fail "the launcher did not restart $svc"
done
for i in $(seq 100); do [[ $(grep -c "streaming from" "$LOGS/capture-plenoptic.log") -ge 2 ]] && break; sleep 0.1; done
[[ $(grep -c "streaming from" "$LOGS/capture-plenoptic.log") -ge 2 ]] || fail "the restarted plenoptic capture does not stream"
echo "calibration service and plenoptic capture: restarted"

# --- recorder: SIGKILL; a new file; the old one is readable and recoverable.
sleep 1
killed_at record; kill -9 "$(state record pid)"
for i in $(seq 100); do [[ -f "$WORK/run-001.mcap" ]] && break; sleep 0.1; done
[[ -f "$WORK/run-001.mcap" ]] || fail "no new file after the recorder's restart: $(ls "$WORK")"
"$RECORD" recover "$WORK/run.mcap" --out "$WORK/recovered.mcap" >"$WORK/recover.txt" 2>&1 || fail "the killed recording cannot be recovered: $(tail -2 "$WORK/recover.txt")"
"$RECORD" info "$WORK/recovered.mcap" --json >"$WORK/info.json" || fail "recovered file"
python3 - "$WORK/info.json" <<'PY' || fail "the old recording"
import json, sys
info = json.load(open(sys.argv[1]))
n = sum(c["messages"] for c in info["channels"] if c["topic"] == "tracking/markers")
assert n >= 40, info["channels"]
print("recorder: the killed file holds %d marker samples after recover; a new file was started" % n)
PY

# --- the markers' gap at the watching robot client after each kill. The tracker's own restart
# and the NIR capture's are gaps by nature (bounded); the depth service and the recorder are not
# on the markers' path, so their death must not interrupt them (0 ms: no gap over 150 ms).
sleep 1
kill -INT "$PID_watcher"; wait "$PID_watcher" || fail "watcher exit status"
python3 - "$WORK/kills.txt" "$WORK/watcher.log" <<'PY' || fail "the markers' gaps around the kills"
import re, sys
kills = [(l.split()[0], int(l.split()[1])) for l in open(sys.argv[1])]
gaps = [(float(m.group(1)), int(m.group(2))) for m in
        (re.search(r"GAP ([\d.]+) ms since the previous sample \(ended at (\d+) ns", l) for l in open(sys.argv[2])) if m]
# The NIR capture's restart waits for the GigE camera to give up the killed capture's control
# (the heartbeat timeout the capture set, 1 s): 1.1-1.6 s here, also with both cores busy
# (docs/cameras.md, "Restarts"); it was 2.6-3.2 s with the cameras' usual 3 s.
bound_ms = {"track": 2500, "depth": 250, "capture-nir": 2000, "calibrate": 250, "capture-plenoptic": 250,
            "record": 250}
worst = {}
for i, (name, at) in enumerate(kills):
    until = kills[i + 1][1] if i + 1 < len(kills) else 1 << 62
    # a gap counts for this kill if it ended after the kill and before the next one
    inside = [g for g, end in gaps if at < end <= until]
    worst[name] = max(inside, default=0.0)
for name, ms in worst.items():
    print("%s killed: largest gap in the markers %.0f ms (bound %d ms)" % (name, ms, bound_ms[name]))
bad = {n: ms for n, ms in worst.items() if ms > bound_ms[n]}
assert not bad, bad
PY

# --- nothing else restarted.
python3 - "$WORK/logs/launch-state.json" "$starts_before" <<'PY' || fail "other services restarted"
import ast, json, sys
now = {e["name"]: e["starts"] for e in json.load(open(sys.argv[1]))["services"]}
before = ast.literal_eval(sys.argv[2])
killed = {"track", "depth", "capture-nir", "calibrate", "capture-plenoptic", "record"}
for name, n in now.items():
    want = before[name] + (1 if name in killed else 0)
    assert n == want, (name, n, want, now)
print("starts per service:", now)
PY
SHOW | head -12
# --- a clean stop: SIGINT to the launcher stops every service (reverse order), exit 0.
kill -INT "$PID_launch"
rc=0
wait "$PID_launch" || rc=$?
[[ $rc == 0 ]] || fail "launcher exit $rc: $(tail -12 "$WORK/launch.log")"
grep -q "SIGKILL" "$WORK/launch.log" && fail "a service needed SIGKILL to stop: $(grep SIGKILL "$WORK/launch.log")"
python3 -c "
import json,sys; s=json.load(open(sys.argv[1]))
bad=[e for e in s['services'] if e['state']!='stopped' or e['last_exit']!='exit 0']
assert not bad, bad" "$WORK/logs/launch-state.json" || fail "not every service stopped with exit 0"
echo PASS
