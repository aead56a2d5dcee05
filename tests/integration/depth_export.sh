# `nirtrack-depth export`: the bench's raw snapshot file (plenoptic_raw.pgm)
# becomes a PCD and a PLY point cloud (PCL) and a total-focus PGM; the cloud's
# depths lie in the bench's volume. Bad input: a raw file of the wrong size,
# a missing file, a wrong extension -- clear errors and exit codes, no file.
# From a recording: a raw frame and the description recorded by
# nirtrack-record, picked by index or stamp; a frame that is not there is a
# clear error.
source "$(dirname "$0")/lib.sh"
DEPTH="$NIRTRACK_BIN/depth/nirtrack-depth"
start sim "$SIM" --domain "$DOMAIN" --output-dir "$WORK/bench" --set 'sim.gige_cameras=[]' --set motion.path=static \
  --set sim.publish_frames=true
wait_for_log sim "plenoptic_raw.pgm"
B="$WORK/bench"
"$DEPTH" export --raw "$B/plenoptic_raw.pgm" --description "$B/plenoptic_description.yaml" --out "$WORK/cloud.pcd" \
  --total-focus "$WORK/focus.pgm" >"$WORK/export.log" 2>&1 || { cat "$WORK/export.log"; fail "export to PCD"; }
"$DEPTH" export --raw "$B/plenoptic_raw.pgm" --description "$B/plenoptic_description.yaml" --out "$WORK/cloud.ply" \
  --ascii --units m >>"$WORK/export.log" 2>&1 || { cat "$WORK/export.log"; fail "export to PLY"; }
python3 - "$WORK/cloud.pcd" "$WORK/cloud.ply" "$WORK/focus.pgm" <<'PY' || fail "exported files"
import struct, sys
pcd = open(sys.argv[1], "rb").read()
head, _, body = pcd.partition(b"DATA binary\n")
fields = dict(l.split(b" ", 1) for l in head.splitlines() if not l.startswith(b"#"))
assert fields[b"FIELDS"] == b"x y z intensity", fields
n = int(fields[b"POINTS"])
assert n > 2000, n
pts = [struct.unpack_from("<4f", body, 16 * i) for i in range(n)]
zs = sorted(p[2] for p in pts)
med = zs[n // 2]
assert 185 < med < 215, med  # the fixture at ~200 mm (mm units)
ply = open(sys.argv[2]).read().splitlines()
assert ply[0] == "ply" and "format ascii 1.0" in ply[1], ply[:3]
count = int(next(l for l in ply if l.startswith("element vertex")).split()[-1])
assert count == n, (count, n)
start = ply.index("end_header") + 1
z = sorted(float(l.split()[2]) for l in ply[start:start + count])
assert 0.185 < z[count // 2] < 0.215, z[count // 2]  # --units m
pgm = open(sys.argv[3], "rb").read()
assert pgm.startswith(b"P5\n510 384\n255\n"), pgm[:20]
print(f"{n} points, median z {med:.1f} mm")
PY
# Bad input.
head -c 1000 "$B/plenoptic_raw.pgm" >"$WORK/short.pgm"
if "$DEPTH" export --raw "$WORK/short.pgm" --description "$B/plenoptic_description.yaml" --out "$WORK/x.pcd" 2>"$WORK/err1"; then
  fail "a truncated raw file was accepted"
fi
grep -q "truncated PGM data" "$WORK/err1" || fail "truncated file: $(cat "$WORK/err1")"
printf 'P5\n64 48\n255\n' >"$WORK/small.pgm"; head -c 3072 /dev/zero >>"$WORK/small.pgm"
rc=0
"$DEPTH" export --raw "$WORK/small.pgm" --description "$B/plenoptic_description.yaml" --out "$WORK/x.pcd" 2>"$WORK/err2" || rc=$?
[ "$rc" -eq 1 ] || fail "wrong-size raw: exit code $rc"
grep -q "is 64x48, the description's sensor is 1020x767" "$WORK/err2" || fail "wrong size: $(cat "$WORK/err2")"
rc=0
"$DEPTH" export --raw "$B/plenoptic_raw.pgm" --description "$B/plenoptic_description.yaml" --out "$WORK/x.txt" 2>"$WORK/err3" || rc=$?
[ "$rc" -eq 2 ] || fail "bad extension: exit code $rc"
grep -q "must be .pcd or .ply" "$WORK/err3" || fail "bad extension: $(cat "$WORK/err3")"
"$DEPTH" export --raw "$WORK/nothing.pgm" --description "$B/plenoptic_description.yaml" --out "$WORK/x.pcd" 2>"$WORK/err4" &&
  fail "a missing raw file was accepted"
grep -q "cannot open" "$WORK/err4" || fail "missing file: $(cat "$WORK/err4")"
[ ! -e "$WORK/x.pcd" ] || fail "a failed export left a file"
"$DEPTH" export --help | grep -q "usage: nirtrack-depth export" || fail "export --help"

# From a recording.
RECORD="$NIRTRACK_BIN/record/nirtrack-record"
"$RECORD" --domain "$DOMAIN" --out "$WORK/raw.mcap" --set 'record.topics=[plenoptic/raw,plenoptic/description]' \
  >"$WORK/rec.log" 2>&1 &
rec=$!
sleep 3
kill -INT $rec; wait $rec || fail "recorder"
"$DEPTH" export --recording "$WORK/raw.mcap" --frame 2 --out "$WORK/rec.pcd" >"$WORK/rec_export.log" 2>&1 ||
  fail "export from a recording: $(cat "$WORK/rec_export.log")"
grep -q "raw.mcap plenoptic/raw #2 (stamp" "$WORK/rec_export.log" || fail "export did not name the frame: $(cat "$WORK/rec_export.log")"
stamp=$(sed -n 's/.*(stamp \([0-9]*\)).*/\1/p' "$WORK/rec_export.log")
"$DEPTH" export --recording "$WORK/raw.mcap" --stamp "$stamp" --out "$WORK/rec2.pcd" >"$WORK/rec_export2.log" 2>&1 ||
  fail "export by stamp: $(cat "$WORK/rec_export2.log")"
cmp -s "$WORK/rec.pcd" "$WORK/rec2.pcd" || fail "the same frame by index and by stamp gave different clouds"
python3 - "$WORK/rec.pcd" <<'PY' || fail "cloud from the recording"
import struct, sys
pcd = open(sys.argv[1], "rb").read()
head, _, body = pcd.partition(b"DATA binary\n")
n = int(dict(l.split(b" ", 1) for l in head.splitlines() if not l.startswith(b"#"))[b"POINTS"])
zs = sorted(struct.unpack_from("<4f", body, 16 * i)[2] for i in range(n))
assert n > 2000 and 185 < zs[n // 2] < 215, (n, zs[n // 2])
print(f"from the recording: {n} points, median z {zs[n // 2]:.1f} mm")
PY
rc=0
"$DEPTH" export --recording "$WORK/raw.mcap" --frame 100000 --out "$WORK/none.pcd" 2>"$WORK/err5" || rc=$?
[ "$rc" -eq 1 ] && grep -q "has only .* frames; no frame 100000" "$WORK/err5" || fail "missing frame: $(cat "$WORK/err5")"
[ ! -e "$WORK/none.pcd" ] || fail "a failed export left a file"
echo PASS
