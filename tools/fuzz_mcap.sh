#!/usr/bin/env bash
# Fuzzes the recording readers (tests/fuzz/fuzz_mcap.cpp: summary, indexed
# read, linear scan, decoding with the file's own descriptors) with libFuzzer,
# AddressSanitizer and UndefinedBehaviorSanitizer, starting from the committed
# corpus, then merges new coverage back into it (minimised) so it can be
# committed (inputs under 12 KB, and the seeds). Needs clang (deploy/install-deps.sh --fuzz). Builds in build-fuzz/.
#
#   tools/fuzz_mcap.sh [SECONDS]       default 300
# A crash leaves crash-* files in the current directory and exits non-zero.
set -euo pipefail
case "${1:-}" in
  -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
  --version) echo "$(basename "$0") (nirtrack $(cat "$(dirname "$0")/../VERSION" 2>/dev/null || echo unknown))"; exit 0 ;;
esac
seconds=${1:-300}
root=$(cd "$(dirname "$0")/.." && pwd)
corpus="$root/tests/fuzz/corpus/mcap"
cmake -S "$root" -B "$root/build-fuzz" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DNIRTRACK_FUZZ=ON -DNIRTRACK_BUILD_TESTS=OFF \
  -DNIRTRACK_BUILD_BENCH=OFF -DNIRTRACK_CUDA=OFF \
  -DCMAKE_CXX_FLAGS="-fsanitize=address,undefined -fsanitize=fuzzer-no-link -fno-omit-frame-pointer" >/dev/null
cmake --build "$root/build-fuzz" --target fuzz_mcap
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp "$corpus"/* "$work"/
"$root/build-fuzz/tests/fuzz/fuzz_mcap" -max_total_time="$seconds" -rss_limit_mb=2048 -max_len=65536 \
  -timeout=10 -print_final_stats=1 "$work"
before=$(ls "$corpus" | wc -l)
"$root/build-fuzz/tests/fuzz/fuzz_mcap" -merge=1 "$corpus" "$work" 2>/dev/null
# The repository keeps the seeds and the new inputs under 12 KB (most of the
# coverage at a fraction of the size; the full set was in $work).
find "$corpus" -type f -size +12k ! -name 'seed-*' -delete
echo "fuzz_mcap: corpus $before -> $(ls "$corpus" | wc -l) files ($corpus)"
