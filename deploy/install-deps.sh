#!/usr/bin/env bash
# Installs every Debian 12 package nirtrack needs to build, test and run.
#
# Idempotent: packages already present are left alone, and apt is only asked
# for the missing ones. Safe to run as root on a fresh Debian 12 machine, and
# through sudo otherwise.
#
#   deploy/install-deps.sh           # build + runtime + test dependencies
#   deploy/install-deps.sh --check   # only report what is missing (exit 1 if any)
#   deploy/install-deps.sh --bench   # also what only the benchmarks use (ViSP for
#                                    # the vpDot2 comparison in bench/tracking)
#   deploy/install-deps.sh --fuzz    # also clang and libFuzzer (tools/fuzz_mcap.sh)
#
# Node.js and npm (for the independent MCAP reader in the tests, see
# deploy/install-js-tools.sh) are installed from Debian only when no `node`
# is on PATH, so a newer Node.js already on the machine is left alone.
set -euo pipefail
case "${1:-}" in
  -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
  --version) echo "$(basename "$0") (nirtrack $(cat "$(dirname "$0")/../VERSION" 2>/dev/null || echo unknown))"; exit 0 ;;
esac

packages=(
  # toolchain
  build-essential cmake ninja-build ccache pkg-config git python3 iproute2 procps
  # plots (tools/plot_run.py, tools/results_tables.py)
  python3-matplotlib
  # the isolation test traces which files the services open
  strace
  # DDS: Fast DDS 2.9 (fastrtps), Fast CDR, the IDL code generator and CLI tools
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools default-jre-headless
  # vision, geometry, serialisation, cameras
  libopencv-dev libpcl-dev libeigen3-dev libprotobuf-dev protobuf-compiler
  libaravis-dev aravis-tools aravis-tools-cli
  # recordings: chunk compression and checksums
  liblz4-dev libzstd-dev zlib1g-dev
  # the OpenIGTLink bridge (3D Slicer, PLUS)
  libopenigtlink-dev
  # the operator console's HTTP server
  libcpp-httplib-dev
  # small libraries: config files (YAML), JSON output, Raytrix calibration files (XML)
  libyaml-cpp-dev nlohmann-json3-dev libtinyxml2-dev
  # tests and benchmarks; Cyclone DDS: the cross-vendor interop test (a second DDS implementation);
  # chromium (headless) and curl: the web console's end-to-end test; clang-format: the format check
  libgtest-dev libgmock-dev libbenchmark-dev cyclonedds-dev cyclonedds-tools chromium curl clang-format
)
check_only=false
for arg in "$@"; do
  case "$arg" in
    --bench) packages+=(libvisp-dev) ;;
    --fuzz) packages+=(clang libclang-rt-14-dev) ;;
    --check) check_only=true ;;
    *) echo "install-deps: unknown argument '$arg' (see --help)" >&2; exit 2 ;;
  esac
done

command -v node >/dev/null 2>&1 || packages+=(nodejs npm)

missing=()
for p in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  if [[ "$status" != *"install ok installed"* ]]; then
    missing+=("$p")
  fi
done

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi
if $check_only; then
  echo "install-deps: missing: ${missing[*]}"
  exit 1
fi

echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
sudo_cmd=()
[[ $(id -u) -eq 0 ]] || sudo_cmd=(sudo)
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install-deps: done"
