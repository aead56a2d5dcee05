#!/usr/bin/env bash
# The C++ code's format (.clang-format, Debian's clang-format):
#   tools/format.sh           check every C/C++ file git tracks or would add;
#                             lists the ones clang-format would change, exit 1 if any
#   tools/format.sh --fix     format them in place
# The test suite runs the check (test format_check), so CI fails on a file
# that is not formatted.
set -euo pipefail
case "${1:-}" in
  -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
esac
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
formatter=$(command -v clang-format || command -v clang-format-14 || true)
[[ -n "$formatter" ]] || { echo "format.sh: clang-format is not installed (deploy/install-deps.sh)" >&2; exit 2; }
mapfile -t files < <(git ls-files --cached --others --exclude-standard '*.h' '*.hpp' '*.cpp' '*.cu')
[[ ${#files[@]} -gt 0 ]] || { echo "format.sh: no C++ files found (not a git checkout?)" >&2; exit 2; }
if [[ "${1:-}" == "--fix" ]]; then
  "$formatter" -i --style=file "${files[@]}"
  echo "format.sh: formatted ${#files[@]} files"
  exit 0
fi
bad=()
for f in "${files[@]}"; do
  "$formatter" --style=file --dry-run --Werror "$f" >/dev/null 2>&1 || bad+=("$f")
done
if [[ ${#bad[@]} -gt 0 ]]; then
  echo "format.sh: ${#bad[@]} of ${#files[@]} files are not formatted (tools/format.sh --fix):" >&2
  printf '  %s\n' "${bad[@]}" >&2
  exit 1
fi
echo "format.sh: ${#files[@]} files formatted"
