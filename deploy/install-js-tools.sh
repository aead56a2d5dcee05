#!/usr/bin/env bash
# Installs the npm packages the tests use (tests/js/package.json, versions
# pinned by its package-lock.json) into tests/js/node_modules: Foxglove's
# @mcap/core and @mcap/support, the independent MCAP reader of the recorder's
# interoperability tests, and playwright-core, which drives Debian's chromium
# (deploy/install-deps.sh) in the web console's end-to-end test. Needs Node.js and the npm registry; does nothing when
# they are already installed at the locked versions.
#
#   deploy/install-js-tools.sh
set -euo pipefail
case "${1:-}" in
  -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
  --version) echo "$(basename "$0") (nirtrack $(cat "$(dirname "$0")/../VERSION" 2>/dev/null || echo unknown))"; exit 0 ;;
esac
dir=$(cd "$(dirname "$0")/../tests/js" && pwd)
command -v npm >/dev/null 2>&1 || { echo "install-js-tools: npm not found (deploy/install-deps.sh installs it)" >&2; exit 1; }
stamp="$dir/node_modules/.nirtrack-lock"
if [[ -f "$stamp" ]] && cmp -s "$stamp" "$dir/package-lock.json"; then
  echo "install-js-tools: npm packages present"
  exit 0
fi
echo "install-js-tools: npm ci in $dir"
(cd "$dir" && npm ci --no-audit --no-fund --loglevel=error)
cp "$dir/package-lock.json" "$stamp"
