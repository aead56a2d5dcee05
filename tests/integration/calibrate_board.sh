# The board calibration on the bench as separate processes: nirtrack-sim
# (calibration scenario, NIR noise-free, frames on DDS), nirtrack-depth (total
# focus and depth of every raw frame, still frames averaged) and
# nirtrack-calibrate board. Checks the
# result against the bench's true calibration (the calibration targets), that
# `serve` gives a late subscriber the calibration at once, and bad input: a
# corrupt file is refused by `check`, a failed workflow leaves the current
# version in force.
source "$(dirname "$0")/lib.sh"
DEPTH="$NIRTRACK_BIN/depth/nirtrack-depth"
CAL="$NIRTRACK_BIN/calibrate/nirtrack-calibrate"
ROOT="$(dirname "$0")/../.."
# The ideal preset: the accuracy bounds hold for a lens that the plumb-bob model fits; the
# realistic lens's thin-prism and k3 terms move the fitted principal point by ~3.6 px
# (docs/history/2026-12-24-realistic-bench.md).
start sim "$SIM" --preset ideal --domain "$DOMAIN" --config "$ROOT/deploy/scenarios/calibration-board.yaml" --output-dir "$WORK/bench" \
  --set 'sim.gige_cameras=[]' --set sim.publish_frames=true --set sim.references=false
wait_for_log sim "bench running"
# The optics procedure (depth.average_still: the scenario holds the board still for 3 s at the
# metric model's poses, and the mean of its frames has less of the estimator's noise bias), so
# that the metric model can be checked against the true thin lens (docs/calibration.md).
start depth "$DEPTH" --domain "$DOMAIN" --set depth.total_focus_every=1 --set depth.average_still=16
rc=0
"$CAL" board --domain "$DOMAIN" --dir "$WORK/cal" --views 12 --timeout 150 >"$WORK/board.log" 2>&1 || rc=$?
[[ $rc == 0 ]] || { cat "$WORK/board.log" >&2; fail "board workflow exit $rc"; }
grep -q "is current" "$WORK/board.log" || fail "no version committed"
python3 "$ROOT/tools/compare_calibration.py" "$WORK/cal/current" "$WORK/bench" --json >"$WORK/cmp.json" || fail "compare"
python3 - "$WORK/cmp.json" <<'PY' || fail "calibration accuracy"
import json, sys
r = json.load(open(sys.argv[1]))
print(json.dumps(r, indent=1))
assert abs(r["nir_fx_error_pct"]) <= 0.2 and abs(r["nir_fy_error_pct"]) <= 0.2, r
# Principal point: within 1 px (the target), and within 3 of the fit's own standard deviations
# (the collection waits until they are <= board.max_principal_sigma_px, 0.35 px).
sx, sy = r["nir_std_cx_px"], r["nir_std_cy_px"]
print("principal point error %+.2f %+.2f px (std %.2f %.2f px)" % (r["nir_cx_error_px"], r["nir_cy_error_px"], sx, sy))
assert 0 < sx <= 0.5 and 0 < sy <= 0.5, r
assert abs(r["nir_cx_error_px"]) <= min(1.0, 3 * sx) and abs(r["nir_cy_error_px"]) <= min(1.0, 3 * sy), r
assert r["nir_rms_px"] <= 0.3, r
assert r["nir_T_plenoptic_translation_error_mm"] <= 0.2 and r["nir_T_plenoptic_rotation_error_deg"] <= 0.1, r
assert r["metric_fit_rms_mm"] < 1.0, r
print("metric model: %.3f mm from the true thin lens at worst over 185..215 mm" % r["metric_model_max_error_mm"])
assert r["metric_model_max_error_mm"] <= 0.2, r
PY
for f in nir.yaml nir.camera_info.yaml plenoptic.yaml nir_T_plenoptic.yaml plenoptic_description.yaml report.yaml; do
  [[ -f "$WORK/cal/current/$f" ]] || fail "missing $f"
done
"$CAL" check "$WORK/cal/current/nir.yaml" "$WORK/cal/current/nir.camera_info.yaml" "$WORK/cal/current/nir_T_plenoptic.yaml" >/dev/null || fail "check of good files"
kill "$PID_depth" "$PID_sim" 2>/dev/null || true

# serve: a subscriber that starts later gets the current calibration at once.
start serve "$CAL" serve --domain "$DOMAIN" --dir "$WORK/cal"
wait_for_log serve "published" 15
"$CLI" echo calibration/registration --domain "$DOMAIN" --json --count 1 --timeout 10 >"$WORK/reg.json" || fail "no registration from serve"
grep -q '"nir_T_plenoptic"' "$WORK/reg.json" || fail "registration name"
"$CLI" echo calibration/plenoptic --domain "$DOMAIN" --json --count 1 --timeout 10 >"$WORK/plen.json" || fail "no calibrated description"
grep -q '"rational"' "$WORK/plen.json" || fail "metric model kind"

# Bad input: a corrupt registration is refused with the reason; a workflow
# that gets no frames fails and the current version stays.
sed 's/data: \[ 9/data: [ 7/' "$WORK/cal/current/nir_T_plenoptic.yaml" >"$WORK/bad.yaml"
out=$("$CAL" check "$WORK/bad.yaml" 2>&1) && fail "corrupt file accepted"
grep -q "not orthonormal" <<<"$out" || fail "no reason given: $out"
before=$(readlink "$WORK/cal/current")
rc=0
"$CAL" board --domain "$DOMAIN" --dir "$WORK/cal" --cameras nir --timeout 3 >"$WORK/none.log" 2>&1 || rc=$?
[[ $rc != 0 ]] || fail "workflow without frames succeeded"
grep -q "previous calibration stays in force" "$WORK/none.log" || fail "no clear message"
[[ $(readlink "$WORK/cal/current") == "$before" ]] || fail "current version changed"
"$CAL" list --dir "$WORK/cal" | grep -q "^\* " || fail "list"
echo PASS
