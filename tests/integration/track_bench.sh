# The tracker on the bench, end to end over the real paths: the bench's NIR
# camera over GigE Vision -> nirtrack-capture -> nir/image -> nirtrack-track,
# with the bench's oracle depth (plenoptic/depth) and its true calibration
# files. Scenario tool-pass: a tool shaft passes over the 4 static markers and
# hides each of them completely. Checked against sim/ground_truth (read only
# by this test): 4 markers tracked throughout, no identity swap, every
# occlusion recovered within 2 frames of the marker being fully visible again,
# sub-pixel 2D and sub-mm 3D. Then the commands: an unknown id is rejected and
# reported in status; reset + auto-detect and add-at-pixel start markers.
source "$(dirname "$0")/lib.sh"
ensure_bench_network
TRACK="$NIRTRACK_BIN/track/nirtrack-track"
ROOT="$(dirname "$0")/../.."
# The shaft starts at 4 s (bench time): capture and tracker are up well before.
# The ideal preset: the sub-pixel and sub-millimetre bounds below were measured there; on the
# realistic bench the tracker does not reach them yet (2D 1.9 px, 3D 3.1 mm:
# docs/history/2026-12-24-realistic-bench.md).
start sim "$SIM" --preset ideal --domain "$DOMAIN" --output-dir "$WORK/bench" --config "$ROOT/deploy/scenarios/tool-pass.yaml" \
  --set occlusion.tool_pass_start_s=4 --set 'sim.gige_cameras=[nir]' --set sim.nir_address=127.0.0.10 --set sim.nir_serial=T10 --set sim.oracle_depth=true
wait_for_log sim "bench running"
start cap "$CAPTURE" --domain "$DOMAIN" --camera 127.0.0.10
wait_for_log cap "streaming from"
B="$WORK/bench/calibration"
start track "$TRACK" --domain "$DOMAIN" --tools "$WORK/bench/fixture.yaml" \
  --set "calibration.files=[$B/nir.yaml,$B/nir_T_plenoptic.yaml,$B/world_T_nir.yaml]"
wait_for_log track "3D available" 15
# From ~2 s to ~10 s of bench time: the shaft crosses the markers between 4 and ~6 s.
"$CLI" echo tracking/markers --domain "$DOMAIN" --json --timeout 20 --count 160 >"$WORK/markers.jsonl" &
m=$!
"$CLI" echo sim/ground_truth --domain "$DOMAIN" --json --timeout 20 --count 160 >"$WORK/truth.jsonl" &
t=$!
"$CLI" echo tracking/tools --domain "$DOMAIN" --json --timeout 20 --count 150 >"$WORK/tools.jsonl" &
tl=$!
wait $m || fail "markers"
wait $t || fail "truth"
wait $tl || fail "tools"
python3 "$ROOT/tools/compare_truth.py" "$WORK/markers.jsonl" "$WORK/truth.jsonl" --json >"$WORK/report.json" || fail "compare"
python3 "$ROOT/tools/compare_truth.py" "$WORK/markers.jsonl" "$WORK/truth.jsonl"
python3 - "$WORK/report.json" "$WORK/markers.jsonl" "$WORK/tools.jsonl" <<'PY' || fail "tracking through the tool pass"
import json, sys
r = json.load(open(sys.argv[1]))
ids = {m["id"] for line in open(sys.argv[2]) for m in json.loads(line)["markers"]}
assert ids == {0, 1, 2, 3}, ids                       # no marker lost its identity, no extra marker
assert r["swaps"] == 0, r["swaps"]
assert r["occlusions"] >= 4, r["occlusions"]          # every marker was hidden by the shaft
assert r["unrecovered"] == 0
assert r["max_recovery_frames"] is not None and r["max_recovery_frames"] <= 2, r["max_recovery_frames"]
assert r["rms_2d_px"] < 0.2, r["rms_2d_px"]
assert r["rms_3d_mm"] < 1.0, r["rms_3d_mm"]
for m in r["markers"]:
    assert m["states"].get("MARKER_OCCLUDED", 0) > 0, m
tools = [json.loads(l) for l in open(sys.argv[3])]
valid = [t["tools"][0] for t in tools if t["tools"] and t["tools"][0]["valid"]]
assert len(valid) > len(tools) // 2, (len(valid), len(tools))
assert max(t["fit_rms_mm"] for t in valid) < 1.0
# The shaft hides two of the four at a time (a column of the square): those poses, from two markers,
# are flagged invalid, never published valid; every valid one used three or more.
poses = [t["tools"][0] for t in tools if t["tools"]]
assert any(not t["valid"] and t["markers_used"] < 3 for t in poses), sorted({(t["valid"], t["markers_used"]) for t in poses})
assert all(t["markers_used"] >= 3 for t in valid), sorted({t["markers_used"] for t in valid})
PY
# Commands, acknowledged in status.
"$CLI" track remove --id 99 --domain "$DOMAIN" >/dev/null || fail "send remove"
wait_for_log track "unknown marker id 99"
"$CLI" status --domain "$DOMAIN" --json >"$WORK/status.json" || fail "status"
grep -q 'unknown marker id 99' "$WORK/status.json" || fail "rejection not in status"
"$CLI" track reset --domain "$DOMAIN" >/dev/null || fail "send reset"
wait_for_log track "all markers dropped"
"$CLI" echo sim/ground_truth --domain "$DOMAIN" --json --count 1 --timeout 5 >"$WORK/gt.json" || fail "truth"
at=$(python3 -c "import json; g=json.load(open('$WORK/gt.json')); m=g['markers'][0]; print('%.1f,%.1f' % (m['u_px']+3, m['v_px']-2))")
"$CLI" track add --at "$at" --domain "$DOMAIN" >/dev/null || fail "send add"
wait_for_log track "added marker 4"
"$CLI" track auto --domain "$DOMAIN" >/dev/null || fail "send auto"
wait_for_log track "auto-detect started 3 marker"
"$CLI" track remove --id 4 --domain "$DOMAIN" >/dev/null || fail "send remove 4"
wait_for_log track "removed marker 4"
"$CLI" track add --at 5,5 --domain "$DOMAIN" >/dev/null || fail "send add nowhere"
wait_for_log track "no untracked blob"
kill -INT "$PID_track"; wait "$PID_track" || fail "tracker did not stop cleanly"
echo PASS
