#!/usr/bin/env bash
# The test suite: installs what is missing, builds, runs every test with ctest.
#   deploy/test.sh                 # everything (labels unit, integration, slow)
#   deploy/test.sh -L unit         # extra arguments go to ctest
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/deploy/install-deps.sh"
"$root/deploy/build.sh"
cd "$root/build"
# Stale shared-memory segments of killed test processes would only waste /dev/shm.
fastdds shm clean >/dev/null 2>&1 || true
ctest --output-on-failure -j 2 --timeout 300 "$@"
