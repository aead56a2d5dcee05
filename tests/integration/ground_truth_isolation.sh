# No service reads the bench's truth.
# Static: no executable under services/ but nirtrack-sim and nirtrack-eval
# contains code of namespace nirtrack::sim.
# Dynamic: the whole pipeline as a lab runs it -- the bench's two cameras over
# GigE Vision on loopback, nirtrack-capture for each, nirtrack-calibrate serve
# (a calibration nirtrack-calibrate made, from tests/data), nirtrack-depth,
# nirtrack-track, nirtrack-record -- each under strace, tracing the files it
# opens. While they run, no sim/* topic has a reader (the bench's truth, and
# its robot and optical tracker, which the pipeline does not need); the
# tracker publishes markers in 3D; and no service opened a file the bench
# wrote (its true calibration, truth.yaml, its depth images) except the
# fixture's drawing (fixture.yaml, the tracker's tool file).
source "$(dirname "$0")/lib.sh"
ensure_bench_network
command -v strace >/dev/null || { echo "SKIP: no strace (deploy/install-deps.sh)"; exit 77; }
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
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

# The pipeline, each service traced.
fastdds shm clean >/dev/null 2>&1 || true
mkdir -p "$WORK/cal/versions/stored" "$WORK/trace"
cp "$ROOT"/tests/data/bench-calibration-ideal-seed1/*.yaml "$WORK/cal/versions/stored/"
ln -s versions/stored "$WORK/cal/current"
traced() {  # traced NAME CMD...: under strace, the files it opens in $WORK/trace/NAME.*
  local name=$1; shift
  start "$name" strace -f -qq -e trace=open,openat,openat2 -o "$WORK/trace/$name" "$@"
}
start sim "$SIM" --preset ideal --domain "$DOMAIN" --output-dir "$WORK/bench" \
  --set sim.nir_address=127.0.0.6 --set sim.plenoptic_address=127.0.0.7 \
  --set sim.nir_serial=ISO-NIR --set sim.plenoptic_serial=ISO-PLEN --duration 60
wait_for_log sim "bench running" 20
traced calibrate "$NIRTRACK_BIN/calibrate/nirtrack-calibrate" serve --domain "$DOMAIN" --dir "$WORK/cal"
sleep 0.7
traced capture_nir "$CAPTURE" --domain "$DOMAIN" --camera ISO-NIR --instance capture-nir
sleep 0.7
traced capture_plenoptic "$CAPTURE" --domain "$DOMAIN" --camera ISO-PLEN --instance capture-plenoptic --name plenoptic \
  --topic plenoptic/raw --set camera.frame_rate_hz=5 --exposure 20000 --gain 10
sleep 0.7
traced depth "$NIRTRACK_BIN/depth/nirtrack-depth" --domain "$DOMAIN" --mode targeted
sleep 0.7
traced record "$RECORD" --domain "$DOMAIN" --out "$WORK/run.mcap" \
  --set 'record.exclude_topics=[sim/ground_truth,sim/robot,sim/optical_tracker,nir/image,plenoptic/raw]'
sleep 0.7
traced track "$NIRTRACK_BIN/track/nirtrack-track" --domain "$DOMAIN" --tools "$WORK/bench/fixture.yaml"
wait_for_log track "3D available" 40
"$CLI" echo tracking/markers --domain "$DOMAIN" --json --count 20 --timeout 10 >"$WORK/markers.jsonl" ||
  fail "no markers"
"$CLI" topics --domain "$DOMAIN" --json --wait 2 >"$WORK/topics.jsonl" || fail "nirtrack topics"
for p in track record depth capture_plenoptic capture_nir calibrate; do
  # SIGINT to the service, not to strace (which would detach and leave it running).
  pid=$(eval "echo \$PID_$p")
  child=$(pgrep -P "$pid" | head -1) || fail "$p is not running"
  kill -INT "$child"
  wait "$pid" || fail "$p did not stop cleanly"
done
kill -INT "$PID_sim"; wait "$PID_sim" || true
python3 - "$WORK/topics.jsonl" "$WORK/markers.jsonl" "$WORK/trace" "$WORK/bench" <<'PY' || fail "a service reads the truth"
import json, os, re, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
sim = [r for r in rows if r["topic"].startswith("nirtrack/sim/")]
assert any(r["topic"] == "nirtrack/sim/ground_truth" and r["writers"] == 1 for r in sim), rows  # the bench's truth is there
read = [r for r in sim if r["readers"] > 0]
assert not read, "sim/* topics with readers: %s" % read
frames = {r["topic"]: r for r in rows if r["topic"] in ("nirtrack/nir/image", "nirtrack/plenoptic/raw")}
assert len(frames) == 2 and all(r["readers"] >= 1 for r in frames.values()), frames  # both captures publish, are read
last = json.loads(open(sys.argv[2]).read().splitlines()[-1])
assert last["depth_available"] and all(m["depth_source"] in ("DEPTH_FULL_3D", "DEPTH_HYBRID") for m in last["markers"]), last
bench = os.path.realpath(sys.argv[4])
opened = {}
for name in os.listdir(sys.argv[3]):
    for line in open(os.path.join(sys.argv[3], name)):
        m = re.search(r'open(?:at2?)?\((?:[^,]*, )?"([^"]+)"', line)
        if m and "ENOENT" not in line:
            opened.setdefault(name, set()).add(m.group(1))
assert set(opened) == {"calibrate", "capture_nir", "capture_plenoptic", "depth", "record", "track"}, sorted(opened)
bad = {n: sorted(p for p in ps if os.path.realpath(p).startswith(bench + "/") and not p.endswith("/fixture.yaml"))
       for n, ps in opened.items()}
bad = {n: p for n, p in bad.items() if p}
assert not bad, "files of the bench opened: %s" % bad
assert any(p.endswith("/fixture.yaml") for p in opened["track"]), "the trace does not see the tracker's tool file"
print("sim/* topics: %d, none read; %d files opened by the 6 services, none of the bench's truth"
      % (len(sim), sum(len(p) for p in opened.values())))
PY
echo PASS
