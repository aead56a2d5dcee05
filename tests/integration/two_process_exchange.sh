# Two separate processes exchange 2048x1088 mono8 frames and MarkerArrays at
# 20 Hz over DDS: every sample arrives, intact. PARTICIPANT_PROFILE picks the
# transport: nirtrack.participant (shared memory on this host, the default)
# or nirtrack.participant.udp (what crosses to another host: fragmentation,
# socket buffers; here on loopback).
source "$(dirname "$0")/lib.sh"
N=100
profile=(--set dds.participant_profile="${PARTICIPANT_PROFILE:-nirtrack.participant}")
start sub "$PROBE" --mode subscribe --domain "$DOMAIN" --instance sub --count $N --report "$WORK/report.json" \
  --set probe.wait_timeout_s=20 "${profile[@]}"
start pub "$PROBE" --mode publish --domain "$DOMAIN" --instance pub --count $N --set probe.wait_readers=1 "${profile[@]}"
wait "$PID_sub" || fail "subscriber failed"
cat "$WORK/report.json"
[[ $(json "$WORK/report.json" 'd["images"]["received"]') == $N ]] || fail "not all frames received"
[[ $(json "$WORK/report.json" 'd["images"]["lost"]') == 0 ]] || fail "frames lost"
[[ $(json "$WORK/report.json" 'd["images"]["corrupt"]') == 0 ]] || fail "corrupt frames"
[[ $(json "$WORK/report.json" 'd["markers"]["received"]') == $N ]] || fail "not all marker arrays received"
[[ $(json "$WORK/report.json" 'd["markers"]["lost"]') == 0 ]] || fail "marker arrays lost"
[[ $(json "$WORK/report.json" 'd["markers"]["max_error_mm"]') == 0.0 ]] || fail "marker contents changed"
echo PASS
