#!/usr/bin/env bash
# The main job, as far as the system goes today (tracking, depth and
# evaluation come with issues 5-9):
#   1. the virtual bench (nirtrack-sim) renders the paper's tool test at 10 mm/s
#      and serves its NIR and plenoptic cameras as GigE Vision cameras on
#      loopback; two nirtrack-capture services stream them onto DDS; the demo
#      prints the stream rates, the service table and the bench's ground-truth
#      markers (what the tracker will have to find);
#   2. the marker topic end to end: a publisher sends marker arrays with known
#      trajectories, a second process receives them and prints every marker
#      with its error and latency, then a loss/latency summary.
#   deploy/demo.sh [SECONDS]        (default 10; needs root or sudo once for
#                                    the bench's loopback addresses)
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
work=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; wait 2>/dev/null || true; rm -rf "$work"' EXIT
sudo_cmd=()
[[ $(id -u) -eq 0 ]] || sudo_cmd=(sudo)
"${sudo_cmd[@]}" "$root/deploy/bench-network.sh" >/dev/null

echo "=== 1. virtual bench -> GigE Vision -> nirtrack-capture -> DDS (paper tool test, 10 mm/s)"
"$bin/sim/nirtrack-sim" --domain "$domain" --config "$root/deploy/scenarios/paper-10mm.yaml" \
  --output-dir "$work/bench" --set sim.nir_serial=DEMO-NIR --set sim.plenoptic_serial=DEMO-PLEN \
  --log-level warn >"$work/sim.log" 2>&1 &
sleep 2
"$bin/capture/nirtrack-capture" --domain "$domain" --camera DEMO-NIR --instance capture-nir --log-level warn \
  >"$work/capture-nir.log" 2>&1 &
"$bin/capture/nirtrack-capture" --domain "$domain" --camera DEMO-PLEN --instance capture-plenoptic --name plenoptic \
  --topic plenoptic/raw --set camera.frame_rate_hz=5 --exposure 20000 --gain 10 --log-level warn \
  >"$work/capture-plenoptic.log" 2>&1 &
sleep 3
"$bin/cli/nirtrack" hz nir/image --domain "$domain" --duration 2 | tail -1
"$bin/cli/nirtrack" hz plenoptic/raw --domain "$domain" --duration 2 | tail -1
"$bin/cli/nirtrack" status --domain "$domain" --wait 1.5
echo "--- ground truth of one NIR frame (marker positions in the NIR camera frame, mm; projections, px)"
"$bin/cli/nirtrack" echo sim/ground_truth --domain "$domain" --count 1 --json --timeout 5 >"$work/truth.json"
python3 - "$work/truth.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
for m in d["markers"]:
    p = m["position_nir_mm"]
    print("marker %d: (%8.2f, %8.2f, %8.2f) mm  at (%7.2f, %7.2f) px  visibility %.2f"
          % (m["id"], p["x"], p["y"], p["z"], m["u_px"], m["v_px"], m["visibility"]))
PY
kill $(jobs -p) 2>/dev/null || true
wait 2>/dev/null || true

echo "=== 2. marker topic end to end (two processes, known trajectories)"
count=$((seconds * 20))
"$bin/probe/nirtrack-probe" --mode subscribe --domain "$domain" --instance demo-receiver --count $count \
  --set probe.print_markers=true --set probe.image_rate_hz=0 --report "$work/report.json" --log-level warn &
sub=$!
"$bin/probe/nirtrack-probe" --mode publish --domain "$domain" --instance demo-sender --count $count \
  --set probe.image_rate_hz=0 --set probe.wait_readers=1 --set probe.linger_ms=1000 --log-level error &
wait $sub
echo "=== summary (receiver)"
python3 - "$work/report.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))["markers"]
print(f"marker arrays received {s['received']}  lost {s['lost']}  latency p50 {s['latency_p50_ms']:.3f} ms  "
      f"p99 {s['latency_p99_ms']:.3f} ms  max {s['latency_max_ms']:.3f} ms  position error (max) {s['max_error_mm']:.3f} mm")
PY
