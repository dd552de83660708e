#!/usr/bin/env bash
# Fails (naming the files) when a tracked C++ source differs from the repository's .clang-format style.
# Usage: scripts/check-format.sh   (run by CTest as style.clang_format; fix with clang-format -i FILE)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
if ! git rev-parse --is-inside-work-tree > /dev/null 2>&1; then
  echo "check-format: not a git checkout, nothing to check"
  exit 0
fi
mapfile -t files < <(git ls-files '*.cpp' '*.hpp' '*.h' '*.cc')
# One clang-format process for all files; each difference is reported as "FILE:LINE:COL: error: ...".
report="$(clang-format --dry-run --Werror "${files[@]}" 2>&1 || true)"
mapfile -t unformatted < <(printf '%s\n' "$report" | grep -oE '^[^:]+:[0-9]+:[0-9]+: error' | cut -d: -f1 | sort -u)
if [ "${#unformatted[@]}" -gt 0 ]; then
  echo "check-format: ${#unformatted[@]} of ${#files[@]} files need clang-format -i: ${unformatted[*]}"
  exit 1
fi
echo "check-format: ${#files[@]} files formatted"
