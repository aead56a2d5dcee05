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
  rm -rf "$WORK"
}
trap cleanup EXIT
start() {  # start NAME CMD...: background process, output in $WORK/NAME.log
  local name=$1; shift
  "$@" >"$WORK/$name.log" 2>&1 &
  PIDS+=($!)
  eval "PID_$name=$!"
}
fail() { echo "FAIL: $*" >&2; for f in "$WORK"/*.log; do [[ -f "$f" ]] && { echo "== $f" >&2; tail -20 "$f" >&2; }; done; exit 1; }
json() {  # json FILE EXPR: python3 reads a JSON value
  python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$1" "$2"
}
