#!/usr/bin/env bash
# The whole test suite, from nothing: installs packages, builds Release (warnings are errors) and runs every
# test, then builds and runs the same tests under AddressSanitizer + UndefinedBehaviorSanitizer.
# Usage: scripts/test.sh [--no-sanitizers]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
sanitizers=1
[ "${1:-}" = "--no-sanitizers" ] && sanitizers=0
cd "$here"
start=$(date +%s)
"$here/scripts/setup.sh" --preset release
ctest --preset release
echo "test.sh: release suite passed in $(( $(date +%s) - start )) s"
if [ "$sanitizers" = 1 ]; then
  "$here/scripts/setup.sh" --preset asan --no-install
  ctest --preset asan
  echo "test.sh: release + sanitizer suites passed in $(( $(date +%s) - start )) s"
fi
