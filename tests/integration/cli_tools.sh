# nirtrack topics / echo / hz against a running publisher.
source "$(dirname "$0")/lib.sh"
start pub "$PROBE" --mode publish --domain "$DOMAIN" --instance pub --set probe.duration_s=30
sleep 1.5
"$CLI" topics --domain "$DOMAIN" --wait 2 >"$WORK/topics.txt"
cat "$WORK/topics.txt"
grep -E '^nirtrack/nir/image +nirtrack::msg::Image +1 +0 +pub' "$WORK/topics.txt" >/dev/null || fail "topics"
grep -E '^nirtrack/tracking/markers +nirtrack::msg::MarkerArray' "$WORK/topics.txt" >/dev/null || fail "topics"
"$CLI" echo tracking/markers --domain "$DOMAIN" --count 2 --timeout 10 --json >"$WORK/echo.jsonl"
[[ $(wc -l <"$WORK/echo.jsonl") == 2 ]] || fail "echo --count 2 printed $(wc -l <"$WORK/echo.jsonl") lines"
head -1 "$WORK/echo.jsonl" | python3 -c "import json,sys; d=json.loads(sys.stdin.read()); assert len(d['markers'])==4 and d['markers'][0]['state']=='MARKER_TRACKING'" \
  || fail "echo JSON content"
"$CLI" echo nir/image --domain "$DOMAIN" --count 1 --timeout 10 >"$WORK/echo.txt"
grep -q "width_px: 2048" "$WORK/echo.txt" || fail "echo text"
"$CLI" hz nir/image --domain "$DOMAIN" --duration 3 --json >"$WORK/hz.jsonl"
cat "$WORK/hz.jsonl"
tail -1 "$WORK/hz.jsonl" | python3 -c "import json,sys; d=json.loads(sys.stdin.read()); assert 18 < d['rate_hz'] < 22, d; assert 40 < d['bandwidth_mb_s'] < 50, d" \
  || fail "hz figures"
set +e
"$CLI" echo no/such/topic --domain "$DOMAIN" --wait 1 2>"$WORK/err.txt"; rc=$?
set -e
[[ $rc == 1 ]] && grep -q "no writer of 'nirtrack/no/such/topic'" "$WORK/err.txt" || fail "unknown topic"
# --timeout gives up on a writer that sends too little (system/status: 1 Hz).
set +e
"$CLI" echo system/status --domain "$DOMAIN" --count 50 --timeout 1.5 >/dev/null 2>"$WORK/err.txt"; rc=$?
set -e
[[ $rc == 1 ]] && grep -q "of 50 samples of 'nirtrack/system/status' in 1.5 s" "$WORK/err.txt" || fail "echo --timeout"
echo PASS
