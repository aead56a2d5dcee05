#!/usr/bin/env bash
# Recorder benchmark: 20 Hz 2048x1088 NIR frames (2.2 MB) plus 5 Hz
# 4080x3068 raw plenoptic frames (12.5 MB), about 107 MB/s, recorded with lz4
# for SECONDS; reports drops, what DDS lost, the recorder's CPU use, the
# compression ratio and the write rate.
#
#   bench/record/run.sh [BUILD_DIR] [SECONDS]      (default: build, 120)
#   NIRTRACK_BENCH_COMPRESSION=zstd bench/record/run.sh     (lz4, zstd or none)
#
# 1. The source: the bench renders the full-size plenoptic preset slowed down
#    (clock.speed_factor) while nirtrack-record keeps 2 s of bench time of both
#    cameras (real rendered images, so lz4 sees realistic content).
# 2. The run: nirtrack-replay loops that recording at the cameras' own cadence
#    (paced by exposure stamps, restamped, renumbered) into a second
#    nirtrack-record, which writes lz4 MCAP for SECONDS.
# Output in $OUT (default BUILD_DIR/bench-record): the recorder's stats JSON,
# `nirtrack-record info` of the file (the file itself is deleted: ~13 GB), and a
# Markdown row on stdout. Needs ~15 GB free disk.
set -euo pipefail
case "${1:-}" in
  -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
  --version) echo "$(basename "$0") (nirtrack $(cat "$(dirname "$0")/../../VERSION" 2>/dev/null || echo unknown))"; exit 0 ;;
esac
here=$(cd "$(dirname "$0")/../.." && pwd)
build=${1:-$here/build}
seconds=${2:-120}
compression=${NIRTRACK_BENCH_COMPRESSION:-lz4}
bin=$build/services
out=${OUT:-$build/bench-record}
domain=${NIRTRACK_BENCH_DOMAIN:-63}
export FASTRTPS_DEFAULT_PROFILES_FILE=$here/deploy/dds/profiles.xml
rm -rf "$out"
mkdir -p "$out"
trap 'kill $(jobs -p) 2>/dev/null || true; wait 2>/dev/null || true' EXIT

echo "record bench: rendering the source (full-size plenoptic preset, slowed down)" >&2
"$bin/sim/nirtrack-sim" --domain "$domain" --output-dir "$out/bench" --set 'sim.gige_cameras=[]' \
  --set sim.publish_frames=true --set sim.references=false --set plenoptic.preset=full \
  --set clock.speed_factor=0.05 --log-level warn >"$out/sim.log" 2>&1 &
sim=$!
"$bin/record/nirtrack-record" --domain "$domain" --instance bench-source --out "$out/source.mcap" \
  --set 'record.topics=[nir/image,plenoptic/raw]' --set record.compression=none --log-level warn \
  >"$out/source.log" 2>&1 &
src=$!
# 2 s of bench time = 40 NIR and 10 raw frames
for _ in $(seq 600); do
  sleep 1
  if "$bin/cli/nirtrack" status --domain "$domain" --json --wait 1 2>/dev/null |
     python3 -c "
import json,sys
for l in sys.stdin:
    s=json.loads(l)
    if s['instance']=='bench-source':
        c={x['topic']:x['count'] for x in s['inputs']}
        sys.exit(0 if c.get('plenoptic/raw',0)>=10 and c.get('nir/image',0)>=40 else 1)
sys.exit(1)"; then break; fi
done
kill -INT $src; wait $src
kill -INT $sim; wait $sim || true
"$bin/record/nirtrack-record" info "$out/source.mcap" >"$out/source_info.txt"
grep -E "nir/image |plenoptic/raw " "$out/source_info.txt" >&2

echo "record bench: recording for $seconds s" >&2
run_domain=$((domain + 1))
"$bin/record/nirtrack-record" --domain "$run_domain" --instance bench-recorder --out "$out/bench.mcap" \
  --set 'record.topics=[nir/image,plenoptic/raw]' --set record.compression="$compression" \
  --set record.stats_file="$out/stats.json" --log-level warn >"$out/record.log" 2>&1 &
rec=$!
sleep 1
"$bin/record/nirtrack-replay" --domain "$run_domain" "$out/source.mcap" --loop true --set replay.pace_by_stamp=true \
  --set replay.restamp=true --set 'replay.wait_for_readers=[nir/image,plenoptic/raw]' --log-level warn \
  >"$out/replay.log" 2>&1 &
play=$!
sleep "$seconds"
replay_cpu=$(awk '{print ($14 + $15) / 100}' /proc/$play/stat)
kill -INT $rec; wait $rec || echo "record bench: recorder exit $?" >&2
kill -INT $play; wait $play || true
"$bin/record/nirtrack-record" info "$out/bench.mcap" --json >"$out/info.json"
"$bin/record/nirtrack-record" info "$out/bench.mcap" >"$out/info.txt"
rm -f "$out/bench.mcap" "$out/source.mcap"
python3 - "$out/stats.json" "$out/info.json" "$replay_cpu" "$seconds" "$compression" <<'PY'
import json, sys
st, info = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
replay_cpu, seconds, compression = float(sys.argv[3]), float(sys.argv[4]), sys.argv[5]
t = st["topics"]
ch = {c["topic"]: c for c in info["channels"]}
lz = info["compression"].get(compression, {})
dur = info["duration_s"]
mbps_in = (lz.get("uncompressed_bytes", 0)) / dur / 1e6 if dur else 0
mbps_out = (lz.get("compressed_bytes", 0)) / dur / 1e6 if dur else 0
row = {
    "seconds": round(dur, 1),
    "nir_hz": round(ch["nir/image"]["rate_hz"], 2), "raw_hz": round(ch["plenoptic/raw"]["rate_hz"], 2),
    "in_MBps": round(mbps_in, 1), "written_MBps": round(mbps_out, 1),
    "compression": compression,
    "ratio": round(lz.get("compressed_bytes", 0) / max(1, lz.get("uncompressed_bytes", 1)), 3),
    "dropped": st["dropped_queue_full"] + st["dropped_stopped"],
    "dds_lost": sum(v["lost"] for v in t.values()),
    "queue_peak_MB": round(st["queue_peak_bytes"] / 1e6, 1),
    "recorder_cpu_cores": round(st["cpu_s"] / st["wall_s"], 3),
    "replay_cpu_cores": round(replay_cpu / seconds, 3),
}
json.dump(row, open(sys.argv[1].replace("stats.json", "row.json"), "w"))
print("| %(seconds)s s | %(nir_hz)s / %(raw_hz)s Hz | %(in_MBps)s MB/s | %(written_MBps)s MB/s (%(compression)s %(ratio)s) | "
      "%(dropped)d | %(dds_lost)d | %(queue_peak_MB)s MB | %(recorder_cpu_cores)s cores | %(replay_cpu_cores)s cores |" % row)
PY
