#!/usr/bin/env bash
# The whole test suite, from nothing: installs packages, builds Release (warnings are errors) and runs every
# test, then builds and runs the same tests under AddressSanitizer + UndefinedBehaviorSanitizer (the `asan` test
# preset leaves out the whole-scene tests the Release pass runs; see CMakePresets.json). Prints each phase's time.
# Usage: scripts/test.sh [--no-sanitizers]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
sanitizers=1
[ "${1:-}" = "--no-sanitizers" ] && sanitizers=0
cd "$here"
start=$(date +%s)
phase_start=$start
phase() {  # phase NAME: prints how long the phase that just ended took
  local now
  now=$(date +%s)
  echo "test.sh: $1 took $(( now - phase_start )) s ($(( now - start )) s in all)"
  phase_start=$now
}
"$here/scripts/setup.sh" --preset release
phase "setup + Release build"
ctest --preset release
phase "Release tests"
if [ "$sanitizers" = 1 ]; then
  "$here/scripts/setup.sh" --preset asan --no-install
  phase "ASan + UBSan build"
  ctest --preset asan
  phase "ASan + UBSan tests"
  echo "test.sh: release + sanitizer suites passed in $(( $(date +%s) - start )) s"
else
  echo "test.sh: release suite passed in $(( $(date +%s) - start )) s"
fi
