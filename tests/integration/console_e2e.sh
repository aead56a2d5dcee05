# The web operator console end to end: nirtrack-sim (frames on DDS, oracle
# depth) -> nirtrack-track (--init command: no markers until told) ->
# nirtrack-console, driven by headless Chromium (Debian's chromium, with
# playwright-core from npm: tests/js/console_e2e.mjs). Checks the API's
# refusals (token, body, host, origin, malformed and slow requests), that the
# page shows the live image and the services, that a click on background is
# rejected and a click on a bench marker makes the tracker track it (in 3D),
# and Remove / Auto-detect / Reset, and the exposure (a camera/control
# sample, read by nirtrack echo); then that the tracker applied the
# console's commands (its own log), that the console counted the refusals and
# never failed, and that --token-file writes a 0600 token the console accepts.
source "$(dirname "$0")/lib.sh"
need_js_tools
[[ -d "$JS_TOOLS/node_modules/playwright-core" ]] || { echo "SKIP: playwright-core not installed (deploy/install-js-tools.sh)"; exit 77; }
CHROMIUM=${CHROMIUM:-$(command -v chromium || true)}
[[ -x "$CHROMIUM" ]] || { echo "SKIP: no chromium (deploy/install-deps.sh)"; exit 77; }
export CHROMIUM
CONSOLE="$NIRTRACK_BIN/console/nirtrack-console"
TOKEN=0123456789abcdef0123456789abcdef
start_tracked_bench "--duration 120" --init command
start console "$CONSOLE" --domain "$DOMAIN" --port 0 --token "$TOKEN" --set console.request_timeout_ms=1000
wait_for_log console "console on http" 10
URL=$(grep -o 'console on http://[0-9.:]*/' "$WORK/console.log" | head -1 | sed 's/console on //')
[[ -n "$URL" ]] || fail "no URL in the console's log"
grep -q "#token=$TOKEN" "$WORK/console.log" || fail "the log does not give the operator URL with the token"
"$CLI" echo camera/control --domain "$DOMAIN" --json --count 1 --timeout 60 >"$WORK/control.jsonl" &
echo_pid=$!
PIDS+=("$echo_pid")
node "$JS_TOOLS/console_e2e.mjs" "$URL" "$TOKEN" >"$WORK/e2e.txt" 2>&1 || { cat "$WORK/e2e.txt" >&2; fail "console end-to-end"; }
cat "$WORK/e2e.txt"
wait $echo_pid || fail "no camera/control sample from the console"
python3 - "$WORK/control.jsonl" <<'PY' || fail "the console's camera/control sample"
import json, sys
c = json.loads(open(sys.argv[1]).readline())
assert c["camera"] == "nir" and c["set_exposure"] and c["exposure_us"] == 20000, c
assert not c["set_auto_exposure"] and c["issuer"].startswith("console@"), c
print("camera/control from the console:", {k: c[k] for k in ("camera", "set_exposure", "exposure_us", "set_gain", "issuer")})
PY
# The tracker applied the console's commands (its own log, not the page's view).
for what in "added marker" "removed marker" "auto-detect started" "all markers dropped" "no untracked blob"; do
  grep -q "from console@.*$what" "$WORK/track.log" || fail "the tracker's log has no '$what' from the console"
done
# The console counted what it refused, in its status, and never failed a request.
"$CLI" status --domain "$DOMAIN" --json >"$WORK/status.json" || fail "nirtrack status"
python3 - "$WORK/status.json" <<'PY' || fail "console status counters"
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
console = [s for s in rows if s["service"] == "nirtrack-console"]
assert console, [s["service"] for s in rows]
c = {k["name"]: k["value"] for k in console[0]["counters"]}
assert c["commands.unauthorized"] >= 3 and c["commands.invalid"] >= 10, c
assert c["commands.sent"] >= 5 and c["commands.failed"] == 0, c
assert c["http.malformed"] >= 7 and c["http.wrong_host"] >= 2 and c["http.handler_exceptions"] == 0, c
assert c["images.unusable"] == 0 and c["images.encoded"] >= 10, c
assert console[0]["state"] == "SERVICE_RUNNING", console[0]["state"]
print("console counters:", {k: v for k, v in c.items() if k.startswith(("commands.", "http."))})
PY
kill -INT "$PID_console"; wait "$PID_console" || fail "nirtrack-console exit"
# A generated token, written to --token-file (mode 0600, and not to the log), is the one it accepts.
start console2 "$CONSOLE" --domain "$DOMAIN" --port 0 --token-file "$WORK/token"
wait_for_log console2 "console on http" 10
URL2=$(grep -o 'console on http://[0-9.:]*/' "$WORK/console2.log" | head -1 | sed 's/console on //')
[[ $(stat -c %a "$WORK/token") == 600 ]] || fail "token file mode $(stat -c %a "$WORK/token")"
T2=$(cat "$WORK/token")
[[ ${#T2} == 32 && "$T2" != "$TOKEN" ]] || fail "generated token '$T2'"
grep -q "$T2" "$WORK/console2.log" && fail "the token is in the log although it went to --token-file"
grep -q "#token=<the token in $WORK/token>" "$WORK/console2.log" || fail "the log does not say where the token is"
code=$(curl -s -o /dev/null -w '%{http_code}' -X POST -H "Authorization: Bearer $T2" -H 'Content-Type: application/json' \
  --data '{"kind":"auto_detect"}' "${URL2}api/command")
[[ $code == 202 ]] || fail "the generated token was refused: HTTP $code"
code=$(curl -s -o /dev/null -w '%{http_code}' -X POST -H "Authorization: Bearer $TOKEN" -H 'Content-Type: application/json' \
  --data '{"kind":"auto_detect"}' "${URL2}api/command")
[[ $code == 401 ]] || fail "the first console's token still works on the second: HTTP $code"
# Calibration progress: the bench shows its checkerboard and nirtrack-calibrate
# collects views; the page (of the second console) shows how far it got.
kill "$PID_track" "$PID_sim" 2>/dev/null || true
wait "$PID_track" "$PID_sim" 2>/dev/null || true
start sim2 "$SIM" --domain "$DOMAIN" --config "$(dirname "$0")/../../deploy/scenarios/calibration-board.yaml" \
  --output-dir "$WORK/board" --set 'sim.gige_cameras=[]' --set sim.publish_frames=true --set sim.references=false
wait_for_log sim2 "bench running"
start calibrate "$NIRTRACK_BIN/calibrate/nirtrack-calibrate" board --domain "$DOMAIN" --dir "$WORK/cal" --views 6 --timeout 60
node "$JS_TOOLS/console_e2e.mjs" "$URL2" "$T2" --calibration >"$WORK/e2e_cal.txt" 2>&1 || { cat "$WORK/e2e_cal.txt" >&2; fail "calibration progress on the page"; }
cat "$WORK/e2e_cal.txt"
kill "$PID_calibrate" 2>/dev/null || true
# A port in use is a clear error, exit 1.
PORT2=$(sed 's|.*:\([0-9]*\)/$|\1|' <<<"$URL2")
rc=0
"$CONSOLE" --domain "$DOMAIN" --port "$PORT2" >"$WORK/busy.log" 2>&1 || rc=$?
[[ $rc == 1 ]] && grep -q "cannot listen on TCP port $PORT2 of 127.0.0.1" "$WORK/busy.log" || fail "port in use: exit $rc $(tail -2 "$WORK/busy.log")"
# Bound beyond loopback, the state and the live image need the token as commands do; the page does not.
start console3 "$CONSOLE" --domain "$DOMAIN" --port 0 --token "$TOKEN" --set console.bind=0.0.0.0
wait_for_log console3 "state and images need the token too" 10
P3=$(grep -o 'console on http://[0-9.]*:[0-9]*/' "$WORK/console3.log" | head -1 | sed 's|.*:\([0-9]*\)/$|\1|')
for path in api/state api/image.jpg; do
  code=$(curl -s -o /dev/null -w '%{http_code}' "http://127.0.0.1:$P3/$path")
  [[ $code == 401 ]] || fail "$path without the token on a console bound to 0.0.0.0: HTTP $code"
done
code=$(curl -s -o /dev/null -w '%{http_code}' -H "Authorization: Bearer $TOKEN" "http://127.0.0.1:$P3/api/state")
[[ $code == 200 ]] || fail "api/state with the token on a console bound to 0.0.0.0: HTTP $code"
code=$(curl -s -o /dev/null -w '%{http_code}' "http://127.0.0.1:$P3/")
[[ $code == 200 ]] || fail "the page itself on a console bound to 0.0.0.0: HTTP $code"
echo "bound to 0.0.0.0: state and image 401 without the token, 200 with it; the page 200"
kill -INT "$PID_console3"; wait "$PID_console3" || fail "the third console's exit"
echo PASS
