#!/usr/bin/env bash
# Installs nirtrack's systemd units (deploy/systemd/) for one host role, for a
# host that runs nirtrack under systemd instead of `nirtrack launch`:
#   - the units into /etc/systemd/system, the DDS profiles into
#     /usr/local/share/nirtrack/profiles.xml;
#   - /etc/nirtrack/host.env from deploy/hosts/ROLE-host.env, and one
#     /etc/nirtrack/SERVICE.env per service (NIRTRACK_ARGS=...), unless they exist:
#     edit them (addresses, camera serials) before starting;
#   - a system user 'nirtrack'; then enables the role's units under nirtrack.target.
# The binaries come from `cmake --install build` (into /usr/local/bin).
#
#   deploy/install-systemd.sh --role or|gpu [--root DIR]
#     --root DIR   install under DIR instead of / (a staging tree; no user, no systemctl)
#   Then: systemctl start nirtrack.target; systemctl status 'nirtrack-*'; journalctl -u nirtrack-track
set -euo pipefail
case "${1:-}" in
  -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
  --version) echo "$(basename "$0") (nirtrack $(cat "$(dirname "$0")/../VERSION" 2>/dev/null || echo unknown))"; exit 0 ;;
esac
here=$(cd "$(dirname "$0")" && pwd)
role="" root=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --role) role=${2:-}; shift 2 ;;
    --root) root=${2:-}; shift 2 ;;
    *) echo "install-systemd: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
case "$role" in
  or) units=(nirtrack-discovery.service nirtrack-capture@nir.service nirtrack-capture@plenoptic.service
             nirtrack-calibrate.service nirtrack-track.service nirtrack-record.service nirtrack-console.service) ;;
  gpu) units=(nirtrack-depth.service) ;;
  *) echo "install-systemd: --role or|gpu is required" >&2; exit 2 ;;
esac
etc="$root/etc/nirtrack"
systemd_dir="$root/etc/systemd/system"
share="$root/usr/local/share/nirtrack"
mkdir -p "$etc" "$systemd_dir" "$share"
cp "$here"/systemd/*.service "$here"/systemd/nirtrack.target "$systemd_dir/"
cp "$here/dds/profiles.xml" "$share/profiles.xml"
[[ -f "$etc/host.env" ]] || cp "$here/hosts/$role-host.env" "$etc/host.env"
declare -A args=(
  [capture-nir]='NIRTRACK_ARGS=--camera NIR-SERIAL'
  [capture-plenoptic]='NIRTRACK_ARGS=--camera PLENOPTIC-SERIAL --name plenoptic --topic plenoptic/raw --set camera.frame_rate_hz=5'
  [calibrate]='NIRTRACK_ARGS=--dir /var/lib/nirtrack/calibration'
  [track]='NIRTRACK_ARGS=--tools /etc/nirtrack/fixture.yaml'
  [record]='NIRTRACK_ARGS=--out /var/lib/nirtrack/recordings/run.mcap'
  [console]='NIRTRACK_ARGS=--token-file /var/lib/nirtrack/console.token'
  [depth]='NIRTRACK_ARGS=--mode targeted'
  [igtl]='NIRTRACK_ARGS=--bind 127.0.0.1'
)
for name in "${!args[@]}"; do
  f="$etc/$name.env"
  [[ -f "$f" ]] || printf '# Options of this service (see its --help and docs/configuration.md)\n%s\n' "${args[$name]}" >"$f"
done
echo "install-systemd: units in $systemd_dir, environment in $etc (edit host.env and the *.env files)"
if [[ -n "$root" ]]; then
  echo "install-systemd: staging tree $root: no user created, nothing enabled (would enable: ${units[*]})"
  exit 0
fi
id nirtrack >/dev/null 2>&1 || useradd --system --no-create-home --shell /usr/sbin/nologin nirtrack
install -d -o nirtrack -g nirtrack /var/lib/nirtrack /var/lib/nirtrack/recordings
systemctl daemon-reload
systemctl enable nirtrack.target "${units[@]}"
echo "install-systemd: enabled ${units[*]}; start with: systemctl start nirtrack.target"
