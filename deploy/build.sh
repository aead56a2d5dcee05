#!/usr/bin/env bash
# Configures and builds nirtrack into build/ (Ninja, ccache when present).
#   deploy/build.sh [extra cmake args]
set -euo pipefail
case "${1:-}" in
  -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
  --version) echo "$(basename "$0") (nirtrack $(cat "$(dirname "$0")/../VERSION" 2>/dev/null || echo unknown))"; exit 0 ;;
esac
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
if [[ ! -f build/build.ninja ]]; then
  cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "$@"
fi
cmake --build build -j "$(nproc)"
