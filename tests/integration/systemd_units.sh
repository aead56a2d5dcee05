# The systemd units of deploy/systemd, as deploy/install-systemd.sh installs
# them (into a staging root), pass `systemd-analyze verify` with their
# ExecStart pointed at this build; the role's environment and per-service
# option files are written and not overwritten on a second run.
source "$(dirname "$0")/lib.sh"
command -v systemd-analyze >/dev/null || { echo "SKIP: no systemd-analyze"; exit 77; }
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
"$ROOT/deploy/install-systemd.sh" --role or --root "$WORK/root" >"$WORK/install.txt" || fail "install-systemd: $(cat "$WORK/install.txt")"
etc="$WORK/root/etc/nirtrack"
for f in host.env capture-nir.env capture-plenoptic.env track.env record.env console.env calibrate.env depth.env; do
  [[ -f "$etc/$f" ]] || fail "no $f"
done
grep -q "^NIRTRACK_ROLE=or" "$etc/host.env" || fail "host.env is not the OR host's"
echo "# edited" >>"$etc/track.env"
"$ROOT/deploy/install-systemd.sh" --role or --root "$WORK/root" >/dev/null || fail "second install"
grep -q "# edited" "$etc/track.env" || fail "an existing option file was overwritten"
mkdir -p "$WORK/verify"
for f in "$WORK"/root/etc/systemd/system/*; do
  sed -e "s|/usr/local/bin/nirtrack-\([a-z]*\)|$NIRTRACK_BIN/\1/nirtrack-\1|" -e "s|/etc/nirtrack/|$etc/|g" "$f" >"$WORK/verify/$(basename "$f")"
done
cp "$WORK/verify/nirtrack-capture@.service" "$WORK/verify/nirtrack-capture@nir.service"
(cd "$WORK/verify" && systemd-analyze verify nirtrack-*.service nirtrack.target) >"$WORK/verify.txt" 2>&1 || fail "systemd-analyze verify: $(cat "$WORK/verify.txt")"
if grep -v "^$" "$WORK/verify.txt" | grep -q .; then fail "systemd-analyze warnings: $(cat "$WORK/verify.txt")"; fi
echo "$(ls "$WORK/verify" | wc -l) units verified"
rc=0
"$ROOT/deploy/install-systemd.sh" --root "$WORK/x" >/dev/null 2>&1 || rc=$?
[[ $rc == 2 ]] || fail "a missing --role is not an error (exit $rc)"
echo PASS
