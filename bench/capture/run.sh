#!/usr/bin/env bash
# Capture benchmark: the bench's NIR camera (2048x1088 Mono8, 20 Hz) and
# plenoptic camera (bench preset 1020x767, 5 Hz) served over GigE Vision on
# loopback, one nirtrack-capture each, a subscriber counting every frame of
# each stream. Reports capture -> published overhead (p50/p99 over the last
# 1024 frames, from ServiceStatus) and frames missing, incomplete and lost.
#
#   bench/capture/run.sh [BUILD_DIR] [SECONDS] [PRESET]   (default: build, 120, bench)
#
# Needs the loopback addresses of deploy/bench-network.sh (root once).
# NIRTRACK_DATA_SHARING=1 measures with Fast DDS data-sharing (off by default).
set -euo pipefail
case "${1:-}" in
  -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
  --version) echo "$(basename "$0") (nirtrack $(cat "$(dirname "$0")/../../VERSION" 2>/dev/null || echo unknown))"; exit 0 ;;
esac
here=$(cd "$(dirname "$0")/../.." && pwd)
build=${1:-$here/build}
seconds=${2:-120}
preset=${3:-bench}
bin=$build/services
out=${OUT:-$build/bench-capture}
mkdir -p "$out"
domain=${NIRTRACK_BENCH_DOMAIN:-61}
export FASTRTPS_DEFAULT_PROFILES_FILE=$here/deploy/dds/profiles.xml
pids=()
trap 'kill "${pids[@]}" 2>/dev/null || true; wait 2>/dev/null || true' EXIT
"$bin/sim/nirtrack-sim" --domain $domain --output-dir "$out/bench" --set sim.nir_address=127.0.0.14 \
  --set sim.plenoptic_address=127.0.0.15 --set sim.nir_serial=B14 --set sim.plenoptic_serial=B15 \
  --set plenoptic.preset="$preset" --log-level warn >"$out/sim.log" 2>&1 &
pids+=($!)
sleep 2
"$bin/capture/nirtrack-capture" --domain $domain --camera B14 --instance capture-nir --log-level warn \
  >"$out/capture-nir.log" 2>&1 &
pids+=($!)
"$bin/capture/nirtrack-capture" --domain $domain --camera B15 --instance capture-plenoptic --name plenoptic \
  --topic plenoptic/raw --set camera.frame_rate_hz=5 --exposure 20000 --gain 10 --log-level warn \
  >"$out/capture-plenoptic.log" 2>&1 &
pids+=($!)
sleep 3
"$bin/cli/nirtrack" status --domain $domain --json --watch >"$out/status.jsonl" 2>/dev/null &
watch=$!
pids+=($watch)
"$bin/probe/nirtrack-probe" --mode subscribe --domain $domain --instance count-nir --set probe.image_topic=nir/image \
  --set probe.marker_rate_hz=0 --set probe.check_pixels=false --set probe.duration_s="$seconds" \
  --report "$out/nir.json" --log-level warn &
a=$!
"$bin/probe/nirtrack-probe" --mode subscribe --domain $domain --instance count-raw --set probe.image_topic=plenoptic/raw \
  --set probe.marker_rate_hz=0 --set probe.check_pixels=false --set probe.duration_s="$seconds" \
  --report "$out/raw.json" --log-level warn &
b=$!
wait $a $b || true
sleep 1.5
kill -INT $watch; wait $watch 2>/dev/null || true
python3 - "$out" "$seconds" <<'PY'
import json, sys
out, seconds = sys.argv[1], float(sys.argv[2])
last = {}
for l in open(out + "/status.jsonl"):
    d = json.loads(l)
    last[d["instance"]] = d
print("| stream | frames received by the subscriber | lost (seq gaps) | camera frames missing | incomplete | capture->publish p50 ms | p99 ms |")
print("|---|---|---|---|---|---|---|")
for inst, rep, name in (("capture-nir", "nir.json", "nir/image 2048x1088 @ 20 Hz"), ("capture-plenoptic", "raw.json", "plenoptic/raw @ 5 Hz")):
    s = last[inst]
    c = {x["name"]: x["value"] for x in s["counters"]}
    r = json.load(open(out + "/" + rep))["images"]
    print(f"| {name} | {r['received']} in {seconds:.0f} s | {r['lost']} | {c.get('frames.missing', 0)} | "
          f"{c.get('frames.incomplete', 0)} | {s['latency_p50_ms']:.3f} | {s['latency_p99_ms']:.3f} |")
PY
