# No service under test may link the bench or read its references. Static:
# no executable under services/ except nirtrack-sim (and, later, the
# evaluation and the recorder's tools) contains code of namespace
# nirtrack::sim. Dynamic: while the bench runs, nothing but allowed tools
# holds a reader on sim/ground_truth.
source "$(dirname "$0")/lib.sh"
allowed='^(nirtrack-sim|nirtrack-eval)$'
checked=0
for exe in "$NIRTRACK_BIN"/*/nirtrack*; do
  name=$(basename "$exe")
  [[ -x "$exe" && ! -d "$exe" ]] || continue
  [[ "$name" =~ $allowed ]] && continue
  checked=$((checked + 1))
  nm -C "$exe" >"$WORK/symbols.txt" 2>/dev/null || true
  if grep -q ' nirtrack::sim::' "$WORK/symbols.txt"; then
    fail "$name links the virtual bench (nirtrack::sim symbols)"
  fi
done
echo "static check: $checked executables free of bench code"
[[ $checked -ge 2 ]] || fail "too few executables checked ($checked)"
# A deliberately wrong binary is caught: nirtrack-sim itself has the symbols.
nm -C "$NIRTRACK_BIN/sim/nirtrack-sim" >"$WORK/symbols.txt"
grep -q ' nirtrack::sim::' "$WORK/symbols.txt" || fail "the check cannot see bench code"
start sim "$NIRTRACK_BIN/sim/nirtrack-sim" --domain "$DOMAIN" --output-dir "$WORK/bench" --set 'sim.gige_cameras=[]' \
  --set sim.publish_frames=true --set clock.duration_s=30
start sub "$PROBE" --mode subscribe --domain "$DOMAIN" --instance probe-under-test --set probe.marker_rate_hz=0 \
  --set probe.duration_s=20
sleep 3
"$CLI" topics --domain "$DOMAIN" --json --wait 2 >"$WORK/topics.jsonl"
python3 - "$WORK/topics.jsonl" <<'PY' || fail "a service reads sim/ground_truth"
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
gt = [r for r in rows if r["topic"] == "nirtrack/sim/ground_truth"]
assert gt and gt[0]["writers"] == 1, rows
assert gt[0]["readers"] == 0, gt
images = [r for r in rows if r["topic"] == "nirtrack/nir/image"]
assert images and images[0]["readers"] >= 1, rows  # the service under test is there and reading frames
print("readers of sim/ground_truth:", gt[0]["readers"])
PY
echo PASS
