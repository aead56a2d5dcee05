# Shared by the integration tests: binaries, an isolated DDS domain, cleanup
# of every process a test starts, and small assertions.
set -euo pipefail
: "${NIRTRACK_BIN:?set by ctest to the build services folder}"
DOMAIN="${NIRTRACK_TEST_DOMAIN:-20}"
PROBE="$NIRTRACK_BIN/probe/nirtrack-probe"
CLI="$NIRTRACK_BIN/cli/nirtrack"
WORK=$(mktemp -d)
PIDS=()
cleanup() {
  for p in "${PIDS[@]:-}"; do [[ -n "$p" ]] && kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  # NIRTRACK_KEEP_WORK=1 keeps every log and file of the run, for debugging a failure.
  if [[ -n "${NIRTRACK_KEEP_WORK:-}" ]]; then echo "kept $WORK" >&2; else rm -rf "$WORK"; fi
}
trap cleanup EXIT
start() {  # start NAME CMD...: background process, output in $WORK/NAME.log
  local name=$1; shift
  "$@" >"$WORK/$name.log" 2>&1 &
  PIDS+=($!)
  eval "PID_$name=$!"
}
fail() { echo "FAIL: $*" >&2; for f in "$WORK"/*.log "$WORK"/logs/*.log; do [[ -f "$f" ]] && { echo "== $f" >&2; tail -20 "$f" >&2; }; done; exit 1; }
json() {  # json FILE EXPR: python3 reads a JSON value
  python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$1" "$2"
}
SIM="$NIRTRACK_BIN/sim/nirtrack-sim"
CAPTURE="$NIRTRACK_BIN/capture/nirtrack-capture"
GRAB="$NIRTRACK_BIN/../tests/aravis_grab"
# Loopback addresses for the bench's GigE cameras (deploy/bench-network.sh).
counters() {  # counters INSTANCE: that service's status counters as one JSON object; fails if it is not in status
  "$CLI" status --domain "$DOMAIN" --json | python3 -c '
import json, sys
for line in sys.stdin:
    s = json.loads(line)
    if s["instance"] == sys.argv[1]:
        print(json.dumps({c["name"]: c["value"] for c in s["counters"]}))
        break
else:
    sys.exit(sys.argv[1] + " not in nirtrack status")
' "$1"
}
score_against_truth() {  # score_against_truth SECONDS [SKIP_S]: echo tracking/markers and sim/ground_truth for that long,
  # then tools/compare_truth.py (SKIP_S, default 1 s, skipped) into $WORK/cmp.json and the tracker's counters into
  # $WORK/counters.json
  local n=$(($1 * 20)) m root
  root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
  "$CLI" echo tracking/markers --domain "$DOMAIN" --json --count $n --timeout $(($1 + 10)) >"$WORK/markers.jsonl" &
  m=$!
  "$CLI" echo sim/ground_truth --domain "$DOMAIN" --json --count $n --timeout $(($1 + 10)) >"$WORK/truth.jsonl" || fail "no truth"
  wait $m || fail "no markers"
  counters nirtrack-track >"$WORK/counters.json" || fail "the tracker's counters"
  python3 "$root/tools/compare_truth.py" "$WORK/markers.jsonl" "$WORK/truth.jsonl" --skip-s "${2:-1}" --json >"$WORK/cmp.json" ||
    fail "compare_truth: $(cat "$WORK/cmp.json")"
}
ensure_bench_network() {
  local have
  have=$(ip -4 addr show dev lo)
  if ! grep -q "inet 127.0.0.16/" <<<"$have"; then
    [[ $(id -u) == 0 ]] || { echo "SKIP: needs root to add loopback addresses (deploy/bench-network.sh)"; exit 77; }
    "$(dirname "${BASH_SOURCE[0]}")/../../deploy/bench-network.sh" >/dev/null
  fi
}
# wait_for_log NAME PATTERN [SECONDS]
wait_for_log() {
  local i
  for i in $(seq $((${3:-10} * 10))); do grep -q "$2" "$WORK/$1.log" 2>/dev/null && return 0; sleep 0.1; done
  fail "$1 did not log '$2'"
}
# Recorder, replayer and the independent MCAP reader (tests/js, npm).
RECORD="$NIRTRACK_BIN/record/nirtrack-record"
REPLAY="$NIRTRACK_BIN/record/nirtrack-replay"
JS_TOOLS="$(cd "$(dirname "${BASH_SOURCE[0]}")/../js" && pwd)"
need_js_tools() {
  # Shared-memory ports left by processes other tests killed (SIGKILL) can hang a new
  # participant; this removes only ports and segments no live process holds.
  fastdds shm clean >/dev/null 2>&1 || true
  command -v node >/dev/null 2>&1 || { echo "SKIP: no node (deploy/install-deps.sh)"; exit 77; }
  [[ -d "$JS_TOOLS/node_modules/@mcap/core" ]] || { echo "SKIP: @mcap/core not installed (deploy/install-js-tools.sh)"; exit 77; }
}
# The bench with frames on DDS and oracle depth, and the tracker on the bench's
# true calibration (world_T_nir included), started one after the other; waits
# for 3D. start_tracked_bench "SIM ARGS" [TRACKER ARGS...]: the first argument
# is a string of extra sim options (word-split), the rest go to the tracker.
TRACK="$NIRTRACK_BIN/track/nirtrack-track"
# The example robot controller (plain Fast DDS): it follows the markers and reports their gaps.
ROBOT="$NIRTRACK_BIN/../examples/nirtrack-robot-client"
start_tracked_bench() {
  local sim_extra=$1
  shift
  fastdds shm clean >/dev/null 2>&1 || true
  # shellcheck disable=SC2086
  start sim "$SIM" --domain "$DOMAIN" --output-dir "$WORK/bench" --set 'sim.gige_cameras=[]' \
    --set sim.publish_frames=true --set sim.oracle_depth=true $sim_extra
  wait_for_log sim "bench running"
  local c="$WORK/bench/calibration"
  TRACK_ARGS=(--domain "$DOMAIN" --set "calibration.files=[$c/nir.yaml,$c/nir_T_plenoptic.yaml,$c/world_T_nir.yaml]" "$@")
  start track "$TRACK" "${TRACK_ARGS[@]}"
  wait_for_log track "3D available" 20
}
# true_calibration_dir DIR: a calibration directory (DIR/current) that holds the bench's true
# calibration as one version, for tests that need `nirtrack-calibrate serve` without the 2-4
# minutes of its workflows (deploy/calibrate-bench.sh makes a real one).
true_calibration_dir() {
  "$SIM" --domain $((DOMAIN + 100)) --config "$(dirname "${BASH_SOURCE[0]}")/../../deploy/scenarios/paper-10mm.yaml" \
    --output-dir "$WORK/true-bench" --duration 0.1 --set 'sim.gige_cameras=[]' --log-level warn || fail "the bench's files"
  mkdir -p "$1/versions/bench-truth"
  cp "$WORK"/true-bench/calibration/{nir,nir_T_plenoptic,world_T_nir}.yaml "$1/versions/bench-truth/"
  ln -s versions/bench-truth "$1/current"
}
