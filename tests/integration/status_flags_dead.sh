# `nirtrack status` shows a running service and flags one that was killed.
source "$(dirname "$0")/lib.sh"
start alive "$PROBE" --mode publish --domain "$DOMAIN" --instance alive-svc --set probe.image_rate_hz=0 \
  --set probe.marker_rate_hz=0 --set probe.registration=x
start victim "$PROBE" --mode publish --domain "$DOMAIN" --instance victim-svc --set probe.image_rate_hz=0 \
  --set probe.marker_rate_hz=0 --set probe.registration=y
sleep 2
"$CLI" status --domain "$DOMAIN" --wait 2 >"$WORK/before.txt"
cat "$WORK/before.txt"
grep -E '^alive-svc +nirtrack-probe .* RUNNING +yes' "$WORK/before.txt" >/dev/null || fail "alive service not shown"
grep -E '^victim-svc +nirtrack-probe .* RUNNING +yes' "$WORK/before.txt" >/dev/null || fail "victim not shown"
# A watcher that was running when the service died flags it within the
# liveliness lease (3 s). (A one-shot `nirtrack status` started after the
# death cannot know it ever existed: durable status lives in the writer.)
"$CLI" status --domain "$DOMAIN" --watch >"$WORK/watch.txt" 2>&1 &
W=$!; PIDS+=($W)
sleep 2
kill -9 "$PID_victim"
sleep 5
grep -E '^victim-svc ' "$WORK/watch.txt" | tail -1 >"$WORK/victim_last.txt"
cat "$WORK/victim_last.txt"
grep -q ' DEAD ' "$WORK/victim_last.txt" || fail "killed service not flagged DEAD"
grep -E '^alive-svc ' "$WORK/watch.txt" | tail -1 | grep -q ' yes ' || fail "alive service not alive"
# A clean stop is reported as stopped, not dead.
kill -INT "$PID_alive"; sleep 1.5; kill -INT $W; wait $W || true
grep -E '^alive-svc ' "$WORK/watch.txt" | tail -1 | grep -q ' stopped ' || fail "clean stop not shown as stopped"
echo PASS
