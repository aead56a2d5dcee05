#!/usr/bin/env bash
# The main job. Until the virtual bench and the tracker exist (issues 3 and 5)
# this runs the smallest real pipeline: a publisher process sends 2048x1088
# NIR frames and marker arrays (known trajectories) at 20 Hz over DDS, a
# second process receives them and prints every marker with its error against
# the known position and the transport latency, then the service table and a
# loss/latency summary.
#   deploy/demo.sh [SECONDS]        (default 10)
set -euo pipefail
case "${1:-}" in
  -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
  --version) echo "$(basename "$0") (nirtrack $(cat "$(dirname "$0")/../VERSION" 2>/dev/null || echo unknown))"; exit 0 ;;
esac
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=${1:-10}
"$root/deploy/install-deps.sh"
"$root/deploy/build.sh" >/dev/null
bin=$root/build/services
export FASTRTPS_DEFAULT_PROFILES_FILE=$root/deploy/dds/profiles.xml
domain=${NIRTRACK_DOMAIN:-0}
count=$((seconds * 20))
work=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$work"' EXIT
"$bin/probe/nirtrack-probe" --mode subscribe --domain "$domain" --instance demo-receiver --count $count \
  --set probe.print_markers=true --report "$work/report.json" --log-level warn &
sub=$!
"$bin/probe/nirtrack-probe" --mode publish --domain "$domain" --instance demo-sender --count $count \
  --set probe.wait_readers=1 --set probe.linger_ms=3000 --log-level warn &
sleep $((seconds > 4 ? seconds - 2 : 2))
echo "=== nirtrack status"
"$bin/cli/nirtrack" status --domain "$domain" --wait 1.5
wait $sub
echo "=== summary (receiver)"
python3 - "$work/report.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
for k in ("images", "markers"):
    s = d[k]
    print(f"{k:8s} received {s['received']:5d}  lost {s['lost']}  corrupt {s['corrupt']}  "
          f"latency p50 {s['latency_p50_ms']:.3f} ms  p99 {s['latency_p99_ms']:.3f} ms  max {s['latency_max_ms']:.3f} ms")
print(f"marker position error (max) {d['markers']['max_error_mm']:.3f} mm")
PY
