# Depth on a real Raytrix R42 raw image with its RayCalibData XML,
# on the operating-room code path: the bench serves the real image as its
# plenoptic GigE Vision camera (sim.plenoptic_still), nirtrack-capture grabs
# it through Aravis onto plenoptic/raw, and nirtrack-depth -- given only the
# Raytrix XML -- places the grid on the first frame and publishes virtual
# depth (no metric model in the XML: depth_mm stays NaN, no points). Then the
# export tool on the same files: colour-mapped maps, cloud, CSV; and bad XML.
# Needs the sample: $NIRTRACK_RAYTRIX_SAMPLE (ctest sets it when the shared
# data folder is present; the test is not registered otherwise).
source "$(dirname "$0")/lib.sh"
S="${NIRTRACK_RAYTRIX_SAMPLE:?folder with sc2_klein.png and sc2_klein.xml}"
DEPTH="$NIRTRACK_BIN/depth/nirtrack-depth"
ensure_bench_network
start sim "$SIM" --domain "$DOMAIN" --output-dir "$WORK/bench" --set 'sim.gige_cameras=[plenoptic]' \
  --set sim.plenoptic_address=127.0.0.5 --set sim.plenoptic_serial=RX5 --set sim.plenoptic_still="$S/sc2_klein.png" \
  --set sim.references=false
wait_for_log sim "bench running"
grep -q "serves the still image" "$WORK/sim.log" || fail "still image not served"
start cap "$CAPTURE" --domain "$DOMAIN" --camera 127.0.0.5 --name plenoptic --topic plenoptic/raw \
  --set camera.frame_rate_hz=5
wait_for_log cap "streaming from"
start depth "$DEPTH" --domain "$DOMAIN" --description "$S/sc2_klein.xml"
wait_for_log depth "placed on 964x670 frames" 20
wait_for_log depth "lens type sharpness" 20
grep "lens type sharpness" "$WORK/depth.log"
grep -q "consistent" "$WORK/depth.log" && ! grep -q "INCONSISTENT" "$WORK/depth.log" || fail "lens types not consistent with the image"
grep -q "tcp = 2.18" "$WORK/depth.log" || fail "unused XML field tcp not reported"
[ "$(grep -c 'tcp = 2.18' "$WORK/depth.log")" = 1 ] || fail "unused field reported more than once"
grep -q "search range 1.000000..100.000000 from the lens types" "$WORK/depth.log" || fail "search range not from the lens types"
"$CLI" echo plenoptic/depth --domain "$DOMAIN" --json --full --count 2 --timeout 15 >"$WORK/depth.jsonl" || fail "no depth frames"
"$CLI" echo plenoptic/raw --domain "$DOMAIN" --json --full --count 1 --timeout 10 >"$WORK/raw.jsonl" || fail "no raw frames"
python3 - "$WORK/depth.jsonl" "$WORK/raw.jsonl" <<'PY' || fail "virtual depth over DDS"
import json, math, statistics, sys
raw = json.loads(open(sys.argv[2]).readline())
assert (raw["width_px"], raw["height_px"], raw["encoding"]) == (964, 670, "mono8"), raw["width_px"]
for line in open(sys.argv[1]):
    d = json.loads(line)
    v = [x for x in d["virtual_depth"] if x is not None and not (isinstance(x, float) and math.isnan(x))]
    z = [x for x in d["depth_mm"] if x is not None and not (isinstance(x, float) and math.isnan(x))]
    n = d["width_px"] * d["height_px"]
    assert not z, "depth_mm without a metric model"
    assert len(v) > 0.6 * n, (len(v), n)              # the grid covers the frame, most lenses valid
    assert all(1.0 <= x <= 100.0 for x in v)          # within the XML's lens-type ranges
    med = statistics.median(v)
    print("virtual depth over DDS: %d of %d pixels, median %.2f, range %.2f..%.2f" % (len(v), n, med, min(v), max(v)))
    assert 4.0 < med < 8.0, med                       # the sample's scene (docs/depth.md)
PY
counters nirtrack-depth >"$WORK/counters.json" || fail "depth not in status"
python3 - "$WORK/counters.json" <<'PY' || fail "depth status"
import json, sys
c = json.load(open(sys.argv[1]))
print("depth status:", {k: v for k, v in c.items() if k.startswith(("frames", "lenses"))})
assert c.get("frames.processed", 0) >= 2 and c.get("frames.rejected", 0) == 0, c
assert c.get("lenses.valid_last", 0) > 500, c
assert c.get("description.lens_types_inconsistent", 0) == 0, c
PY

# A calibration pinned to another frame size (as for a camera sending a region
# of interest): the frames are rejected and counted, the service goes on.
start pinned "$DEPTH" --domain "$DOMAIN" --instance depth-pinned --description "$S/sc2_klein.xml" \
  --set depth.raytrix.sensor_width_px=1000 --set depth.raytrix.sensor_height_px=700
wait_for_log pinned "placed on 1000x700 frames" 15
wait_for_log pinned "does not match the description" 15
counters depth-pinned >"$WORK/counters2.json" || fail "depth-pinned not in status"
python3 - "$WORK/counters2.json" <<'PY' || fail "pinned size: rejections not counted"
import json, sys
c = json.load(open(sys.argv[1]))
assert c.get("frames.rejected", 0) >= 1 and c.get("frames.processed", 0) == 0, c
PY
kill -0 "$PID_pinned" || fail "pinned depth service died"

# The export tool on the same files.
"$DEPTH" export --raw "$S/sc2_klein.png" --description "$S/sc2_klein.xml" --out "$WORK/rx.ply" \
  --depth-map "$WORK/rx_depth.png" --confidence-map "$WORK/rx_conf.png" --lenses "$WORK/rx.csv" \
  --total-focus "$WORK/rx_focus.png" --write-description "$WORK/rx.yaml" >"$WORK/export.out" 2>"$WORK/export.err" \
  || { cat "$WORK/export.err"; fail "export on the sample"; }
cat "$WORK/export.out" "$WORK/export.err"
grep -q "virtual space" "$WORK/export.out" || fail "cloud space not stated"
grep -q "distortion (radial, constant" "$WORK/export.err" || fail "unused distortion not reported"
for f in rx.ply rx_depth.png rx_conf.png rx.csv rx_focus.png rx.yaml; do [ -s "$WORK/$f" ] || fail "$f not written"; done
head -c 8 "$WORK/rx_depth.png" | od -An -c | grep -q "P   N   G" || fail "depth map is not a PNG"
grep -q "^element vertex [0-9]" "$WORK/rx.ply" || fail "PLY header"
# The written description is a valid nirtrack description: export runs on it too, same lens count.
"$DEPTH" export --raw "$S/sc2_klein.png" --description "$WORK/rx.yaml" --out "$WORK/rx2.pcd" --v-min 1 --v-max 100 \
  >"$WORK/export2.out" 2>/dev/null || fail "export on the written description"
python3 - "$WORK/export.out" "$WORK/export2.out" <<'PY' || fail "written description differs"
import re, sys
a, b = (re.search(r"of (\d+) lenses valid", open(p).read()).group(1) for p in sys.argv[1:])
assert a == b, (a, b)
PY

# Bad input: malformed XML names the line; a wrong root; units; and the frame
# size needed; nothing is written.
printf '<RayCalibData version="1.0">\n  <offset units="pix">\n    <x>1</x>\n  </offsett>\n</RayCalibData>\n' >"$WORK/bad1.xml"
sed 's|<diameter units="pix">|<diameter units="mm">|' "$S/sc2_klein.xml" >"$WORK/bad2.xml"
sed 's|<x>17.759811322506</x>|<x>seventeen</x>|' "$S/sc2_klein.xml" >"$WORK/bad3.xml"
sed 's|<min>3.799999952316</min>|<min>300</min>|' "$S/sc2_klein.xml" >"$WORK/bad4.xml"
for k in 1 2 3 4; do
  rc=0
  "$DEPTH" export --raw "$S/sc2_klein.png" --description "$WORK/bad$k.xml" --out "$WORK/bad$k.ply" \
    >/dev/null 2>"$WORK/bad$k.err" || rc=$?
  cat "$WORK/bad$k.err"
  [ "$rc" = 1 ] || fail "bad$k.xml: exit $rc, expected 1"
  [ ! -e "$WORK/bad$k.ply" ] || fail "bad$k.xml: a cloud was written"
done
grep -q "bad1.xml:2: malformed XML" "$WORK/bad1.err" || fail "malformed XML without its line"
grep -q "units 'mm', expected 'pix'" "$WORK/bad2.err" || fail "wrong units not named"
grep -q "'seventeen' is not a finite number" "$WORK/bad3.err" || fail "bad number not named"
grep -q "must have 0 < min < max" "$WORK/bad4.err" || fail "bad range not named"
# The service refuses a bad file at start, with the reason.
rc=0
"$DEPTH" --domain "$DOMAIN" --instance depth-bad --description "$WORK/bad1.xml" >"$WORK/svc-bad.log" 2>&1 || rc=$?
[ "$rc" != 0 ] || fail "service started on malformed XML"
grep -q "malformed XML" "$WORK/svc-bad.log" || fail "service error does not say why"
kill -0 "$PID_depth" || fail "nirtrack-depth died"
echo PASS
