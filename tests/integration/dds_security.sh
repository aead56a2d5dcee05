# DDS Security: a CA, identities, governance and permissions made by
# deploy/security/make-security.sh; the bench (identity sim) and the tracker
# (identity track) run with them. Checks:
#   - the authorised system works unchanged: an authorised monitor reads the
#     markers, in 3D, an authorised operator (console) commands the tracker, and
#     the example robot client (plain Fast DDS) joins with its profiles file;
#   - an unauthenticated participant can neither read the markers nor publish
#     fake markers (the monitor's stream stays the tracker's alone) nor commands;
#   - an authenticated but unauthorised participant (rogue) can publish neither
#     markers (its writer is refused, a clear error) nor commands;
#   - bad setup: a missing identity is an error that says which file and how to make it.
source "$(dirname "$0")/lib.sh"
# Unicast discovery, as the shipped deployments: with DDS Security and multicast, Fast DDS 2.9.1
# sometimes never matches a pair of participants (docs/deployment.md).
export NIRTRACK_DDS_PEERS=127.0.0.1
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
SEC="$WORK/sec"
"$ROOT/deploy/security/make-security.sh" "$SEC" sim track monitor console rogue robot >"$WORK/make.txt" || fail "make-security: $(cat "$WORK/make.txt")"
[[ $(stat -c %a "$SEC/identities/track.key") == 600 && $(stat -c %a "$SEC/ca.key") == 600 ]] || fail "private keys readable by others"
openssl smime -verify -in "$SEC/permissions.p7s" -CAfile "$SEC/ca.pem" -text >/dev/null 2>&1 || fail "permissions.p7s does not verify against the CA"
secure=(--set "dds.security_dir=$SEC")
start sim "$SIM" --domain "$DOMAIN" --output-dir "$WORK/bench" --set 'sim.gige_cameras=[]' --set sim.publish_frames=true \
  --set sim.oracle_depth=true --set motion.path=static "${secure[@]}" --set dds.security_identity=sim
wait_for_log sim "bench running"
B="$WORK/bench/calibration"
start track "$TRACK" --domain "$DOMAIN" "${secure[@]}" --set "calibration.files=[$B/nir.yaml,$B/nir_T_plenoptic.yaml,$B/world_T_nir.yaml]"
wait_for_log track "3D available" 20
grep -q "DDS security: identity 'track'" "$WORK/track.log" || fail "the tracker did not take the identity 'track'"

# An unauthenticated participant publishes fake markers meanwhile (it is not let in).
start fake "$PROBE" --mode publish --domain "$DOMAIN" --instance fake --set probe.image_rate_hz=0 --count 0 --set probe.duration_s=15
# The authorised monitor: 40 samples, all from the tracker (one writer: growing seq), in 3D.
"$CLI" echo tracking/markers --domain "$DOMAIN" --security-dir "$SEC" --identity monitor --json --count 40 --timeout 15 \
  >"$WORK/monitor.jsonl" || fail "the authorised monitor reads no markers"
python3 - "$WORK/monitor.jsonl" <<'PY' || fail "the monitor's markers"
import json, sys
a = [json.loads(l) for l in open(sys.argv[1])]
seqs = [x["header"]["seq"] for x in a]
# One writer: its seq only grows (a second writer, the fake's from 0, would break the order).
assert all(b > s for s, b in zip(seqs, seqs[1:])), ("a second writer got in", seqs)
assert all(x["header"]["frame_id"] == "nir" and len(x["markers"]) == 4 for x in a), a[0]
assert all(m["depth_source"] != "DEPTH_NONE" for x in a[-5:] for m in x["markers"]), a[-1]
print("authorised monitor: %d marker arrays, seq %d..%d from the tracker alone, in 3D" % (len(a), seqs[0], seqs[-1]))
PY
kill "$PID_fake" 2>/dev/null || true
wait "$PID_fake" 2>/dev/null || true

# A plain Fast DDS program (the example robot client) joins with its identity's profiles file.
FASTRTPS_DEFAULT_PROFILES_FILE="$SEC/profiles/robot.xml" "$ROBOT" --domain "$DOMAIN" --duration 4 >"$WORK/robot.txt" 2>&1 \
  || fail "robot client with security: $(tail -3 "$WORK/robot.txt")"
grep -q "FOLLOW marker" "$WORK/robot.txt" || fail "the secured robot client does not follow: $(tail -3 "$WORK/robot.txt")"
echo "robot client (plain Fast DDS, identity robot): $(grep -c "FOLLOW marker" "$WORK/robot.txt") FOLLOW lines; $(tail -1 "$WORK/robot.txt")"
rc=0
"$ROBOT" --domain "$DOMAIN" --duration 3 >"$WORK/robot_unauth.txt" 2>&1 || rc=$?
grep -q "FOLLOW marker" "$WORK/robot_unauth.txt" && fail "a robot client without an identity got markers"
grep -q "summary: 0 samples" "$WORK/robot_unauth.txt" || fail "a robot client without an identity got samples: $(tail -1 "$WORK/robot_unauth.txt")"

# An unauthenticated reader sees nothing (of the secured system).
rc=0
"$CLI" echo tracking/markers --domain "$DOMAIN" --json --count 1 --timeout 4 >"$WORK/unauth.jsonl" 2>"$WORK/unauth.err" || rc=$?
[[ $rc != 0 && ! -s "$WORK/unauth.jsonl" ]] || fail "an unauthenticated participant read markers (exit $rc)"
echo "unauthenticated reader: $(tail -1 "$WORK/unauth.err")"
# An unauthenticated command reaches no tracker.
rc=0
"$CLI" track reset --domain "$DOMAIN" --wait 3 >"$WORK/unauth_cmd.txt" 2>&1 || rc=$?
[[ $rc == 1 ]] && grep -q "no tracker listens" "$WORK/unauth_cmd.txt" || fail "unauthenticated command: exit $rc $(cat "$WORK/unauth_cmd.txt")"
echo "unauthenticated command: $(cat "$WORK/unauth_cmd.txt")"

# Authenticated but not authorised: rogue may not publish markers, nor commands.
rc=0
"$PROBE" --mode publish --domain "$DOMAIN" --instance rogue "${secure[@]}" --set probe.image_rate_hz=0 --count 5 \
  >"$WORK/rogue.log" 2>&1 || rc=$?
[[ $rc != 0 ]] && grep -q "tracking/markers" "$WORK/rogue.log" || fail "rogue published markers (exit $rc): $(tail -3 "$WORK/rogue.log")"
echo "rogue marker writer: $(grep -m1 "ERROR" "$WORK/rogue.log" | sed 's/.*ERROR *//')"
rc=0
"$CLI" track reset --domain "$DOMAIN" --security-dir "$SEC" --identity rogue --wait 3 >"$WORK/rogue_cmd.txt" 2>&1 || rc=$?
[[ $rc == 1 ]] || fail "rogue command: exit $rc $(cat "$WORK/rogue_cmd.txt")"
echo "rogue command: $(tail -1 "$WORK/rogue_cmd.txt")"
grep -q "all markers dropped" "$WORK/track.log" && fail "a refused command reached the tracker"

# The authorised operator commands the tracker.
"$CLI" track reset --domain "$DOMAIN" --security-dir "$SEC" --identity console --wait 5 >"$WORK/console_cmd.txt" 2>&1 \
  || fail "the authorised operator's command: $(cat "$WORK/console_cmd.txt")"
wait_for_log track "all markers dropped" 5
echo "authorised operator (console): $(cat "$WORK/console_cmd.txt")"

# With --protection encrypt (topic data encrypted too), the same system works.
kill "$PID_track" "$PID_sim" 2>/dev/null || true
wait "$PID_track" "$PID_sim" 2>/dev/null || true
ENC="$WORK/sec-encrypt"
"$ROOT/deploy/security/make-security.sh" "$ENC" --protection encrypt sim track monitor console >/dev/null || fail "make-security --protection encrypt"
grep -q "<data_protection_kind>ENCRYPT</data_protection_kind>" "$ENC/governance.xml" || fail "no encryption in the governance"
start sim2 "$SIM" --domain "$DOMAIN" --output-dir "$WORK/bench2" --set 'sim.gige_cameras=[]' --set sim.publish_frames=true \
  --set sim.oracle_depth=true --set motion.path=static --set "dds.security_dir=$ENC" --set dds.security_identity=sim
wait_for_log sim2 "bench running"
B="$WORK/bench2/calibration"
start track2 "$TRACK" --domain "$DOMAIN" --set "dds.security_dir=$ENC" --set "calibration.files=[$B/nir.yaml,$B/nir_T_plenoptic.yaml]"
wait_for_log track2 "3D available" 20
"$CLI" echo tracking/markers --domain "$DOMAIN" --security-dir "$ENC" --identity monitor --json --count 20 --timeout 15 \
  >"$WORK/enc.jsonl" || fail "no markers with encryption"
"$CLI" status --domain "$DOMAIN" --security-dir "$ENC" --json --wait 5 >"$WORK/enc_status.jsonl" || fail "status with encryption"
"$CLI" track reset --domain "$DOMAIN" --security-dir "$ENC" --identity console --wait 5 >/dev/null 2>&1 || fail "command with encryption"
wait_for_log track2 "all markers dropped" 5
python3 - "$WORK/enc_status.jsonl" <<'PY' || fail "tracker status with encryption"
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
t = next((r for r in rows if r["service"] == "nirtrack-track"), None)
assert t, ("no tracker status within 5 s", [r["service"] for r in rows])
print("encrypted: markers read, the operator's command applied; tracker latency p50 %.2f ms p99 %.2f ms" % (t["latency_p50_ms"], t["latency_p99_ms"]))
PY

# Bad setup: a missing identity.
rc=0
"$TRACK" --domain "$DOMAIN" "${secure[@]}" --instance nobody >"$WORK/nobody.log" 2>&1 || rc=$?
[[ $rc == 1 ]] && grep -q "identities/nobody.pem is missing (make it with deploy/security/make-security.sh" "$WORK/nobody.log" \
  || fail "missing identity: exit $rc $(tail -2 "$WORK/nobody.log")"
echo PASS
