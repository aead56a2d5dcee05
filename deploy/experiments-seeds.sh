#!/usr/bin/env bash
# The experiment set over seeds and presets, with its spread: deploy/experiments.sh once per preset
# and seed (each with its own calibration by nirtrack-calibrate, unless --calibration says
# otherwise), then tools/results_seeds.py writes the mean, the standard deviation and the range
# across seeds of each condition, the presets side by side.
#
#   deploy/experiments-seeds.sh                  seeds 1-5, realistic and ideal presets, Tables I and II,
#                                                30 s a condition (~3 h on 2 cores)
#   deploy/experiments-seeds.sh --seeds 1,2,3 --presets realistic --only 1mm,10mm --seconds 20
#   deploy/experiments-seeds.sh --summary-only   the summary again from the runs already there
# Every other argument goes to each deploy/experiments.sh (--calibration truth, --track-set ...,
# --sim-set ...). Tune and compare on seeds 1-3; report 1-5.
# Runs go to build/experiments-seeds/<preset>/seed-<n>/ (their own tables in results/ there); the
# summary to docs/results/seeds.md and seeds.csv, and the first preset's first seed's tables and
# plots to docs/results/README.md (--results DIR: elsewhere; --out DIR: the runs).
set -euo pipefail
case "${1:-}" in
  -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
  --version) echo "$(basename "$0") (nirtrack $(cat "$(dirname "$0")/../VERSION" 2>/dev/null || echo unknown))"; exit 0 ;;
esac
root=$(cd "$(dirname "$0")/.." && pwd)
seeds=1,2,3,4,5
presets=realistic,ideal
only=I,II
seconds=30
out=$root/build/experiments-seeds
results=$root/docs/results
summary_only=false
pass=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --seeds) seeds=$2; shift 2 ;;
    --presets) presets=$2; shift 2 ;;
    --only) only=$2; shift 2 ;;
    --seconds) seconds=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --results) results=$2; shift 2 ;;
    --summary-only) summary_only=true; shift ;;
    --seed|--preset) echo "experiments-seeds: use --seeds and --presets" >&2; exit 2 ;;
    *) pass+=("$1"); [[ $# -gt 1 && $2 != --* ]] && { pass+=("$2"); shift; }; shift ;;
  esac
done
[[ $seeds =~ ^[0-9]+(,[0-9]+)*$ ]] || { echo "experiments-seeds: --seeds N,N,... (whole numbers)" >&2; exit 2; }
calibration=service depth=service
for ((k = 0; k < ${#pass[@]}; ++k)); do
  [[ ${pass[k]} == --calibration ]] && calibration=${pass[k + 1]:-}
  [[ ${pass[k]} == --depth ]] && depth=${pass[k + 1]:-}
done
if ! $summary_only; then
  IFS=',' read -ra preset_list <<<"$presets"
  IFS=',' read -ra seed_list <<<"$seeds"
  for preset in "${preset_list[@]}"; do
    for seed in "${seed_list[@]}"; do
      dir=$out/$preset/seed-$seed
      rm -rf "$dir"  # no condition of an earlier run with other settings stays in the summary
      echo "experiments-seeds: === $preset, seed $seed" >&2
      mkdir -p "$dir"
      # A seed whose run fails (e.g. its calibration) is recorded as failed, with why, and the
      # others go on: the summary lists it and leaves it out of the figures.
      failed=""
      if ! "$root/deploy/experiments.sh" --preset "$preset" --seed "$seed" --only "$only" --seconds "$seconds" \
          --out "$dir" --results "$dir/results" ${pass[@]+"${pass[@]}"} 2> >(tee "$dir/experiments.err" >&2); then
        failed=$(grep -v '^  ' "$dir/experiments.err" | tail -1)
        failed=${failed:-experiments.sh failed}
        echo "experiments-seeds: $preset seed $seed failed: $failed" >&2
      fi
      python3 -c 'import json, sys, datetime
m = {"preset": sys.argv[2], "seed": int(sys.argv[3]), "seconds": float(sys.argv[4]), "only": sys.argv[5],
     "calibration": sys.argv[6], "depth": sys.argv[7], "date": datetime.date.today().isoformat()}
if sys.argv[8]:
    m["failed"] = sys.argv[8]
json.dump(m, open(sys.argv[1], "w"))' "$dir/meta.json" "$preset" "$seed" "$seconds" "$only" "$calibration" "$depth" \
        "$failed"
    done
  done
fi
python3 "$root/tools/results_seeds.py" "$out" "$results"
# docs/results/README.md and its tables and plots: the first preset's first seed, in full.
IFS=',' read -ra preset_list <<<"$presets"
IFS=',' read -ra seed_list <<<"$seeds"
first=$out/${preset_list[0]}/seed-${seed_list[0]}
if [[ -f $first/meta.json ]]; then
  read -r m_depth m_calibration < <(python3 -c 'import json, sys; m = json.load(open(sys.argv[1]))
print(m.get("depth", "service"), m.get("calibration", "service"))' "$first/meta.json")
  /usr/bin/python3 "$root/tools/results_tables.py" "$first" "$results" --depth "$m_depth" \
    --calibration "$m_calibration" --preset "${preset_list[0]}" --seed "${seed_list[0]}" >/dev/null
  echo "experiments-seeds: $results/README.md from ${preset_list[0]} seed ${seed_list[0]}" >&2
fi
