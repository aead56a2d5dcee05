#!/usr/bin/env bash
# Calibrates the virtual bench with nirtrack-calibrate, as a lab calibrates
# its cameras and robot, into a calibration directory that
# `nirtrack-calibrate serve` then publishes to the tracker and the depth
# service (the shipped deployments' setup step; docs/calibration.md):
#   1. the board workflow on the bench's checkerboard scenario: the NIR
#      intrinsics (Zhang), nir_T_plenoptic and the plenoptic metric model
#      (nirtrack-sim + nirtrack-depth + nirtrack-calibrate board, ~2.5 min);
#   2. the robot workflow on the paper path at 10 mm/s: world_T_nir from the
#      tracked fixture markers and the robot's reported poses (nirtrack-sim +
#      calibrate serve + depth + track + nirtrack-calibrate robot, ~1 min).
# The services never read the bench's true calibration. For the report only,
# DIR/against-truth.json compares the result with it (tools/compare_calibration.py).
#
#   deploy/calibrate-bench.sh DIR [--domain N] [--work DIR] [--preset P] [--seed N] [--depth-set K=V]...
#                             [--board-depth-set K=V]...
#     DIR               the calibration directory (made; an existing one gets a new version)
#     --domain N        a DDS domain of its own (default 71): nothing else may run on it
#     --work DIR        the workflows' logs and bench files (default DIR/.bench-run)
#     --preset P        the bench's preset: realistic (default) or ideal (docs/simulation.md)
#     --seed N          the bench's seed (default 1)
#     --depth-set K=V   a depth-service setting for both workflows (repeatable)
#     --board-depth-set K=V   for the board workflow's depth service only (repeatable)
# With $NIRTRACK_SECURITY_DIR set, every process runs with DDS Security under the identities
# sim, depth, calibrate and track (deploy/security/make-security.sh makes them by default).
# Needs the build (deploy/build.sh). Frames go over DDS: no bench cameras on loopback are needed.
set -euo pipefail
case "${1:-}" in
  -h|--help|"") sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; [[ -n "${1:-}" ]]; exit $? ;;
  --version) echo "$(basename "$0") (nirtrack $(cat "$(dirname "$0")/../VERSION" 2>/dev/null || echo unknown))"; exit 0 ;;
esac
root=$(cd "$(dirname "$0")/.." && pwd)
caldir=$1; shift
domain=71 work="" depth_sets=() board_sets=() bench_sets=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --domain) domain=${2:?--domain N}; shift 2 ;;
    --work) work=${2:?--work DIR}; shift 2 ;;
    --preset) bench_sets+=(--preset "${2:?--preset realistic|ideal}"); shift 2 ;;
    --seed) bench_sets+=(--seed "${2:?--seed N}"); shift 2 ;;
    --depth-set) depth_sets+=(--set "${2:?--depth-set K=V}"); shift 2 ;;
    --board-depth-set) board_sets+=(--set "${2:?--board-depth-set K=V}"); shift 2 ;;
    *) echo "calibrate-bench: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
[[ $domain =~ ^[0-9]+$ && $domain -le 232 ]] || { echo "calibrate-bench: --domain must be 0..232" >&2; exit 2; }
bin=${NIRTRACK_BIN:-$root/build/services}
for b in sim/nirtrack-sim depth/nirtrack-depth calibrate/nirtrack-calibrate track/nirtrack-track; do
  [[ -x $bin/$b ]] || { echo "calibrate-bench: $bin/$b not found (build first: deploy/build.sh)" >&2; exit 1; }
done
export FASTRTPS_DEFAULT_PROFILES_FILE=${FASTRTPS_DEFAULT_PROFILES_FILE:-$root/deploy/dds/profiles.xml}
mkdir -p "$caldir"
caldir=$(cd "$caldir" && pwd)
work=${work:-$caldir/.bench-run}
rm -rf "$work"; mkdir -p "$work"
pids=()
stop_helpers() { [[ ${#pids[@]} -gt 0 ]] && { kill -INT "${pids[@]}" 2>/dev/null || true; wait "${pids[@]}" 2>/dev/null || true; }; pids=(); }
trap stop_helpers EXIT
finish() {  # what exit-status log: stop the helpers; a failure ends the script
  stop_helpers
  if [[ $2 != 0 ]]; then
    tail -5 "$3" >&2
    echo "calibrate-bench: the $1 failed (exit $2; logs in $work); the current calibration is unchanged" >&2
    exit 1
  fi
}
quiet=(--domain "$domain" --log-level warn)
echo "calibrate-bench: 1/2 board workflow (bench checkerboard, ~2.5 min); logs in $work" >&2
"$bin/sim/nirtrack-sim" "${quiet[@]}" ${bench_sets[@]+"${bench_sets[@]}"} --config "$root/deploy/scenarios/calibration-board.yaml" \
  --output-dir "$work/board-bench" --set 'sim.gige_cameras=[]' --set sim.publish_frames=true \
  --set sim.references=false >"$work/board-sim.log" 2>&1 &
pids+=($!)
sleep 2
"$bin/depth/nirtrack-depth" "${quiet[@]}" --set depth.total_focus_every=1 \
  ${board_sets[@]+"${board_sets[@]}"} ${depth_sets[@]+"${depth_sets[@]}"} >"$work/board-depth.log" 2>&1 &
pids+=($!)
rc=0
"$bin/calibrate/nirtrack-calibrate" board --domain "$domain" --dir "$caldir" --views 12 --timeout 150 \
  >"$work/board.log" 2>&1 || rc=$?
finish "board workflow" "$rc" "$work/board.log"
grep -E "RMS|nir_T_plenoptic|metric" "$work/board.log" | tail -4 | sed 's/^/  /' >&2 || true

echo "calibrate-bench: 2/2 robot workflow (world_T_nir, paper path at 10 mm/s, ~1 min)" >&2
"$bin/sim/nirtrack-sim" "${quiet[@]}" ${bench_sets[@]+"${bench_sets[@]}"} --config "$root/deploy/scenarios/paper-10mm.yaml" \
  --output-dir "$work/robot-bench" --set 'sim.gige_cameras=[]' --set sim.publish_frames=true \
  >"$work/robot-sim.log" 2>&1 &
pids+=($!)
for _ in $(seq 50); do [[ -f "$work/robot-bench/fixture.yaml" ]] && break; sleep 0.2; done
sleep 1
"$bin/calibrate/nirtrack-calibrate" serve "${quiet[@]}" --dir "$caldir" --instance calibrate-serve \
  --set dds.security_identity=calibrate >"$work/robot-serve.log" 2>&1 &
pids+=($!); sleep 0.7
"$bin/depth/nirtrack-depth" "${quiet[@]}" --mode targeted ${depth_sets[@]+"${depth_sets[@]}"} \
  >"$work/robot-depth.log" 2>&1 &
pids+=($!); sleep 0.7
"$bin/track/nirtrack-track" --domain "$domain" --tools "$work/robot-bench/fixture.yaml" >"$work/robot-track.log" 2>&1 &
pids+=($!)
rc=0
"$bin/calibrate/nirtrack-calibrate" robot --domain "$domain" --dir "$caldir" --fixture "$work/robot-bench/fixture.yaml" \
  --samples 120 --set robot.timeout_s=120 >"$work/robot.log" 2>&1 || rc=$?
finish "robot workflow" "$rc" "$work/robot.log"
grep "world_T_nir:" "$work/robot.log" | tail -1 | sed 's/^/  /' >&2 || true
python3 "$root/tools/compare_calibration.py" "$caldir/current" "$work/robot-bench" --json \
  >"$caldir/against-truth.json" 2>/dev/null || rm -f "$caldir/against-truth.json"
echo "calibrate-bench: $caldir/current -> $(readlink "$caldir/current")" >&2
