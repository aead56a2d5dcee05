#!/usr/bin/env bash
# Raises the kernel's socket buffer limits so the 16 MiB UDP buffers asked for
# in deploy/dds/profiles.xml take effect (a 12.5 MB raw frame is ~200 UDP
# fragments; with the Debian default of 208 KiB a burst overflows the buffer
# and the reliable protocol has to repair it). Needs root. Persist with
#   deploy/tune-network.sh --persist   (writes /etc/sysctl.d/60-nirtrack.conf)
set -euo pipefail
case "${1:-}" in
  -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
  --version) echo "$(basename "$0") (nirtrack $(cat "$(dirname "$0")/../VERSION" 2>/dev/null || echo unknown))"; exit 0 ;;
esac
size=${NIRTRACK_SOCKET_BUFFER:-16777216}
settings=("net.core.rmem_max=$size" "net.core.wmem_max=$size" "net.core.rmem_default=$size" "net.core.wmem_default=$size")
for s in "${settings[@]}"; do sysctl -w "$s"; done
if [[ "${1:-}" == "--persist" ]]; then
  printf '%s\n' "# nirtrack: socket buffers for large DDS samples" "${settings[@]}" > /etc/sysctl.d/60-nirtrack.conf
  echo "written /etc/sysctl.d/60-nirtrack.conf"
fi
