#!/usr/bin/env bash
# Transport benchmark: two processes on this host, publish -> callback latency
# (p50/p99/max) and loss for
#   2048x1088 mono8 at 20 Hz, 2048x1088 at 100 Hz, 4080x3068 at 5 Hz.
#
#   bench/transport/run.sh [BUILD_DIR] [SECONDS]     (default: build, 120)
#
# The plain cases go through the shared-memory profile (nirtrack.participant.shm_udp);
# NIRTRACK_BENCH_UDP=1 adds the same frames over UDP on loopback, which is what the
# default profile nirtrack.participant does on one host (and what crosses between hosts). NIRTRACK_DATA_SHARING=1 measures
# with Fast DDS data-sharing (off by default, docs/decisions/0007-data-sharing-only-when-asked.md). Prints one Markdown table row per case; raw JSON reports in $OUT (default
# build/bench-transport).
set -euo pipefail
case "${1:-}" in
  -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
  --version) echo "$(basename "$0") (nirtrack $(cat "$(dirname "$0")/../../VERSION" 2>/dev/null || echo unknown))"; exit 0 ;;
esac
here=$(cd "$(dirname "$0")/../.." && pwd)
build=${1:-$here/build}
seconds=${2:-120}
probe=$build/services/probe/nirtrack-probe
out=${OUT:-$build/bench-transport}
mkdir -p "$out"
domain=${NIRTRACK_BENCH_DOMAIN:-60}
export FASTRTPS_DEFAULT_PROFILES_FILE=$here/deploy/dds/profiles.xml

run_case() {  # name width height rate [participant profile]
  local name=$1 w=$2 h=$3 rate=$4 profile=${5:-nirtrack.participant.shm_udp}
  local count
  count=$(python3 -c "print(int($rate * $seconds))")
  "$probe" --mode subscribe --domain $domain --instance bench-sub --count "$count" \
    --set probe.width_px=$w --set probe.height_px=$h --set probe.image_rate_hz=$rate \
    --set probe.marker_rate_hz=0 --set probe.wait_timeout_s=30 --report "$out/$name.json" \
    --set dds.participant_profile="$profile" --log-level warn &
  local sub=$!
  "$probe" --mode publish --domain $domain --instance bench-pub --count "$count" \
    --set probe.width_px=$w --set probe.height_px=$h --set probe.image_rate_hz=$rate \
    --set probe.marker_rate_hz=0 --set probe.wait_readers=1 --set dds.participant_profile="$profile" \
    --log-level warn
  wait $sub || true
  python3 - "$out/$name.json" "$name" "$count" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))["images"]
print(f"| {sys.argv[2]} | {sys.argv[3]} | {d['received']} | {d['lost']} | {d['corrupt']} | "
      f"{d['latency_p50_ms']:.3f} | {d['latency_p99_ms']:.3f} | {d['latency_max_ms']:.3f} |")
PY
}

echo "| case | sent | received | lost | corrupt | p50 ms | p99 ms | max ms |"
echo "|---|---|---|---|---|---|---|---|"
run_case "2048x1088 mono8 @ 20 Hz" 2048 1088 20
run_case "2048x1088 mono8 @ 100 Hz" 2048 1088 100
run_case "4080x3068 mono8 @ 5 Hz" 4080 3068 5
if [[ "${NIRTRACK_BENCH_UDP:-0}" == 1 ]]; then
  run_case "2048x1088 mono8 @ 20 Hz, UDP loopback" 2048 1088 20 nirtrack.participant
  run_case "4080x3068 mono8 @ 5 Hz, UDP loopback" 4080 3068 5 nirtrack.participant
fi
