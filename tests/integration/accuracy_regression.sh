# The accuracy regression test: the registered error (no fit on the run) of
# the whole pipeline over DDS, seed 1 (bench/eval/registered.sh) --
# nirtrack-depth (not the bench's oracle), and a calibration that
# nirtrack-calibrate's board and robot workflows made on that bench (stored in
# tests/data, README.md there says how to remake it), served by
# nirtrack-calibrate serve. Three short conditions: on the realistic bench the
# static fixture and the paper path at 10 mm/s; on the ideal one the paper
# path at 10 mm/s, where the bound is tight. Each fails above 1.5 x the figure
# docs/performance.md reports ("The registered error").
# ACCURACY_CALIBRATION_ideal=DIR or ACCURACY_CALIBRATION_realistic=DIR (a
# calibration version's files) and ACCURACY_DEPTH_SET=K=V: how to see it fail
# on a broken calibration or depth.
source "$(dirname "$0")/lib.sh"
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
fastdds shm clean >/dev/null 2>&1 || true
for preset in realistic ideal; do
  override="ACCURACY_CALIBRATION_$preset"
  src="${!override:-$ROOT/tests/data/bench-calibration-$preset-seed1}"
  mkdir -p "$WORK/cal-$preset/versions/stored"
  cp "$src"/*.yaml "$WORK/cal-$preset/versions/stored/" || fail "no calibration in $src"
  ln -s versions/stored "$WORK/cal-$preset/current"
done
extra=()
[[ -n "${ACCURACY_DEPTH_SET:-}" ]] && extra=(--depth-set "$ACCURACY_DEPTH_SET")
# preset condition exposure-bound arrival-bound (mm: 1.5 x docs/performance.md)
check() {
  NIRTRACK_BIN="$NIRTRACK_BIN" NIRTRACK_DOMAIN="$DOMAIN" "$ROOT/bench/eval/registered.sh" --preset "$1" --seeds 1 \
    --conditions "$2" --seconds 15 --calibration "$WORK/cal-$1" --out "$WORK/runs" ${extra[@]+"${extra[@]}"} \
    >"$WORK/$1-$2.log" 2>&1 || fail "bench/eval/registered.sh $1 $2: $(tail -3 "$WORK/$1-$2.log")"
  python3 - "$WORK/runs/$1-$2-s1/eval.json" "$1 $2" "$3" "$4" <<'PY' || fail "$1 $2: the registered error"
import json, sys
j = json.load(open(sys.argv[1]))
name, bound_exposure, bound_arrival = sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
reg = j["registered"]
assert "error" not in reg, reg
# The realistic robot reports its flange: the calibration's hand-eye found the fixture on it, and
# the recording carries that. The ideal one reports the fixture.
assert reg["robot_reference"] == ("flange + flange_T_fixture" if name.startswith("realistic") else "fixture"), reg
assert len(reg["markers"]) == 4 and len({m["layout_points"][0] for m in reg["markers"]}) == 4, reg["markers"]
e, a = reg["tool"]["at_exposure"], reg["tool"]["at_arrival"]
print("%s: the tool's registered error %.3f mm at exposure (bias %s, %d samples), %.3f mm at arrival; bounds %.2f / %.2f"
      % (name, e["rmse_mm"], ", ".join("%+.2f" % b for b in e["bias_mm"]), e["samples"], a["rmse_mm"],
         bound_exposure, bound_arrival))
assert e["samples"] >= 200, e
assert e["rmse_mm"] <= bound_exposure, (e, bound_exposure)
assert a["rmse_mm"] <= bound_arrival, (a, bound_arrival)
PY
}
check realistic static 4.5 4.5   # measured 3.02 / 3.02 mm
check realistic 10mm 1.6 1.45    # 1.03-1.08 / 0.95-0.97 mm
check ideal 10mm 0.065 0.45      # 0.043 / 0.301 mm
echo PASS
