# A reader whose QoS cannot match the writer (TRANSIENT_LOCAL reader, VOLATILE
# stream writer) is reported loudly and counted on both sides, not silent.
source "$(dirname "$0")/lib.sh"
start pub "$PROBE" --mode publish --domain "$DOMAIN" --instance pub --set probe.marker_rate_hz=0 \
  --set probe.duration_s=8 --set probe.width_px=64 --set probe.height_px=8
"$PROBE" --mode subscribe --domain "$DOMAIN" --instance sub --set probe.marker_rate_hz=0 \
  --set probe.reader_profile=nirtrack.state.reader --set probe.duration_s=3 \
  --report "$WORK/report.json" >"$WORK/sub.log" 2>&1 || true
cat "$WORK/report.json"
[[ $(json "$WORK/report.json" 'd["images"]["received"]') == 0 ]] || fail "mismatched reader received data"
[[ $(json "$WORK/report.json" 'd["images"]["incompatible_qos"]') -ge 1 ]] || fail "mismatch not counted"
grep -q "incompatible QoS (policy DURABILITY)" "$WORK/sub.log" || fail "reader did not log the mismatch"
sleep 0.5
grep -q "requested incompatible QoS (policy DURABILITY)" "$WORK/pub.log" || fail "writer did not log the mismatch"
echo PASS
