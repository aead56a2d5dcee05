#!/usr/bin/env bash
# The paper's experiments (seed paper Tables I and II) and beyond, on the
# virtual bench, with the whole distributed system per condition: nirtrack-sim
# (GigE Vision cameras on loopback), nirtrack-capture x2, nirtrack-depth
# (targeted, from the raw micro-images), nirtrack-track, nirtrack-record --
# separate processes over DDS -- then nirtrack-eval on each recording, and the
# tables (Markdown + CSV, beside the paper's numbers) and plots in docs/results/.
#
#   deploy/experiments.sh                    every condition (~45 min on 2 cores)
#   deploy/experiments.sh --only 1mm,10mm    some conditions (names or tables I, II, beyond, pred, F6, F7: --list)
#   deploy/experiments.sh --seconds 30       shorter runs
#   deploy/experiments.sh --quick            a representative subset in under 10 minutes: the calibration,
#                                            then static, 10 mm/s, blood, the tissue patch and 10 mm/s
#                                            predicted, 20 s each (the same as --only
#                                            static,10mm,blood,patch,10mm-pred --seconds 20)
#   deploy/experiments.sh --preset ideal     the first bench instead of the realistic one (docs/simulation.md)
#   deploy/experiments.sh --seed 4           another seed of the bench's random processes (default 1; tune
#                                            on 1-3, report 1-5)
#   deploy/experiments.sh --depth oracle     the bench's oracle depth instead of nirtrack-depth
#   deploy/experiments.sh --track-set depth.sample=centre   a tracker setting for every run (repeatable)
#   deploy/experiments.sh --depth-set depth.noise.model=off   a depth-service setting for every run and
#                                            the calibration (repeatable)
#   deploy/experiments.sh --sim-set realism.blood_flow_mm_s=0   a bench setting for every run (not the
#                                            calibration; repeatable): A/B of one of the bench's models
#   deploy/experiments.sh --nir-set camera.exposure_us=20000   an NIR capture setting for every run (not
#                                            the calibration; repeatable): the camera's exposure and gain
#   deploy/experiments.sh --calibration truth   the bench's true calibration files instead of nirtrack-calibrate
#   deploy/experiments.sh --calibration optics  nirtrack-calibrate with the still board's frames averaged
#                                            (depth.average_still: the metric model of the optics, not of
#                                            the single-frame depth; docs/calibration.md)
#   deploy/experiments.sh --only F6 --keep-calibration   rerun some, on the calibration of an earlier run
#   deploy/experiments.sh --out DIR --results DIR        elsewhere than build/experiments and docs/results
# Calibration (default `service`): first nirtrack-calibrate's board workflow on the bench
# checkerboard (NIR intrinsics, nir_T_plenoptic, the plenoptic metric model), then its robot
# workflow (world_T_nir from tracked fixture markers and the robot's poses), into
# build/experiments/calibration; every condition then runs `nirtrack-calibrate serve` on it, and
# the tracker and the depth service take the calibration from its durable topics, as in an
# operating room. `truth` reads the bench's true calibration from files (isolates the tracking).
#   deploy/experiments.sh --list
# Recordings keep the tracking, reference
# and status topics (no image streams: 2.5 GB a minute); they stay in
# build/experiments/. Progress goes to stderr.
set -euo pipefail
case "${1:-}" in
  -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
  --version) echo "$(basename "$0") (nirtrack $(cat "$(dirname "$0")/../VERSION" 2>/dev/null || echo unknown))"; exit 0 ;;
esac
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=60
preset=realistic
seed=1
only=""
depth=service
list=false
track_sets=()
depth_sets=()
nir_sets=()
sim_sets=()
calibration=service
keep_calibration=false
out=""
results=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --seconds) seconds=$2; shift 2 ;;
    --quick) only=static,10mm,blood,patch,10mm-pred; seconds=20; shift ;;
    --preset) preset=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --only) only=$2; shift 2 ;;
    --depth) depth=$2; shift 2 ;;
    --track-set) track_sets+=(--set "$2"); shift 2 ;;
    --depth-set) depth_sets+=(--set "$2"); shift 2 ;;
    --nir-set) nir_sets+=(--set "$2"); shift 2 ;;
    --sim-set) sim_sets+=(--set "$2"); shift 2 ;;
    --calibration) calibration=$2; shift 2 ;;
    --keep-calibration) keep_calibration=true; shift ;;
    --out) out=$2; shift 2 ;;
    --results) results=$2; shift 2 ;;
    --list) list=true; shift ;;
    *) echo "experiments: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
[[ $depth == service || $depth == oracle ]] || { echo "experiments: --depth service|oracle" >&2; exit 2; }
[[ $preset == realistic || $preset == ideal ]] || { echo "experiments: --preset realistic|ideal" >&2; exit 2; }
[[ $seed =~ ^[0-9]+$ ]] || { echo "experiments: --seed N (a whole number)" >&2; exit 2; }
[[ $calibration == service || $calibration == optics || $calibration == truth ]] ||
  { echo "experiments: --calibration service|optics|truth" >&2; exit 2; }
board_depth_sets=()  # the board workflow's depth service only
[[ $calibration == optics ]] && board_depth_sets=(--set depth.average_still=16)

# name | scenario | extra sim --set (comma-separated) | seconds (0: --seconds) | table | tracker --set (comma-separated)
conditions=(
  "static|paper-static.yaml||0|I"
  "1mm|paper-1mm.yaml||0|I"
  "5mm|paper-5mm.yaml||0|I"
  "10mm|paper-10mm.yaml||0|I"
  "blood|paper-blood.yaml||0|I"
  "tissue|paper-tissue.yaml||0|I"
  "patch|tissue-patch.yaml||0|II"
  "patch-blood|tissue-patch.yaml|occlusion.kind=blood|0|II"
  "patch-tissue|tissue-patch.yaml|occlusion.kind=tissue|0|II"
  "20mm|paper-10mm.yaml|motion.speed_mm_s=20|40|beyond"
  "50mm|paper-10mm.yaml|motion.speed_mm_s=50|30|beyond"
  "100mm|paper-10mm.yaml|motion.speed_mm_s=100|30|beyond"
  "cardiac|cardiac.yaml||30|beyond"
)
# The same with the tracker predicting each estimate to its publish time (track.predict_to_publish):
# what a robot acting on the stream at arrival gets without extrapolating itself.
for c in "static|paper-static.yaml||0" "1mm|paper-1mm.yaml||0" "5mm|paper-5mm.yaml||0" "10mm|paper-10mm.yaml||0" \
         "blood|paper-blood.yaml||0" "tissue|paper-tissue.yaml||0" "20mm|paper-10mm.yaml|motion.speed_mm_s=20|40" \
         "50mm|paper-10mm.yaml|motion.speed_mm_s=50|30" "100mm|paper-10mm.yaml|motion.speed_mm_s=100|30" \
         "cardiac|cardiac.yaml||30"; do
  IFS='|' read -r n sc ex se <<<"$c"
  conditions+=("$n-pred|$sc|$ex|$se|pred|track.predict_to_publish=true")
done
# Paper Fig. 6: update rate against the number of markers: full 3D, the paper's hybrid, ours (fused).
for n in 1 2 4 6 8 10; do
  for mode in full_3d hybrid fused; do
    conditions+=("rate-$n-$mode|paper-static.yaml|scene.marker_count=$n|15|F6|track.mode=$mode")
  done
done
# Paper Fig. 7: marker intensity over 7 days (the bench's dye ages as the paper measured: -26 % in 7 days).
for d in 0 1 2 3 4 5 6 7; do
  conditions+=("age-${d}d|paper-static.yaml|scene.marker_age_days=$d|12|F7|")
done
if $list; then
  for c in "${conditions[@]}"; do IFS='|' read -r n s e t tb ts <<<"$c"; echo "$n  (table $tb: $s ${e:+$e}${ts:+ tracker $ts})"; done
  exit 0
fi

"$root/deploy/install-deps.sh" >&2
"$root/deploy/build.sh" >/dev/null
bin=$root/build/services
export FASTRTPS_DEFAULT_PROFILES_FILE=$root/deploy/dds/profiles.xml
out=${out:-$root/build/experiments}
results=${results:-$root/docs/results}
mkdir -p "$out" "$results"
domain=${NIRTRACK_DOMAIN:-70}
sudo_cmd=()
[[ $(id -u) -eq 0 ]] || sudo_cmd=(sudo)
"${sudo_cmd[@]}" "$root/deploy/bench-network.sh" >/dev/null
fastdds shm clean >/dev/null 2>&1 || true
trap 'kill $(jobs -p) 2>/dev/null || true; wait 2>/dev/null || true' EXIT

caldir=$out/calibration
calibrate_system() {  # nirtrack-calibrate board, then robot, on the bench, into $caldir
  rm -rf "$caldir"
  local sets=()
  for ((k = 1; k < ${#depth_sets[@]}; k += 2)); do sets+=(--depth-set "${depth_sets[k]}"); done
  for ((k = 1; k < ${#board_depth_sets[@]}; k += 2)); do sets+=(--board-depth-set "${board_depth_sets[k]}"); done
  NIRTRACK_BIN=$bin "$root/deploy/calibrate-bench.sh" "$caldir" --domain "$domain" --work "$out/calibration-run" \
    --preset "$preset" --seed "$seed" \
    ${sets[@]+"${sets[@]}"} || exit 1
}

run_condition() {  # name scenario extra seconds tracker-sets table
  local name=$1 scenario=$2 extra=$3 secs=$4 dir=$out/$1
  rm -rf "$dir"; mkdir -p "$dir"
  local sets=(${sim_sets[@]+"${sim_sets[@]}"}) tsets=("${track_sets[@]}")
  IFS=',' read -ra kv <<<"$extra"
  for x in "${kv[@]}"; do [[ -n $x ]] && sets+=(--set "$x"); done
  IFS=',' read -ra kv <<<"$5"
  for x in "${kv[@]}"; do [[ -n $x ]] && tsets+=(--set "$x"); done
  local oracle=false
  [[ $depth == oracle ]] && oracle=true
  "$bin/sim/nirtrack-sim" --domain "$domain" --preset "$preset" --seed "$seed" \
    --config "$root/deploy/scenarios/$scenario" "${sets[@]}" \
    --output-dir "$dir/bench" --set sim.nir_serial=EXP-NIR --set sim.plenoptic_serial=EXP-PLEN \
    --set sim.oracle_depth=$oracle --log-level warn >"$dir/sim.log" 2>&1 &
  local pids=($!)
  for _ in $(seq 50); do [[ -f "$dir/bench/fixture.yaml" ]] && break; sleep 0.2; done
  sleep 1
  local calsets=()
  if [[ $calibration != truth ]]; then
    "$bin/calibrate/nirtrack-calibrate" serve --domain "$domain" --dir "$caldir" --log-level warn >"$dir/calibrate.log" 2>&1 &
    pids+=($!); sleep 0.7
  else
    local cal=$dir/bench/calibration
    calsets=(--set "calibration.files=[$cal/nir.yaml,$cal/nir_T_plenoptic.yaml,$cal/world_T_nir.yaml]")
  fi
  # One process at a time: participants that start at the same instant can race for shared-memory ports.
  "$bin/capture/nirtrack-capture" --domain "$domain" --camera EXP-NIR --instance capture-nir \
    ${nir_sets[@]+"${nir_sets[@]}"} --log-level warn >"$dir/capture-nir.log" 2>&1 &
  pids+=($!); sleep 0.7
  "$bin/capture/nirtrack-capture" --domain "$domain" --camera EXP-PLEN --instance capture-plenoptic --name plenoptic \
    --topic plenoptic/raw --set camera.frame_rate_hz=5 --exposure 20000 --gain 10 --log-level warn \
    >"$dir/capture-plenoptic.log" 2>&1 &
  pids+=($!); sleep 0.7
  if [[ $depth == service ]]; then
    "$bin/depth/nirtrack-depth" --domain "$domain" --mode targeted ${depth_sets[@]+"${depth_sets[@]}"} --log-level warn \
      >"$dir/depth.log" 2>&1 &
    pids+=($!); sleep 0.7
  fi
  "$bin/record/nirtrack-record" --domain "$domain" --out "$dir/run.mcap" --log-level warn \
    --set 'record.exclude_topics=[nir/image,plenoptic/raw,plenoptic/total_focus,plenoptic/depth,plenoptic/points]' \
    >"$dir/record.log" 2>&1 &
  local rec=$!
  sleep 0.7
  local tools=()  # a tool scene has a fixture file; the tissue patch has none; Fig. 6 tracks bare markers
  [[ $6 != F6 ]] && grep -q "position_mm" "$dir/bench/fixture.yaml" 2>/dev/null && tools=(--tools "$dir/bench/fixture.yaml")
  "$bin/track/nirtrack-track" --domain "$domain" "${tools[@]}" "${calsets[@]}" "${tsets[@]}" >"$dir/track.log" 2>&1 &
  pids+=($!)
  local i step
  for ((i = 0; i < secs; i += step)); do
    step=$((secs - i < 10 ? secs - i : 10))
    sleep "$step"
    echo "experiments: [$run/$selected] $name $((i + step))/$secs s" >&2
  done
  kill -INT $rec 2>/dev/null || true
  wait $rec 2>/dev/null || echo "experiments: $name: recorder exit $?" >&2
  kill -INT "${pids[@]}" 2>/dev/null || true
  wait "${pids[@]}" 2>/dev/null || true
  # The tissue patch's markers sit on its deforming surface, not at the robot's reference point.
  local eval_args=()
  [[ $6 == II ]] && eval_args=(--tool-offset-unknown)
  # The fixture's layout: the registered error (no fit on the run) of a tool scene.
  eval_args+=(${tools[@]+"${tools[@]}"})
  # On the bench's true calibration files the recording carries no flange_T_fixture: the bench's own.
  [[ $calibration == truth && -f $dir/bench/calibration/flange_T_fixture.yaml ]] &&
    eval_args+=(--flange-offset "$dir/bench/calibration/flange_T_fixture.yaml")
  "$bin/eval/nirtrack-eval" "$dir/run.mcap" --label "$name" --skip 3 ${eval_args[@]+"${eval_args[@]}"} \
    --json "$dir/eval.json" --md "$dir/eval.md" ${tools[@]+--series "$dir/series.csv"} >"$dir/eval.txt" 2>&1 ||
    echo "experiments: $name: nirtrack-eval failed: $(tail -1 "$dir/eval.txt")" >&2
  if [[ -s $dir/series.csv ]]; then  # the registered error over time and the trajectory (matplotlib)
    "$root/tools/plot_run.py" "$dir/series.csv" "$dir/plot" --title "$name" >&2 || echo "experiments: $name: plot_run.py failed" >&2
  fi
  if [[ $6 == II ]]; then
    # What a perfect measurement would score here: the patch's own deformation (from the bench's
    # ground truth, which nirtrack-eval never reads; for the results' text only).
    # And each marker's 3D error against its true position (tools/compare_truth.py).
    # The two are independent: truth_floor.py needs the fixture's pose, which the realistic bench's
    # robot does not report (it reports its flange); compare_truth.py needs only the markers.
    if node "$root/tests/js/mcap_dump.mjs" "$dir/run.mcap" sim/ground_truth >"$dir/truth.jsonl" 2>/dev/null &&
       node "$root/tests/js/mcap_dump.mjs" "$dir/run.mcap" tracking/markers >"$dir/markers.jsonl" 2>/dev/null; then
      python3 "$root/tools/compare_truth.py" "$dir/markers.jsonl" "$dir/truth.jsonl" --skip-s 3 --json \
        >"$dir/truth_markers.json" || echo "experiments: $name: tools/compare_truth.py failed" >&2
      node "$root/tests/js/mcap_dump.mjs" "$dir/run.mcap" sim/robot >"$dir/robot.jsonl" 2>/dev/null &&
        python3 "$root/tools/truth_floor.py" "$dir/robot.jsonl" "$dir/truth.jsonl" --skip-s 3 --json \
          >"$dir/truth_floor.json" 2>"$dir/truth_floor.err" ||
        echo "experiments: $name: no perfect-measurement floor: $(tail -1 "$dir/truth_floor.err" 2>/dev/null)" >&2
    else
      echo "experiments: $name: no comparison with the truth (node with tests/js: deploy/install-js-tools.sh)" >&2
    fi
    rm -f "$dir/robot.jsonl" "$dir/truth.jsonl" "$dir/markers.jsonl"
  fi
  sed -n 2,4p "$dir/eval.txt" | sed "s/^/  $name: /" >&2
}

wanted() {  # name: selected by --only (a name, or a table: I, II, beyond, pred, F6, F7)
  [[ -z $only || ",$only," == *",$1,"* || ",$only," == *",$2,"* ]]
}
selected=0
for c in "${conditions[@]}"; do
  IFS='|' read -r name scenario extra secs table tset <<<"$c"
  wanted "$name" "$table" && selected=$((selected + 1))
done
[[ $selected -gt 0 ]] || { echo "experiments: no condition matches --only $only (see --list)" >&2; exit 2; }
if [[ $calibration != truth ]]; then
  if $keep_calibration && [[ -e $caldir/current ]]; then
    echo "experiments: calibration: keeping $(readlink "$caldir/current") (--keep-calibration)" >&2
  else
    calibrate_system
  fi
fi
run=0
started=$(date +%s)
for c in "${conditions[@]}"; do
  IFS='|' read -r name scenario extra secs table tset <<<"$c"
  wanted "$name" "$table" || continue
  [[ $secs == 0 ]] && secs=$seconds
  run=$((run + 1))
  echo "experiments: === [$run/$selected, $(( $(date +%s) - started )) s so far] $name (table $table, $scenario ${extra:+$extra}${tset:+ tracker $tset}, $secs s, depth $depth)" >&2
  run_condition "$name" "$scenario" "$extra" "$secs" "$tset" "$table"
done
"$root/tools/results_tables.py" "$out" "$results" --depth "$depth" --calibration "$calibration" \
  --preset "$preset" --seed "$seed"
echo "experiments: tables and plots in $results" >&2
