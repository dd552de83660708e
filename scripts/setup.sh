#!/usr/bin/env bash
# Installs every Debian 12 package the project needs (idempotent), then configures and builds.
# Usage: scripts/setup.sh [--preset release|asan] [--no-install]
# Each package below is there for a reason:
#   build-essential cmake ninja-build pkg-config git   the build itself
#   libeigen3-dev        small dense linear algebra (poses, polar decomposition, GEE information matrices)
#   libbullet-dev        rigid-body layer and scene queries (proxy laryngoscope, ray casts)
#   libhdf5-dev          trial logs (C API wrapped in RAII)
#   libgsl-dev           wavelets (rocking), chi-square / normal distributions (scoring)
#   libnlopt-dev libnlopt-cxx-dev  constrained fallback optimizer for the ordinal fit
#   libopencv-dev        video writing and image I/O for rendered views; HighGUI window of the replay viewer
#   libosmesa6-dev libegl-dev     offscreen OpenGL contexts
#   libgtest-dev libgmock-dev libbenchmark-dev    tests and benchmarks
#   libcli11-dev         the `eti` command line
#   nlohmann-json3-dev   scene, schema and model JSON
#   libfmt-dev           formatting of messages and tables
#   libcairo2-dev        feature plots (PNG)
#   clang-format         code style
#   clang-14 libclang-rt-14-dev libomp-14-dev   the fuzz preset: libFuzzer + sanitizer runtimes, OpenMP under clang
#   python3-numpy python3-h5py python3-scipy python3-pywt   test-time peers (h5py reads our logs;
#                        SciPy find_peaks and PyWavelets check the feature extractors)
#   r-base-core r-cran-ordinal r-cran-rpart               test-time peers for the scoring model
#   libassimp-dev        patient meshes: OBJ / STL / PLY segmentations (ITK-SNAP, 3D Slicer) read in place of a part
#   libopenigtlink-dev   live tracker input (OpenIGTLink TRANSFORM / POSITION from a PLUS server)
#   xvfb xdotool         test-time: the viewer runs under a virtual X server, driven by synthetic keys
#   snakemake            the cohort workflow that fans per-trial work out (tested locally)
#   chromium             test-time: the cohort HTML report is opened headless (DOM + screenshot)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
preset=release
install=1
while [ $# -gt 0 ]; do
  case "$1" in
    --preset) preset="$2"; shift 2 ;;
    --no-install) install=0; shift ;;
    *) echo "setup.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
done

packages=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libbullet-dev libhdf5-dev libgsl-dev libnlopt-dev libnlopt-cxx-dev
  libopencv-dev libosmesa6-dev libegl-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev nlohmann-json3-dev libfmt-dev libcairo2-dev clang-format
  clang-14 libclang-rt-14-dev libomp-14-dev
  python3 python3-numpy python3-h5py python3-scipy python3-pywt
  r-base-core r-cran-ordinal r-cran-rpart
  libopenigtlink-dev libassimp-dev
  xvfb xdotool snakemake chromium
)

if [ "$install" = 1 ]; then
  missing=()
  for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    echo "setup: installing ${#missing[@]} Debian packages: ${missing[*]}"
    sudo_cmd=""
    [ "$(id -u)" = 0 ] || sudo_cmd="sudo"
    $sudo_cmd apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  else
    echo "setup: all Debian packages present"
  fi
fi

cd "$here"
cmake --preset "$preset" >/dev/null
cmake --build --preset "$preset"
