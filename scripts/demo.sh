#!/usr/bin/env bash
# The main job from nothing: installs packages, builds Release, then runs `eti demo` on the default scene.
# Usage: scripts/demo.sh [eti demo options, e.g. -o out/demo --scene preterm-difficult --seed 3]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$here/scripts/setup.sh" --preset release
cd "$here"
exec "$here/build/release/bin/eti" demo "$@"
