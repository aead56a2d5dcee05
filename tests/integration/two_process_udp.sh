# As two_process_exchange, but with the UDP-only participant profile: what a
# frame crossing to another host goes through (fragmentation, socket buffers),
# here on loopback.
source "$(dirname "$0")/lib.sh"
N=100
udp=(--set dds.participant_profile=nirtrack.participant.udp)
start sub "$PROBE" --mode subscribe --domain "$DOMAIN" --instance sub --count $N --report "$WORK/report.json" \
  --set probe.wait_timeout_s=20 "${udp[@]}"
start pub "$PROBE" --mode publish --domain "$DOMAIN" --instance pub --count $N --set probe.wait_readers=1 "${udp[@]}"
wait "$PID_sub" || fail "subscriber failed"
cat "$WORK/report.json"
[[ $(json "$WORK/report.json" 'd["images"]["received"]') == $N ]] || fail "not all frames received"
[[ $(json "$WORK/report.json" 'd["images"]["lost"]') == 0 ]] || fail "frames lost"
[[ $(json "$WORK/report.json" 'd["images"]["corrupt"]') == 0 ]] || fail "corrupt frames"
[[ $(json "$WORK/report.json" 'd["markers"]["received"]') == $N ]] || fail "not all marker arrays received"
echo PASS
