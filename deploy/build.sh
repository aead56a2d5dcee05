#!/usr/bin/env bash
# Configures and builds nirtrack into build/ (Ninja, ccache when present).
#   deploy/build.sh [extra cmake args]
# CMake's configure step runs again when extra arguments are given, and when
# the installed Debian packages changed since the last configure (after
# `deploy/install-deps.sh --bench`, say), so an optional part whose package
# is now there is found. What stays missing is listed at the end.
set -euo pipefail
case "${1:-}" in
  -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
  --version) echo "$(basename "$0") (nirtrack $(cat "$(dirname "$0")/../VERSION" 2>/dev/null || echo unknown))"; exit 0 ;;
esac
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
stamp=build/.nirtrack-packages
packages() { dpkg-query -W -f '${Package} ${Version}\n' 2>/dev/null | sha256sum | cut -d' ' -f1; }
now=$(packages)
if [[ ! -f build/build.ninja || $# -gt 0 || ! -f $stamp || "$(cat "$stamp")" != "$now" ]]; then
  [[ -f build/build.ninja && -f $stamp && $# -eq 0 ]] && echo "build.sh: the installed packages changed: configuring again"
  mkdir -p build
  rm -f "$stamp"
  cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "$@" | tee build/configure.log
  echo "$now" >"$stamp"
fi
cmake --build build -j "$(nproc)"
# Optional parts that this build left out, as the configure step said.
if [[ -f build/configure.log ]] && grep -E "not found|not registered" build/configure.log >/dev/null; then
  echo "build.sh: optional parts left out of this build:"
  grep -E "not found|not registered" build/configure.log | sed 's/^-- /  /'
fi
