# The OpenIGTLink bridge: nirtrack-sim (frames on DDS, oracle depth) ->
# nirtrack-track (fixture tool) -> nirtrack-igtl, read by an OpenIGTLink client
# (the library 3D Slicer and PLUS use, tests/igtl/igtl_client.cpp). Checks:
# a TRANSFORM per marker ('Marker<id>ToNIRCam', identity rotation) and for
# the tool ('FixtureToNIRCam'), a POINT list of the 4 markers, stamped with
# the NIR exposure and equal to what the tracker published (nirtrack echo,
# matched by stamp); two receivers at once; a receiver that sends a request is
# served on; one that sends garbage is disconnected while the other keeps
# receiving; --frame base gives 'Marker<id>ToWorld' in the robot's frame; a
# port in use is a clear error.
source "$(dirname "$0")/lib.sh"
IGTL="$NIRTRACK_BIN/igtl/nirtrack-igtl"
CLIENT="$NIRTRACK_BIN/../tests/igtl_client"
PORT=$((28944 + DOMAIN))
start_tracked_bench "--duration 60" --tools "$WORK/bench/fixture.yaml"
start igtl "$IGTL" --domain "$DOMAIN" --port "$PORT"
wait_for_log igtl "serving OpenIGTLink" 10
"$CLI" echo tracking/markers --domain "$DOMAIN" --json --count 60 --timeout 20 >"$WORK/markers.jsonl" &
echo_pid=$!
"$CLIENT" 127.0.0.1 "$PORT" 200 20 --get >"$WORK/a.txt" &
a_pid=$!
"$CLIENT" 127.0.0.1 "$PORT" 200 20 >"$WORK/b.txt" || fail "second receiver: $(tail -2 "$WORK/b.txt")"
wait $a_pid || fail "receiver with a request: $(tail -2 "$WORK/a.txt")"
wait $echo_pid || fail "nirtrack echo"
python3 - "$WORK/a.txt" "$WORK/b.txt" "$WORK/markers.jsonl" <<'PY' || fail "OpenIGTLink content"
import json, sys
published = {}
for l in open(sys.argv[3]):
    m = json.loads(l)
    published[int(m["header"]["stamp_ns"])] = {k["id"]: k for k in m["markers"]}
for path in sys.argv[1:3]:
    devices, matched, points = set(), 0, 0
    for l in open(path):
        f = l.split()
        if f[0] == "TRANSFORM":
            devices.add(f[1])
            stamp, x, y, z = int(f[2]), float(f[3]), float(f[4]), float(f[5])
            assert [float(v) for v in f[6:9]] != [], l
            if f[1].startswith("Marker"):
                assert f[1].endswith("ToNIRCam") and f[6:9] == ["1.0000"] * 3, l   # identity rotation
                mid = int(f[1][len("Marker"):-len("ToNIRCam")])
                # the stamp is the exposure's (ns, within the protocol's 32-bit fraction)
                near = [s for s in published if abs(s - stamp) < 1000]
                if near:
                    p = published[near[0]][mid]["position_nir_mm"]
                    assert abs(p["x"] - x) < 1e-3 and abs(p["y"] - y) < 1e-3 and abs(p["z"] - z) < 2e-3, (l, p)
                    matched += 1
        elif f[0] == "POINT":
            assert f[1] == "NIRMarkers" and int(f[3]) == 4, l
            points += 1
    for d in ("Marker0ToNIRCam", "Marker1ToNIRCam", "Marker2ToNIRCam", "Marker3ToNIRCam", "FixtureToNIRCam"):
        assert d in devices, (path, d, devices)
    assert matched >= 20 and points >= 10, (path, matched, points)
    print("%s: %d transforms matched the tracker's markers, %d point lists, devices %s" % (path, matched, points, sorted(devices)))
PY
# A receiver that sends garbage is dropped; one beside it keeps receiving.
"$CLIENT" 127.0.0.1 "$PORT" 400 20 >"$WORK/c.txt" &
c_pid=$!
rc=0
"$CLIENT" 127.0.0.1 "$PORT" 400 10 --garbage >"$WORK/bad.txt" || rc=$?
[[ $rc == 3 ]] || fail "the garbage sender was not disconnected (exit $rc): $(tail -2 "$WORK/bad.txt")"
wait $c_pid || fail "the receiver beside the garbage sender: $(tail -2 "$WORK/c.txt")"
wait_for_log igtl "malformed message header" 5
# The robot's base frame.
kill -INT "$PID_igtl"; wait "$PID_igtl" || fail "nirtrack-igtl exit"
start igtl2 "$IGTL" --domain "$DOMAIN" --port "$PORT" --frame base
wait_for_log igtl2 "serving OpenIGTLink" 10
"$CLIENT" 127.0.0.1 "$PORT" 40 15 >"$WORK/base.txt" || fail "base-frame receiver"
grep -q "^TRANSFORM Marker0ToWorld " "$WORK/base.txt" || fail "no Marker0ToWorld: $(head -3 "$WORK/base.txt")"
python3 - "$WORK/base.txt" <<'PY' || fail "base-frame positions"
import sys
rows = [l.split() for l in open(sys.argv[1]) if l.startswith("TRANSFORM Marker")]
for f in rows:
    x, y, z = map(float, f[3:6])
    assert 430 < x < 570 and -80 < y < 80 and 150 < z < 260, f   # the bench's work volume, world frame
print("%d base-frame transforms in the work volume" % len(rows))
PY
# A port in use: a clear error, exit 1.
rc=0
"$IGTL" --domain "$DOMAIN" --port "$PORT" >"$WORK/busy.log" 2>&1 || rc=$?
[[ $rc == 1 ]] && grep -q "cannot listen on TCP port $PORT of 127.0.0.1" "$WORK/busy.log" || fail "port in use: exit $rc $(tail -2 "$WORK/busy.log")"
echo PASS
