# The virtual bench serves both cameras as GigE Vision devices on loopback: an
# ordinary Aravis client discovers them, grabs frames of the right size and
# format with 50 ms time stamps, changes exposure and sees the intensity
# change, sets a region, Mono16 and the 12-bit formats; ground truth flows on sim/ground_truth.
# The cameras are PTP-synchronised here (realism.camera_ptp): the trigger grid's
# checks read the stamps as host time (capture_stream maps a free clock).
source "$(dirname "$0")/lib.sh"
ensure_bench_network
start sim "$SIM" --domain "$DOMAIN" --output-dir "$WORK/bench" --set realism.camera_ptp=true --set sim.nir_address=127.0.0.3 \
  --set sim.plenoptic_address=127.0.0.4 --set sim.nir_serial=T3 --set sim.plenoptic_serial=T4
wait_for_log sim "bench running"
"$GRAB" --list >"$WORK/list.txt"
cat "$WORK/list.txt"
grep -q '"address":"127.0.0.3","model":"bench-nir","serial":"T3"' "$WORK/list.txt" || fail "NIR camera not discovered"
grep -q '"address":"127.0.0.4","model":"bench-plenoptic-bench","serial":"T4"' "$WORK/list.txt" || fail "plenoptic camera not discovered"

# At a new exposure the realistic bench re-noises its background while it serves (one realisation a
# frame); the camera keeps its 20 Hz through it. On a loaded 2-core host a frame's render and send
# can take longer than the period (the bench's first stream misses a slot after its first frame):
# then the stamps skip whole periods, and every missed slot is counted (camera.nir.frames_missed).
# How many are missed depends on the host's speed, which render_bench measures; this checks the counting.
"$GRAB" 127.0.0.3 8 ExposureTime=20000 Gain=40 >"$WORK/low.jsonl" || fail "grab NIR (20 ms)"
"$GRAB" 127.0.0.3 8 ExposureTime=40000 Gain=40 >"$WORK/high.jsonl" || fail "grab NIR (40 ms)"
python3 - "$WORK/low.jsonl" "$WORK/high.jsonl" "$WORK/missed.txt" <<'PY' || fail "NIR frames wrong"
import json, sys
def frames(p):
    lines = [json.loads(l) for l in open(p)]
    return lines[0], lines[1:]
info, low = frames(sys.argv[1])
_, high = frames(sys.argv[2])
assert info["vendor"] == "nirtrack" and abs(info["exposure_us"] - 20000) < 1, info
for f in low + high:
    assert (f["width"], f["height"], f["bytes"]) == (2048, 1088, 2048 * 1088), f
def intervals(frames):
    return [(b["timestamp_ns"] - a["timestamp_ns"]) / 1e6 for a, b in zip(frames, frames[1:])]
missed = 0
for grab in (low, high):  # 20 Hz on the simulation clock, right after an exposure change
    d = intervals(grab)
    assert all(abs(x - 50.0 * round(x / 50.0)) < 0.01 and round(x / 50.0) >= 1 for x in d), d
    missed += sum(round(x / 50.0) - 1 for x in d)  # (how many is the host's speed: render_bench)
open(sys.argv[3], "w").write(str(missed))
ratio = high[-1]["mean"] / low[-1]["mean"]
print("mean intensity at 20 ms %.2f, at 40 ms %.2f, ratio %.3f" % (low[-1]["mean"], high[-1]["mean"], ratio))
assert 1.85 < ratio < 2.15, ratio                          # signal is proportional to exposure
PY
# A missed slot is never silent: the bench counted at least those the grabs saw.
sleep 1.2  # (status at 1 Hz)
"$CLI" status --domain "$DOMAIN" --json >"$WORK/status.jsonl" || fail "status"
python3 - "$WORK/status.jsonl" "$(cat "$WORK/missed.txt")" <<'PY' || fail "missed slots not counted"
import json, sys
sim = next(json.loads(l) for l in open(sys.argv[1]) if json.loads(l)["service"] == "nirtrack-sim")
counted = {c["name"]: c["value"] for c in sim["counters"]}.get("camera.nir.frames_missed", 0)
print("missed slots seen by the grabs %s, counted by the bench %d" % (sys.argv[2], counted))
assert counted >= int(sys.argv[2]), counted
PY
"$GRAB" 127.0.0.3 1 Width=640 Height=480 OffsetX=100 OffsetY=50 >"$WORK/roi.jsonl" || fail "grab region"
grep -q '"width":640,"height":480,"bytes":307200' "$WORK/roi.jsonl" || fail "region not applied"
"$GRAB" 127.0.0.3 1 OffsetX=0 OffsetY=0 Width=2048 Height=1088 PixelFormat=Mono16 >"$WORK/m16.jsonl" || fail "grab Mono16"
grep -q '"bytes":4456448' "$WORK/m16.jsonl" || fail "Mono16 payload"
# The NIR camera reads out at 12 bits in the 12-bit formats: Mono12's frame is the Mono8 one with
# 16 codes for each of its codes (every low code in use), Mono12Packed and Mono12p 1.5 bytes a pixel.
"$GRAB" 127.0.0.3 2 PixelFormat=Mono8 >"$WORK/m8.jsonl" || fail "grab Mono8"
"$GRAB" 127.0.0.3 2 PixelFormat=Mono12 >"$WORK/m12.jsonl" || fail "grab Mono12"
"$GRAB" 127.0.0.3 1 PixelFormat=Mono12Packed >"$WORK/m12p.jsonl" || fail "grab Mono12Packed"
"$GRAB" 127.0.0.3 1 PixelFormat=Mono12p >"$WORK/m12pfnc.jsonl" || fail "grab Mono12p"
python3 - "$WORK/m8.jsonl" "$WORK/m12.jsonl" "$WORK/m12p.jsonl" "$WORK/m12pfnc.jsonl" <<'PY' || fail "12-bit formats"
import json, sys
m8, m12, packed, pfnc = ([json.loads(l) for l in open(p)][1:] for p in sys.argv[1:])
assert all(f["bytes"] == 2048 * 1088 * 2 and f["format"] == "Mono12" for f in m12), m12
assert packed[0]["bytes"] == 2048 * 1088 * 3 // 2 and packed[0]["format"] == "Mono12Packed", packed
assert pfnc[0]["bytes"] == 2048 * 1088 * 3 // 2 and pfnc[0]["format"] == "Mono12p", pfnc
assert all(f["low_codes"] == 16 for f in m12), m12
ratio = m12[-1]["mean"] / m8[-1]["mean"]
print("Mono12 / 16 against Mono8: mean %.3f against %.3f" % (m12[-1]["mean"], m8[-1]["mean"]))
assert 0.97 < ratio < 1.03, ratio  # Mono12 / 16 truncated: about 0.5 DN under
PY
"$GRAB" 127.0.0.3 1 PixelFormat=Mono8 >/dev/null || fail "back to Mono8"
"$GRAB" 127.0.0.4 2 >"$WORK/plen.jsonl" || fail "grab plenoptic"
grep -q '"width":1020,"height":767' "$WORK/plen.jsonl" || fail "plenoptic frame size"
# Trigger sync: NIR (50 ms exposure) and plenoptic (20 ms) are read out on the same
# simulation-clock grid (exposures end on it), so every 4th NIR frame ends with a plenoptic frame.
"$GRAB" 127.0.0.3 6 ExposureTime=50000 >"$WORK/nir_sync.jsonl" &
N=$!
"$GRAB" 127.0.0.4 2 ExposureTime=20000 >"$WORK/plen_sync.jsonl" || fail "grab plenoptic (sync)"
wait $N || fail "grab NIR (sync)"
python3 - "$WORK/nir_sync.jsonl" "$WORK/plen_sync.jsonl" <<'PY' || fail "cameras not in sync"
import json, sys
nir = [json.loads(l)["timestamp_ns"] for l in open(sys.argv[1]) if "timestamp_ns" in l]
plen = [json.loads(l)["timestamp_ns"] for l in open(sys.argv[2]) if "timestamp_ns" in l]
for t in nir: assert (t + 25_000_000) % 50_000_000 == 0, t      # exposure middle 25 ms before the 50 ms grid
for t in plen: assert (t + 10_000_000) % 200_000_000 == 0, t    # 10 ms before the 200 ms grid
print("NIR triggers on the 50 ms grid, plenoptic on the 200 ms grid")
PY
# AcquisitionFrameRate changes the rate (and the stamps follow it).
"$GRAB" 127.0.0.3 4 AcquisitionFrameRate=10 >"$WORK/rate.jsonl" || fail "grab at 10 Hz"
python3 -c "
import json,sys
ts=[json.loads(l)['timestamp_ns'] for l in open(sys.argv[1]) if 'timestamp_ns' in l]
dt=[(b-a)/1e6 for a,b in zip(ts,ts[1:])]
assert all(abs(d-100.0)<0.01 for d in dt[1:]), dt" "$WORK/rate.jsonl" || fail "AcquisitionFrameRate=10 not 100 ms"
"$GRAB" 127.0.0.3 1 AcquisitionFrameRate=20 >/dev/null || fail "back to 20 Hz"
# TriggerMode On with a software trigger: frames come only when triggered.
set +e
timeout 4 "$GRAB" 127.0.0.3 1 TriggerMode=On TriggerSource=Software >/dev/null 2>&1; rc=$?
set -e
[[ $rc != 0 ]] || fail "frames arrived without a trigger"
sleep 3.5  # the killed client's control privilege expires with its heartbeat (as on a real camera)
"$GRAB" 127.0.0.3 2 TriggerMode=On TriggerSource=Software --software-trigger >"$WORK/trig.jsonl" || fail "software trigger"
"$GRAB" 127.0.0.3 1 TriggerMode=Off >/dev/null || fail "back to free running"
# Ground truth is published for every served NIR frame.
"$GRAB" 127.0.0.3 40 >/dev/null &
G=$!; PIDS+=($G)
"$CLI" echo sim/ground_truth --domain "$DOMAIN" --count 1 --json --wait 5 --timeout 10 >"$WORK/truth.json" || fail "no ground truth"
python3 -c "import json,sys; d=json.load(open(sys.argv[1])); assert len(d['markers'])==4 and d['markers'][0]['in_view'], d" "$WORK/truth.json" \
  || fail "ground truth content"
grep -q "micro_image_pitch_px: 11.655" "$WORK/bench/plenoptic_description.yaml" || fail "description file"
echo PASS
