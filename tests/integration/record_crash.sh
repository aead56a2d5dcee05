# Crash safety and bad files. A recorder killed with SIGKILL leaves a file
# without a summary: every completed chunk still reads (linearly), `info`
# says it is not indexed and what is readable, and `recover` writes an
# indexed file that Foxglove's @mcap/core reads. A file cut in the middle of
# a chunk and one with a corrupted chunk recover up to the damage. Garbage
# and empty files get clear errors from info, recover and replay -- no crash.
# A recorder whose disk is (nearly) full stops with state ERROR and leaves a
# valid file.
source "$(dirname "$0")/lib.sh"
need_js_tools
start sim "$SIM" --domain "$DOMAIN" --output-dir "$WORK/bench" --set 'sim.gige_cameras=[]' \
  --set sim.publish_frames=true --set sim.oracle_depth=true --duration 60
wait_for_log sim "bench running"
start rec "$RECORD" --domain "$DOMAIN" --out "$WORK/killed.mcap" --set record.chunk_kb=1024 \
  --set 'record.exclude_topics=[plenoptic/raw]'
wait_for_log rec "recording"
sleep 4
kill -KILL "$PID_rec"
wait "$PID_rec" 2>/dev/null || true
size=$(stat -c %s "$WORK/killed.mcap")
[[ $size -gt 10000000 ]] || fail "killed recorder wrote only $size bytes"

# @mcap/core's indexed reader must refuse it (no summary); ours says what is readable.
if node "$JS_TOOLS/mcap_check.mjs" "$WORK/killed.mcap" >/dev/null 2>"$WORK/js_err.txt"; then fail "a killed file read as indexed"; fi
rc=0; "$RECORD" info "$WORK/killed.mcap" >"$WORK/info_killed.txt" 2>&1 || rc=$?
[[ $rc -eq 1 ]] || fail "info on a killed file: exit $rc"
grep -q "NOT INDEXED" "$WORK/info_killed.txt" || fail "info does not say the file is not indexed"
"$RECORD" info "$WORK/killed.mcap" --json >"$WORK/info_killed.json" || true
readable=$(json "$WORK/info_killed.json" 'd["readable_messages"]')
[[ $readable -gt 100 ]] || fail "only $readable messages readable after SIGKILL"

"$RECORD" recover "$WORK/killed.mcap" --out "$WORK/recovered.mcap" >"$WORK/recover.txt" || fail "recover"
cat "$WORK/recover.txt"
node "$JS_TOOLS/mcap_check.mjs" "$WORK/recovered.mcap" >"$WORK/recovered.json" || fail "@mcap/core cannot read the recovered file"
python3 - "$WORK/recovered.json" "$readable" <<'PY' || fail "recovered content"
import json, sys
d = json.load(open(sys.argv[1])); readable = int(sys.argv[2])
assert d["indexed"]["messages"] == d["stream"]["messages"] == readable, (d["indexed"], readable)
assert d["topics"]["nir/image"]["count"] >= 40 and d["topics"]["nir/image/meta"]["count"] >= 40, d["topics"].keys()
print("recovered", readable, "messages; nir/image", d["topics"]["nir/image"]["count"])
PY
# The recovered file replays.
"$REPLAY" --domain "$((DOMAIN + 100))" "$WORK/recovered.mcap" --rate 0 --set replay.start_delay_ms=0 \
  >"$WORK/replay_recovered.log" 2>&1 || fail "replay of the recovered file"
grep -q "published .* samples" "$WORK/replay_recovered.log" || fail "replay did not publish"

# Cut in the middle of a chunk; a flipped byte in a chunk.
head -c $((size / 2 + 12345)) "$WORK/killed.mcap" >"$WORK/cut.mcap"
"$RECORD" recover "$WORK/cut.mcap" --out "$WORK/cut_rec.mcap" >"$WORK/cut.txt" || fail "recover of a cut file"
grep -q "lost .* at the end" "$WORK/cut.txt" || fail "recover does not report the loss: $(cat "$WORK/cut.txt")"
node "$JS_TOOLS/mcap_check.mjs" "$WORK/cut_rec.mcap" >/dev/null || fail "@mcap/core cannot read the recovered cut file"
cp "$WORK/recovered.mcap" "$WORK/flipped.mcap"
printf '\xff\xfe\xfd\xfc' | dd of="$WORK/flipped.mcap" bs=1 seek=$(( $(stat -c %s "$WORK/flipped.mcap") / 3 )) conv=notrunc status=none
rc=0; "$REPLAY" --domain "$((DOMAIN + 100))" "$WORK/flipped.mcap" --rate 0 --set replay.start_delay_ms=0 \
  >"$WORK/replay_flipped.log" 2>&1 || rc=$?
[[ $rc -eq 1 ]] || fail "replay of a corrupted file: exit $rc"
grep -Eq "CRC|decompress|parse|malformed|chunk" "$WORK/replay_flipped.log" || fail "no clear error for corruption: $(tail -2 "$WORK/replay_flipped.log")"
"$RECORD" recover "$WORK/flipped.mcap" --out "$WORK/flipped_rec.mcap" >"$WORK/flipped.txt" || fail "recover of a corrupted file"
grep -q "lost" "$WORK/flipped.txt" || fail "recover of a corrupted file reports no loss"

# Garbage, empty, missing.
head -c 100000 /dev/urandom >"$WORK/garbage.mcap"
: >"$WORK/empty.mcap"
for f in garbage.mcap empty.mcap missing.mcap; do
  for cmd in "$RECORD info" "$RECORD recover" "$REPLAY --domain $((DOMAIN + 100))"; do
    rc=0; $cmd "$WORK/$f" >"$WORK/bad.log" 2>&1 || rc=$?
    [[ $rc -eq 1 ]] || fail "$cmd $f: exit $rc (want 1)"
    grep -Eqi "magic|cannot open|too short|not" "$WORK/bad.log" || fail "$cmd $f: unclear error: $(tail -1 "$WORK/bad.log")"
  done
done
[[ ! -e "$WORK/garbage.recovered.mcap" ]] || fail "recover of garbage left an output file"

# Disk nearly full: stop before it is, with a valid file and state ERROR.
free_mb=$(( $(df --output=avail -k "$WORK" | tail -1) / 1024 ))
start full "$RECORD" --domain "$DOMAIN" --instance rec-full --out "$WORK/full.mcap" \
  --set record.min_free_mb=$((free_mb - 60)) --set 'record.topics=[nir/image,sim/robot]'
wait_for_log full "disk nearly full" 30
"$CLI" status --domain "$DOMAIN" --json --wait 3 >"$WORK/status.json" 2>/dev/null || true
python3 - "$WORK/status.json" <<'PY' || fail "recorder status after disk full"
import json, sys
for line in open(sys.argv[1]):
    s = json.loads(line)
    if s["instance"] == "rec-full":
        assert s["state"] == "SERVICE_ERROR", s["state"]
        assert "disk nearly full" in s["last_error"], s["last_error"]
        c = {x["name"]: x["value"] for x in s["counters"]}
        print("disk guard: state", s["state"], "| dropped", c.get("record.dropped"))
        break
else:
    raise SystemExit("no status from rec-full")
PY
node "$JS_TOOLS/mcap_check.mjs" "$WORK/full.mcap" >/dev/null || fail "the file closed at disk-full is not valid"
kill -INT "$PID_full"
rc=0; wait "$PID_full" || rc=$?
[[ $rc -eq 1 ]] || fail "recorder stopped after disk full should exit 1, got $rc"
echo PASS
