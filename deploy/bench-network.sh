#!/usr/bin/env bash
# Adds the loopback addresses the virtual bench serves its GigE Vision cameras
# on: GVCP listens on UDP port 3956 of one address per camera, so the NIR
# camera takes 127.0.0.1 and the plenoptic camera 127.0.0.2; tests use
# 127.0.0.3..127.0.0.16 so they can run in parallel. Idempotent; needs root
# (CAP_NET_ADMIN). Undo with: deploy/bench-network.sh --remove
set -euo pipefail
case "${1:-}" in
  -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
  --version) echo "$(basename "$0") (nirtrack $(cat "$(dirname "$0")/../VERSION" 2>/dev/null || echo unknown))"; exit 0 ;;
esac
present=$(ip -4 addr show dev lo)
for n in $(seq 2 16); do
  addr=127.0.0.$n
  if [[ "${1:-}" == "--remove" ]]; then
    ip addr del "$addr/8" dev lo 2>/dev/null || true
  elif ! grep -q "inet $addr/" <<<"$present"; then
    ip addr add "$addr/8" dev lo label "lo:nt$n"
  fi
done
ip -4 addr show dev lo | grep -c "inet 127" | xargs echo "bench-network: loopback addresses on lo:"
