#!/usr/bin/env bash
# The paper's experiments (seed paper Tables I and II) and beyond, on the
# virtual bench, with the whole distributed system per condition: nirtrack-sim
# (GigE Vision cameras on loopback), nirtrack-capture x2, nirtrack-depth
# (targeted, from the raw micro-images), nirtrack-track, nirtrack-record --
# separate processes over DDS -- then nirtrack-eval on each recording, and the
# tables (Markdown + CSV, beside the paper's numbers) and plots in docs/results/.
#
#   deploy/experiments.sh                    every condition (~20 min on 2 cores)
#   deploy/experiments.sh --only 1mm,10mm    some conditions (names: --list)
#   deploy/experiments.sh --seconds 30       shorter runs
#   deploy/experiments.sh --depth oracle     the bench's oracle depth instead of nirtrack-depth
#   deploy/experiments.sh --list
# Calibration: the bench's true calibration files (nirtrack-calibrate's own
# results are measured in docs/calibration.md; the robot registration from it
# differs from the truth by < 0.1 mm). Recordings keep the tracking, reference
# and status topics (no image streams: 2.5 GB a minute); they stay in
# build/experiments/. Progress goes to stderr.
set -euo pipefail
case "${1:-}" in
  -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
  --version) echo "$(basename "$0") (nirtrack $(cat "$(dirname "$0")/../VERSION" 2>/dev/null || echo unknown))"; exit 0 ;;
esac
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=60
only=""
depth=service
list=false
while [[ $# -gt 0 ]]; do
  case "$1" in
    --seconds) seconds=$2; shift 2 ;;
    --only) only=$2; shift 2 ;;
    --depth) depth=$2; shift 2 ;;
    --list) list=true; shift ;;
    *) echo "experiments: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
[[ $depth == service || $depth == oracle ]] || { echo "experiments: --depth service|oracle" >&2; exit 2; }

# name | scenario | extra --set (comma-separated) | seconds (0: --seconds) | table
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
if $list; then
  for c in "${conditions[@]}"; do IFS='|' read -r n s e t tb <<<"$c"; echo "$n  (table $tb: $s ${e:+$e})"; done
  exit 0
fi

"$root/deploy/install-deps.sh" >&2
"$root/deploy/build.sh" >/dev/null
bin=$root/build/services
export FASTRTPS_DEFAULT_PROFILES_FILE=$root/deploy/dds/profiles.xml
out=$root/build/experiments
results=$root/docs/results
mkdir -p "$out" "$results"
domain=${NIRTRACK_DOMAIN:-70}
sudo_cmd=()
[[ $(id -u) -eq 0 ]] || sudo_cmd=(sudo)
"${sudo_cmd[@]}" "$root/deploy/bench-network.sh" >/dev/null
fastdds shm clean >/dev/null 2>&1 || true
trap 'kill $(jobs -p) 2>/dev/null || true; wait 2>/dev/null || true' EXIT

run_condition() {  # name scenario extra seconds
  local name=$1 scenario=$2 extra=$3 secs=$4 dir=$out/$1
  rm -rf "$dir"; mkdir -p "$dir"
  local sets=()
  IFS=',' read -ra kv <<<"$extra"
  for x in "${kv[@]}"; do [[ -n $x ]] && sets+=(--set "$x"); done
  local oracle=false
  [[ $depth == oracle ]] && oracle=true
  "$bin/sim/nirtrack-sim" --domain "$domain" --config "$root/deploy/scenarios/$scenario" "${sets[@]}" \
    --output-dir "$dir/bench" --set sim.nir_serial=EXP-NIR --set sim.plenoptic_serial=EXP-PLEN \
    --set sim.oracle_depth=$oracle --log-level warn >"$dir/sim.log" 2>&1 &
  local pids=($!)
  for _ in $(seq 50); do [[ -f "$dir/bench/fixture.yaml" ]] && break; sleep 0.2; done
  sleep 1
  # One process at a time: participants that start at the same instant can race for shared-memory ports.
  "$bin/capture/nirtrack-capture" --domain "$domain" --camera EXP-NIR --instance capture-nir --log-level warn \
    >"$dir/capture-nir.log" 2>&1 &
  pids+=($!); sleep 0.7
  "$bin/capture/nirtrack-capture" --domain "$domain" --camera EXP-PLEN --instance capture-plenoptic --name plenoptic \
    --topic plenoptic/raw --set camera.frame_rate_hz=5 --exposure 20000 --gain 10 --log-level warn \
    >"$dir/capture-plenoptic.log" 2>&1 &
  pids+=($!); sleep 0.7
  if [[ $depth == service ]]; then
    "$bin/depth/nirtrack-depth" --domain "$domain" --mode targeted --log-level warn >"$dir/depth.log" 2>&1 &
    pids+=($!); sleep 0.7
  fi
  "$bin/record/nirtrack-record" --domain "$domain" --out "$dir/run.mcap" --log-level warn \
    --set 'record.exclude_topics=[nir/image,plenoptic/raw,plenoptic/total_focus,plenoptic/depth,plenoptic/points]' \
    >"$dir/record.log" 2>&1 &
  local rec=$!
  sleep 0.7
  local cal=$dir/bench/calibration
  local tools=()  # a tool scene has a fixture file; the tissue patch has none
  grep -q "position_mm" "$dir/bench/fixture.yaml" 2>/dev/null && tools=(--tools "$dir/bench/fixture.yaml")
  "$bin/track/nirtrack-track" --domain "$domain" "${tools[@]}" \
    --set "calibration.files=[$cal/nir.yaml,$cal/nir_T_plenoptic.yaml,$cal/world_T_nir.yaml]" \
    >"$dir/track.log" 2>&1 &
  pids+=($!)
  local i
  for ((i = 0; i < secs; i += 10)); do
    sleep 10
    echo "experiments: $name $((i + 10))/$secs s" >&2
  done
  kill -INT $rec 2>/dev/null || true
  wait $rec 2>/dev/null || echo "experiments: $name: recorder exit $?" >&2
  kill -INT "${pids[@]}" 2>/dev/null || true
  wait "${pids[@]}" 2>/dev/null || true
  "$bin/eval/nirtrack-eval" "$dir/run.mcap" --label "$name" --skip 3 --json "$dir/eval.json" --md "$dir/eval.md" \
    --plot "$dir/eval.svg" >"$dir/eval.txt" 2>&1 || echo "experiments: $name: nirtrack-eval failed: $(tail -1 "$dir/eval.txt")" >&2
  sed -n 2,4p "$dir/eval.txt" | sed "s/^/  $name: /" >&2
}

selected=0
for c in "${conditions[@]}"; do
  IFS='|' read -r name scenario extra secs table <<<"$c"
  if [[ -n $only && ",$only," != *",$name,"* ]]; then continue; fi
  [[ $secs == 0 ]] && secs=$seconds
  selected=$((selected + 1))
  echo "experiments: === $name (table $table, $scenario ${extra:+$extra}, $secs s, depth $depth)" >&2
  run_condition "$name" "$scenario" "$extra" "$secs"
done
[[ $selected -gt 0 ]] || { echo "experiments: no condition matches --only $only (see --list)" >&2; exit 2; }
python3 "$root/tools/results_tables.py" "$out" "$results" --depth "$depth"
echo "experiments: tables and plots in $results" >&2
