# Every executable answers --help and --version; bad options and bad config
# are errors (exit 2) that name the option, file and key.
source "$(dirname "$0")/lib.sh"
for exe in "$CLI" "$PROBE" "$NIRTRACK_BIN/sim/nirtrack-sim" "$NIRTRACK_BIN/capture/nirtrack-capture" \
           "$NIRTRACK_BIN/track/nirtrack-track" "$NIRTRACK_BIN/depth/nirtrack-depth" "$NIRTRACK_BIN/calibrate/nirtrack-calibrate" \
           "$NIRTRACK_BIN/record/nirtrack-record" "$NIRTRACK_BIN/record/nirtrack-replay" "$NIRTRACK_BIN/eval/nirtrack-eval" \
           "$NIRTRACK_BIN/../examples/nirtrack-robot-client" "$NIRTRACK_BIN/igtl/nirtrack-igtl" \
           "$NIRTRACK_BIN/console/nirtrack-console"; do
  "$exe" --help >"$WORK/help.txt" || fail "$exe --help failed"
  grep -q "usage:" "$WORK/help.txt" || fail "$exe --help prints no usage"
  "$exe" --version >"$WORK/version.txt" && grep -q "0\.[0-9]" "$WORK/version.txt" || fail "$exe --version"
done
root=$(cd "$(dirname "$0")/../.." && pwd)
for script in deploy/build.sh deploy/test.sh deploy/demo.sh deploy/experiments.sh deploy/calibrate-bench.sh deploy/install-deps.sh deploy/install-js-tools.sh \
              deploy/tune-network.sh deploy/bench-network.sh deploy/install-systemd.sh deploy/security/make-security.sh bench/capture/run.sh bench/transport/run.sh; do
  "$root/$script" --help >"$WORK/help.txt" && grep -q . "$WORK/help.txt" || fail "$script --help"
  "$root/$script" --version >"$WORK/version.txt" && grep -q "nirtrack 0\." "$WORK/version.txt" || fail "$script --version"
done
CALIB="$NIRTRACK_BIN/calibrate/nirtrack-calibrate"
for sub in board robot serve; do
  "$CALIB" $sub --help >"$WORK/help.txt" && grep -q "usage:" "$WORK/help.txt" || fail "nirtrack-calibrate $sub --help"
done
"$CALIB" list --help >"$WORK/help.txt" && grep -q "use VERSION" "$WORK/help.txt" || fail "nirtrack-calibrate list --help"
for sub in info recover; do
  "$RECORD" $sub --help >"$WORK/help.txt" && grep -q "usage: nirtrack-record $sub" "$WORK/help.txt" || fail "nirtrack-record $sub --help"
done
set +e
"$RECORD" info 2>"$WORK/err.txt"; rc=$?
"$RECORD" --set record.compression=gzip 2>"$WORK/err2.txt"; rc2=$?
"$REPLAY" --domain "$DOMAIN" 2>"$WORK/err3.txt"; rc3=$?
set -e
[[ $rc == 2 ]] && grep -q "FILE" "$WORK/err.txt" || fail "info without FILE not refused: $(cat "$WORK/err.txt")"
[[ $rc2 == 2 ]] && grep -q "record.compression" "$WORK/err2.txt" || fail "bad record.compression not rejected"
[[ $rc3 == 2 ]] && grep -q "no recording given" "$WORK/err3.txt" || fail "replay without a file: exit $rc3"
set +e
"$CALIB" robot 2>"$WORK/err.txt"; rc=$?
set -e
[[ $rc == 2 ]] && grep -q "robot.fixture_file is required" "$WORK/err.txt" || fail "robot without fixture not refused"
for sub in topics echo hz status control track launch; do
  "$CLI" $sub --help >"$WORK/help.txt" && grep -q "usage: nirtrack $sub" "$WORK/help.txt" || fail "nirtrack $sub --help"
done
set +e
"$PROBE" --bogus 2>"$WORK/err.txt"; rc=$?
set -e
[[ $rc == 2 ]] && grep -q "unknown option '--bogus'" "$WORK/err.txt" || fail "bad option not rejected"
printf 'probe:\n  mode: publish\n  widht_px: 10\n' >"$WORK/bad.yaml"
set +e
"$PROBE" --config "$WORK/bad.yaml" 2>"$WORK/err.txt"; rc=$?
set -e
cat "$WORK/err.txt"
[[ $rc == 2 ]] || fail "bad config did not exit 2"
grep -q "$WORK/bad.yaml:3: unknown key 'probe.widht_px' (did you mean 'probe.width_px'?)" "$WORK/err.txt" \
  || fail "bad key not named"
set +e
"$PROBE" --set probe.image_rate_hz=-1 2>"$WORK/err.txt"; rc=$?
set -e
[[ $rc == 2 ]] && grep -q "key 'probe.image_rate_hz': -1 is outside" "$WORK/err.txt" || fail "bad value not named"
"$PROBE" --print-config --set probe.count=5 >"$WORK/config.txt"
grep -q "^  count: 5" "$WORK/config.txt" || fail "--print-config"
# The tracker: a bad fixture file and a bad value name the file / key; an unknown tracker action is exit 2.
printf 'tools:\n  - name: probe\n    markers:\n      - {id: 0, position_mm: [0, 0]}\n' >"$WORK/tools.yaml"
set +e
"$NIRTRACK_BIN/track/nirtrack-track" --domain "$DOMAIN" --tools "$WORK/tools.yaml" 2>"$WORK/err.txt"; rc=$?
"$NIRTRACK_BIN/track/nirtrack-track" --set track.mode=magic 2>"$WORK/err2.txt"; rc2=$?
"$CLI" track jump 2>"$WORK/err3.txt"; rc3=$?
set -e
[[ $rc != 0 ]] && grep -q "tools.yaml: tools\[0\] (probe) markers\[0\]: position_mm must be \[x, y, z\]" "$WORK/err.txt" \
  || fail "bad fixture file not named: $(cat "$WORK/err.txt")"
[[ $rc2 == 2 ]] && grep -q "track.mode" "$WORK/err2.txt" || fail "bad track.mode not rejected"
[[ $rc3 == 2 ]] && grep -q "unknown action 'jump'" "$WORK/err3.txt" || fail "bad tracker action not rejected"
echo PASS
