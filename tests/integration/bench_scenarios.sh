# Every scenario file shipped in deploy/scenarios is valid for nirtrack-sim,
# and a bad one is rejected with its file, line and key.
source "$(dirname "$0")/lib.sh"
root=$(cd "$(dirname "$0")/../.." && pwd)
n=0
for f in "$root"/deploy/scenarios/*.yaml; do
  "$SIM" --config "$f" --print-config >/dev/null 2>"$WORK/err.txt" || { cat "$WORK/err.txt"; fail "$f rejected"; }
  n=$((n + 1))
done
[[ $n -ge 10 ]] || fail "only $n scenarios"
printf 'motion:\n  path: zigzag\n' >"$WORK/bad.yaml"
set +e
"$SIM" --config "$WORK/bad.yaml" 2>"$WORK/err.txt"; rc=$?
set -e
[[ $rc == 2 ]] && grep -q "bad.yaml:2: key 'motion.path': 'zigzag' is not one of" "$WORK/err.txt" || fail "bad path accepted"
printf 'board:\n  enabled: true\n  poses: ["1 2 3"]\n' >"$WORK/bad2.yaml"
set +e
"$SIM" --config "$WORK/bad2.yaml" 2>"$WORK/err.txt"; rc=$?
set -e
[[ $rc == 2 ]] && grep -q "board.poses: '1 2 3' is not 'x y z rx ry rz'" "$WORK/err.txt" || fail "bad pose accepted"
echo "PASS ($n scenarios)"
