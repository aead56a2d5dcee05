# The shipped one-host deployment, deploy/deployments/bench-one-host.yaml, as
# a lab runs it: DDS Security with a folder that
# deploy/security/make-security.sh made, and the calibration from
# nirtrack-calibrate serve. Checks: the tracker takes its calibration from the
# calibration topics (no calibration files), markers arrive in 3D for the
# authorised monitor and match the bench's truth, and an unauthenticated
# reader gets none. The served calibration version is the bench's true one,
# copied in so that the test needs no 4-minute calibration
# (deploy/calibrate-bench.sh makes a real one; tests/integration/calibrate_*.sh
# test the workflows).
source "$(dirname "$0")/lib.sh"
ensure_bench_network
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
cp "$ROOT/deploy/deployments/bench-one-host.yaml" "$WORK/bench-one-host.yaml"
# The file's paths are relative to the repository; this build may be elsewhere.
# The ideal preset: the bounds on the markers against the truth were measured there
# (docs/history/2026-12-24-realistic-bench.md has the realistic figures).
sed -i -e "s|^working_dir: .*|working_dir: $ROOT|" -e "s|^bin_dirs: .*|bin_dirs: [$NIRTRACK_BIN, $NIRTRACK_BIN/../examples]|" \
  -e "s|args: \[--config, deploy/scenarios/paper-10mm.yaml,|args: [--preset, ideal, --config, deploy/scenarios/paper-10mm.yaml,|" \
  "$WORK/bench-one-host.yaml"
grep -q -- "--preset, ideal" "$WORK/bench-one-host.yaml" || fail "the deployment's sim entry changed: set the ideal preset"
"$ROOT/deploy/security/make-security.sh" "$WORK/sec" >"$WORK/make-security.txt" || fail "make-security: $(cat "$WORK/make-security.txt")"
true_calibration_dir "$WORK/cal"
# The CLI below as a lab's shell has it: the deployment's security folder and discovery.
export NIRTRACK_SECURITY_DIR="$WORK/sec" NIRTRACK_DDS_PEERS=127.0.0.1
run=(env NIRTRACK_DOMAIN="$DOMAIN" NIRTRACK_RUN_DIR="$WORK/run" NIRTRACK_CALIBRATION_DIR="$WORK/cal")
start launch "${run[@]}" "$CLI" launch "$WORK/bench-one-host.yaml" --status-every 0
L="$WORK/run/logs"
for i in $(seq 300); do grep -q "3D available" "$L/track.log" 2>/dev/null && break; sleep 0.1; done
grep -q "3D available" "$L/track.log" 2>/dev/null || fail "no 3D: $(tail -n 5 "$L/track.log" "$L/calibrate.log" 2>&1)"
grep -q "DDS security: identity 'track'" "$L/track.log" || fail "the tracker runs without DDS Security"
grep -q "calibration: calibration/registration world_T_nir" "$L/track.log" ||
  fail "the tracker did not take world_T_nir from the calibration service: $(grep calibration "$L/track.log" | tail -3)"
grep -q "calibration.files" "$L/track.log" && fail "the tracker read calibration files"
"$CLI" echo tracking/markers --domain "$DOMAIN" --json --count 100 --timeout 15 >"$WORK/markers.jsonl" &
m=$!
"$CLI" echo sim/ground_truth --domain "$DOMAIN" --json --count 100 --timeout 15 >"$WORK/truth.jsonl" || fail "no truth"
wait $m || fail "no markers for the monitor"
python3 "$ROOT/tools/compare_truth.py" "$WORK/markers.jsonl" "$WORK/truth.jsonl" --skip-s 0.5 --json >"$WORK/cmp.json" ||
  fail "compare_truth: $(cat "$WORK/cmp.json")"
python3 - "$WORK/cmp.json" "$WORK/markers.jsonl" <<'PY' || fail "markers against the truth"
import json, sys
r = json.load(open(sys.argv[1]))
last = [json.loads(l) for l in open(sys.argv[2])][-10:]
for a in last:
    assert a["depth_available"] and a["base_frame"] == "world" and len(a["markers"]) == 4, a
print("bench-one-host, secured, calibration served: %d frames, 3D RMS %.3f mm, 2D RMS %.3f px, %d swaps" % (
    r["frames"], r["rms_3d_mm"], r["rms_2d_px"], r["swaps"]))
assert r["frames"] >= 50 and r["swaps"] == 0 and r["rms_3d_mm"] < 0.3, r
PY
rc=0
NIRTRACK_SECURITY_DIR= "$CLI" echo tracking/markers --domain "$DOMAIN" --count 1 --timeout 4 >"$WORK/intruder.txt" 2>&1 || rc=$?
[[ $rc != 0 ]] && grep -q "no writer of .nirtrack/tracking/markers. found" "$WORK/intruder.txt" ||
  fail "an unauthenticated reader got markers: $(head -3 "$WORK/intruder.txt")"
kill -INT "$PID_launch"
wait "$PID_launch" || fail "launcher exit: $(tail -5 "$WORK/launch.log")"
echo PASS
