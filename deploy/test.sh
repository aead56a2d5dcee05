#!/usr/bin/env bash
# The test suite: installs what is missing, builds, runs every test with ctest.
#   deploy/test.sh                 # everything (labels unit, integration, slow)
#   deploy/test.sh -L unit         # extra arguments go to ctest
set -euo pipefail
case "${1:-}" in
  -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
  --version) echo "$(basename "$0") (nirtrack $(cat "$(dirname "$0")/../VERSION" 2>/dev/null || echo unknown))"; exit 0 ;;
esac
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/deploy/install-deps.sh"
# The independent MCAP reader (npm); without it those checks report SKIP.
"$root/deploy/install-js-tools.sh" || echo "test.sh: npm packages not installed; MCAP interoperability tests will be skipped" >&2
"$root/deploy/build.sh"
cd "$root/build"
# Stale shared-memory segments of killed test processes would only waste /dev/shm.
fastdds shm clean >/dev/null 2>&1 || true
# No retries: a test that fails once fails the suite.
ctest --output-on-failure -j 2 --timeout 300 "$@"
