#!/usr/bin/env bash
# The registered error of the whole pipeline over DDS (nirtrack-eval --tools: no fit on the run),
# per condition and seed, one run at a time, and a table of the tool's figures with their spread
# over the seeds (docs/performance.md, "The registered error").
#
#   bench/eval/registered.sh [--preset realistic|ideal] [--seeds "1 2 3"] [--conditions "static 10mm"]
#                            [--seconds N] [--calibration truth|DIR] [--depth service|oracle] [--out DIR]
#                            [--depth-set K=V]... [--track-set K=V]...
#     --preset       the bench's preset (default realistic)
#     --seeds        the bench's seeds (default "1 2 3 4 5")
#     --conditions   of static, 1mm, 10mm, blood, tissue (default "static 10mm"): the paper's Table I
#     --seconds      evaluated per run, after 5 s left out (default 20)
#     --calibration  truth: the bench's true calibration files; DIR: a calibration directory that
#                    nirtrack-calibrate made (deploy/calibrate-bench.sh), served by calibrate serve
#                    (default truth)
#     --depth        service: nirtrack-depth (default); oracle: the bench's own depth
#     --out          the runs' folders (default build/registered); each has the logs, run.mcap,
#                    eval.txt/json, series.csv and plot.png/svg
# Runs as separate processes on one DDS domain ($NIRTRACK_DOMAIN, default 75): nothing else may
# run on it. Needs the build (deploy/build.sh). About (seconds + 12) s per run.
set -euo pipefail
case "${1:-}" in
  -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
esac
root=$(cd "$(dirname "$0")/../.." && pwd)
bin=${NIRTRACK_BIN:-$root/build/services}
preset=realistic seeds="1 2 3 4 5" conditions="static 10mm" secs=20 calibration=truth depth=service
out=$root/build/registered depth_sets=() track_sets=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --preset) preset=$2; shift 2 ;;
    --seeds) seeds=$2; shift 2 ;;
    --conditions) conditions=$2; shift 2 ;;
    --seconds) secs=$2; shift 2 ;;
    --calibration) calibration=$2; shift 2 ;;
    --depth) depth=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --depth-set) depth_sets+=(--set "$2"); shift 2 ;;
    --track-set) track_sets+=(--set "$2"); shift 2 ;;
    *) echo "registered.sh: unknown argument '$1' (--help)" >&2; exit 2 ;;
  esac
done
[[ $depth == service || $depth == oracle ]] || { echo "registered.sh: --depth service|oracle" >&2; exit 2; }
if [[ $calibration != truth && ! -f $calibration/current/nir.yaml ]]; then
  echo "registered.sh: --calibration $calibration: no calibration directory (no current/nir.yaml)" >&2
  exit 2
fi
export FASTRTPS_DEFAULT_PROFILES_FILE=${FASTRTPS_DEFAULT_PROFILES_FILE:-$root/deploy/dds/profiles.xml}
domain=${NIRTRACK_DOMAIN:-75}
pids=()
trap 'kill "${pids[@]}" 2>/dev/null || true; wait 2>/dev/null || true' EXIT
scenario_of() {
  case "$1" in
    static) echo paper-static.yaml ;; 1mm) echo paper-1mm.yaml ;; 10mm) echo paper-10mm.yaml ;;
    blood) echo paper-blood.yaml ;; tissue) echo paper-tissue.yaml ;;
    *) echo "registered.sh: unknown condition '$1'" >&2; exit 2 ;;
  esac
}
wait_log() {  # FILE PATTERN SECONDS
  local i
  for ((i = 0; i < $3 * 10; ++i)); do grep -q "$2" "$1" 2>/dev/null && return 0; sleep 0.1; done
  echo "registered.sh: $(basename "$1" .log) did not log '$2' within $3 s (see $1)" >&2
  return 1
}
runs=()
for cond in $conditions; do
  scenario=$(scenario_of "$cond")
  for seed in $seeds; do
    dir=$out/$preset-$cond-s$seed
    rm -rf "$dir"; mkdir -p "$dir"
    fastdds shm clean >/dev/null 2>&1 || true
    pids=()
    "$bin/sim/nirtrack-sim" --preset "$preset" --seed "$seed" --domain "$domain" \
      --config "$root/deploy/scenarios/$scenario" --output-dir "$dir/bench" --set 'sim.gige_cameras=[]' \
      --set sim.publish_frames=true --set sim.oracle_depth=$([[ $depth == oracle ]] && echo true || echo false) \
      --duration $((secs + 60)) >"$dir/sim.log" 2>&1 &
    pids+=($!)
    wait_log "$dir/sim.log" "bench running" 30
    calsets=()
    if [[ $calibration == truth ]]; then
      c=$dir/bench/calibration
      calsets=(--set "calibration.files=[$c/nir.yaml,$c/nir_T_plenoptic.yaml,$c/world_T_nir.yaml]")
    else
      "$bin/calibrate/nirtrack-calibrate" serve --domain "$domain" --dir "$calibration" >"$dir/calibrate.log" 2>&1 &
      pids+=($!); sleep 0.7
    fi
    if [[ $depth == service ]]; then
      "$bin/depth/nirtrack-depth" --domain "$domain" --mode targeted ${depth_sets[@]+"${depth_sets[@]}"} \
        >"$dir/depth.log" 2>&1 &
      pids+=($!); sleep 0.7
    fi
    "$bin/record/nirtrack-record" --domain "$domain" --out "$dir/run.mcap" \
      --set 'record.topics=[tracking/markers,sim/robot,calibration/registration,system/status]' >"$dir/record.log" 2>&1 &
    rec=$!; pids+=($rec); sleep 0.7
    "$bin/track/nirtrack-track" --domain "$domain" --tools "$dir/bench/fixture.yaml" ${calsets[@]+"${calsets[@]}"} \
      ${track_sets[@]+"${track_sets[@]}"} >"$dir/track.log" 2>&1 &
    pids+=($!)
    wait_log "$dir/track.log" "3D available" 60
    sleep $((secs + 5))
    kill -INT "$rec"; wait "$rec" || echo "registered.sh: $cond seed $seed: the recorder exited $?" >&2
    kill -INT "${pids[@]}" 2>/dev/null || true
    wait "${pids[@]}" 2>/dev/null || true
    pids=()
    flange=()  # a run on the bench's true files: the recording carries no flange_T_fixture
    [[ $calibration == truth && -f $dir/bench/calibration/flange_T_fixture.yaml ]] &&
      flange=(--flange-offset "$dir/bench/calibration/flange_T_fixture.yaml")
    "$bin/eval/nirtrack-eval" "$dir/run.mcap" --label "$preset $cond seed $seed" --skip 5 \
      --tools "$dir/bench/fixture.yaml" ${flange[@]+"${flange[@]}"} --json "$dir/eval.json" \
      --series "$dir/series.csv" >"$dir/eval.txt" 2>&1 ||
      { echo "registered.sh: $cond seed $seed: nirtrack-eval failed: $(tail -1 "$dir/eval.txt")" >&2; exit 1; }
    "$root/tools/plot_run.py" "$dir/series.csv" "$dir/plot" --title "$preset, $cond, seed $seed" ||
      echo "registered.sh: $cond seed $seed: tools/plot_run.py failed" >&2
    runs+=("$cond|$seed|$dir/eval.json")
    echo "registered.sh: $preset $cond seed $seed done ($dir)" >&2
  done
done
python3 - "$preset" "$calibration" "$depth" "${runs[@]}" <<'PY'
import json, sys
preset, calibration, depth, runs = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]
by = {}
for r in runs:
    cond, seed, path = r.split("|")
    tool = json.load(open(path))["registered"]["tool"]
    by.setdefault(cond, []).append((int(seed), tool))
print("\nThe tool's registered error, mm (%s preset; calibration: %s; depth: %s)\n" % (preset, calibration, depth))
print("| condition | seed | at exposure: RMSE | bias X, Y, Z (NIR) | spread | p95 | > 1 mm | at arrival: RMSE |")
print("|---|---|---|---|---|---|---|---|")
span = lambda v: "%.3f (%.3f..%.3f)" % (sum(v) / len(v), min(v), max(v))
for cond, rows in by.items():
    for seed, t in sorted(rows, key=lambda x: x[0]):
        e, a = t["at_exposure"], t["at_arrival"]
        print("| %s | %d | %.3f | %+.2f, %+.2f, %+.2f | %.3f | %.3f | %.1f %% | %.3f |" % (
            cond, seed, e["rmse_mm"], *e["bias_mm"], e["spread_norm_mm"], e["p95_mm"], 100 * e["gross_fraction"],
            a["rmse_mm"]))
    if len(rows) > 1:
        e = [t["at_exposure"]["rmse_mm"] for _, t in rows]
        a = [t["at_arrival"]["rmse_mm"] for _, t in rows]
        print("| %s | mean (min..max) | **%s** | | | | | **%s** |" % (cond, span(e), span(a)))
PY
