# Cross-vendor DDS interop: nirtrack-track publishes with Fast DDS;
# a subscriber built with Eclipse Cyclone DDS (C API; types from Cyclone's
# idlc on the same idl/*.idl) receives tracking/markers. Its samples are
# compared, stamp by stamp, with what nirtrack's own Fast DDS reader (`nirtrack
# echo`) got: same markers, ids, states, depth sources and positions.
source "$(dirname "$0")/lib.sh"
CYCLONE="$NIRTRACK_BIN/../tests/cyclone_markers"
[[ -x $CYCLONE ]] || { echo "SKIP: built without Cyclone DDS (cyclonedds-dev, cyclonedds-tools)"; exit 77; }
start_tracked_bench "--duration 60"
sleep 1
"$CLI" echo tracking/markers --domain "$DOMAIN" --json --count 80 --timeout 20 >"$WORK/fast.jsonl" &
echo_pid=$!
"$CYCLONE" "$DOMAIN" 60 20 >"$WORK/cyclone.log" 2>&1 || fail "the Cyclone DDS subscriber got too few samples: $(tail -3 "$WORK/cyclone.log")"
wait $echo_pid || fail "nirtrack echo"
python3 - "$WORK/fast.jsonl" "$WORK/cyclone.log" <<'PY' || fail "Cyclone and Fast DDS readers disagree"
import json, re, sys
fast = {}
for l in open(sys.argv[1]):
    a = json.loads(l)
    fast[int(a["header"]["stamp_ns"])] = a
states = {"MARKER_TRACKING": 0, "MARKER_OCCLUDED": 1, "MARKER_LOST": 2}
sources = {"DEPTH_NONE": 0, "DEPTH_FULL_3D": 1, "DEPTH_HYBRID": 2, "DEPTH_PREDICTED": 3}
pat = re.compile(r"sample \d+ stamp (\d+) markers (\d+) first id (\d+) state (\d+) depth (\d+) "
                 r"nir \(([-\d.]+), ([-\d.]+), ([-\d.]+)\) base_frame '(\w*)'")
both = 0
for l in open(sys.argv[2]):
    m = pat.match(l)
    if not m:
        continue
    stamp = int(m.group(1))
    if stamp not in fast:
        continue
    a = fast[stamp]
    k = a["markers"][0]
    assert int(m.group(2)) == len(a["markers"]), l
    assert int(m.group(3)) == k["id"] and int(m.group(4)) == states[k["state"]], l
    assert int(m.group(5)) == sources[k["depth_source"]], l
    p = k["position_nir_mm"]
    for got, want in zip(map(float, m.group(6, 7, 8)), (p["x"], p["y"], p["z"])):
        assert abs(got - want) < 1e-3, (l, p)
    assert m.group(9) == a["base_frame"], l
    both += 1
assert both >= 20, both
print("%d samples received by both readers, identical" % both)
PY
grep "samples" "$WORK/cyclone.log" | tail -1
echo PASS
