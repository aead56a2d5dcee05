#!/usr/bin/env bash
# The main job: the whole pipeline on the virtual bench for one condition.
#   The virtual bench (nirtrack-sim) renders the paper's tool test at 10 mm/s
#   (4 markers) and serves its NIR and plenoptic cameras as GigE Vision cameras
#   on loopback; two nirtrack-capture services stream them onto DDS;
#   nirtrack-depth computes depth from the raw micro-lens images (targeted at
#   the markers, CPU); nirtrack-track tracks the markers in 3D. A bench-only
#   demo, without DDS Security: the bench's TRUE calibration files stand in for
#   nirtrack-calibrate (its board + robot workflows take 2-4 min;
#   deploy/calibrate-bench.sh runs them, and deploy/deployments/bench-one-host.yaml
#   runs the bench secured on that calibration: docs/deployment.md). The demo prints
#   the live tracked markers (twice a second: a table refreshed in place on a
#   terminal, short rows otherwise; tools/live_markers.py), the service table, then the
#   error table of the run by the paper's protocol (nirtrack-eval on the
#   recording: tool and markers against the robot, as Tables I-II), bench
#   diagnostics against the ground truth (2D px, 3D mm, identity swaps) and
#   the tool-pose fit, and a plot of the registered error (plot.png, plot.svg;
#   tools/plot_run.py); nirtrack-record keeps the run (every
#   topic but the 12.5 MB raw plenoptic frames) in run.mcap, which Foxglove
#   opens and nirtrack-replay replays; files stay in the printed folder.
#   deploy/demo.sh [SECONDS]        (default 20; needs root or sudo once for
#                                    the bench's loopback addresses)
#   NIRTRACK_DEMO_MODE=hybrid deploy/demo.sh   the paper's hybrid 2D/3D instead
#   NIRTRACK_DEMO_DEPTH=oracle deploy/demo.sh  the bench's true depth (published 150 ms late,
#                                    like a computation) instead of nirtrack-depth
#   NIRTRACK_DEMO_PREDICT=1 deploy/demo.sh     the tracker predicts its positions to the
#                                    publish time (track.predict_to_publish): less lag at arrival
#   The web console (nirtrack-console) runs beside it on http://127.0.0.1:8080/
#   (NIRTRACK_DEMO_CONSOLE_PORT); the demo prints its URL with the command token.
#   The full experiment set (Tables I-II, Figs. 6-7, speeds): deploy/experiments.sh
set -euo pipefail
case "${1:-}" in
  -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
  --version) echo "$(basename "$0") (nirtrack $(cat "$(dirname "$0")/../VERSION" 2>/dev/null || echo unknown))"; exit 0 ;;
esac
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=${1:-20}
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

echo "=== virtual bench -> GigE Vision -> nirtrack-capture x2 -> nirtrack-depth -> nirtrack-track (paper tool test, 10 mm/s)"
mode=${NIRTRACK_DEMO_MODE:-fused}
depth_from=${NIRTRACK_DEMO_DEPTH:-service}
oracle=true
[[ $depth_from == service ]] && oracle=false
out=${NIRTRACK_DEMO_OUT:-$root/demo-out}
rm -rf "$out"
mkdir -p "$out"
"$bin/sim/nirtrack-sim" --domain "$domain" --config "$root/deploy/scenarios/paper-10mm.yaml" \
  --output-dir "$out/bench" --set sim.nir_serial=DEMO-NIR --set sim.plenoptic_serial=DEMO-PLEN \
  --set sim.oracle_depth=$oracle --log-level warn >"$out/sim.log" 2>&1 &
sleep 2
"$bin/capture/nirtrack-capture" --domain "$domain" --camera DEMO-NIR --instance capture-nir --log-level warn \
  >"$out/capture-nir.log" 2>&1 &
"$bin/capture/nirtrack-capture" --domain "$domain" --camera DEMO-PLEN --instance capture-plenoptic --name plenoptic \
  --topic plenoptic/raw --set camera.frame_rate_hz=5 --exposure 20000 --gain 10 --log-level warn \
  >"$out/capture-plenoptic.log" 2>&1 &
if [[ $depth_from == service ]]; then
  "$bin/depth/nirtrack-depth" --domain "$domain" --mode targeted --log-level warn >"$out/depth.log" 2>&1 &
fi
cal=$out/bench/calibration
echo "demo: bench only: the tracker reads the bench's true calibration files ($cal), not a nirtrack-calibrate calibration" >&2
track_sets=()
[[ ${NIRTRACK_DEMO_PREDICT:-0} == 1 ]] && track_sets=(--set track.predict_to_publish=true)
"$bin/track/nirtrack-track" --domain "$domain" --mode "$mode" --tools "$out/bench/fixture.yaml" \
  --set "calibration.files=[$cal/nir.yaml,$cal/nir_T_plenoptic.yaml,$cal/world_T_nir.yaml]" \
  ${track_sets[@]+"${track_sets[@]}"} >"$out/track.log" 2>&1 &
"$bin/record/nirtrack-record" --domain "$domain" --out "$out/run.mcap" --set 'record.exclude_topics=[plenoptic/raw]' \
  --log-level warn >"$out/record.log" 2>&1 &
rec=$!
"$bin/console/nirtrack-console" --domain "$domain" --port "${NIRTRACK_DEMO_CONSOLE_PORT:-8080}" \
  --token-file "$out/console.token" >"$out/console.log" 2>&1 &
sleep 3
console_url=$(grep -o 'console on http://[^ ]*/' "$out/console.log" | head -1 | sed 's/console on //' || true)
[[ -n "$console_url" && -s "$out/console.token" ]] && console_url="$console_url#token=$(cat "$out/console.token")"
echo "--- operator console, open it in a browser during the run: ${console_url:-(did not start, see $out/console.log)}"
count=$((seconds * 20))
"$bin/cli/nirtrack" echo sim/ground_truth --domain "$domain" --json --count "$count" --timeout $((seconds + 10)) \
  >"$out/truth.jsonl" 2>/dev/null &
truth=$!
"$bin/cli/nirtrack" echo tracking/tools --domain "$domain" --json --count "$count" --timeout $((seconds + 10)) \
  >"$out/tools.jsonl" 2>/dev/null &
tools=$!
echo "--- live tracked markers (every 10th frame: twice a second; positions in the robot's base frame)"
"$bin/cli/nirtrack" echo tracking/markers --domain "$domain" --json --count "$count" --timeout $((seconds + 10)) \
  2>/dev/null | tee "$out/markers.jsonl" | python3 -u "$root/tools/live_markers.py" --every 10
wait $truth $tools || true
"$bin/cli/nirtrack" status --domain "$domain" --wait 1.5
kill -INT $rec 2>/dev/null || true
wait $rec 2>/dev/null || echo "demo: the recorder did not stop cleanly (see $out/record.log)"
kill $(jobs -p) 2>/dev/null || true
wait 2>/dev/null || true
echo "=== errors of this run (mode $mode, depth: $depth_from), the paper's protocol on the recording (nirtrack-eval):"
echo "    aligned to the robot's path, RMSE to the robot point closest in time (95% one-sided CI), in the NIR frame;"
echo "    then the registered error: no fit, against where the robot and the fixture's layout put each marker"
flange=()  # the realistic bench's robot reports its flange: the fixture's true offset on it
[[ -f $cal/flange_T_fixture.yaml ]] && flange=(--flange-offset "$cal/flange_T_fixture.yaml")
"$bin/eval/nirtrack-eval" "$out/run.mcap" --label "paper tool test, 10 mm/s" --json "$out/eval.json" --md "$out/eval.md" \
  --series "$out/series.csv" --tools "$out/bench/fixture.yaml" ${flange[@]+"${flange[@]}"} || echo "demo: nirtrack-eval failed"
[[ -s $out/series.csv ]] && { "$root/tools/plot_run.py" "$out/series.csv" "$out/plot" --title "paper tool test, 10 mm/s" ||
  echo "demo: tools/plot_run.py failed"; }
echo "=== bench diagnostics against the bench's ground truth (not available on real hardware)"
python3 "$root/tools/compare_truth.py" "$out/markers.jsonl" "$out/truth.jsonl" --skip-s 1
python3 - "$out/tools.jsonl" <<'PY'
import json, sys
tools = [json.loads(l) for l in open(sys.argv[1]) if l.startswith("{")]
fits = [t["tools"][0] for t in tools if t["tools"] and t["tools"][0]["valid"]]
if fits:
    rms = sorted(f["fit_rms_mm"] for f in fits)
    print("tool 'fixture': valid pose in %d of %d frames, fit RMS median %.3f mm, max %.3f mm"
          % (len(fits), len(tools), rms[len(rms) // 2], rms[-1]))
else:
    print("tool 'fixture': no valid pose")
PY
echo "=== the recording ($out/run.mcap; open it in Foxglove, or: build/services/record/nirtrack-replay $out/run.mcap)"
"$bin/record/nirtrack-record" info "$out/run.mcap" | sed -n '/^duration/p;/^compression/,/^schemas/p' || true
echo "(files: $out)"
