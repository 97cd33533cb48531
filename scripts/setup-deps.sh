#!/usr/bin/env bash
# Installs the Debian 12 packages cadinspect needs. Skips what is installed; runs
# apt-get update once, only when something must be installed.
#   scripts/setup-deps.sh            build and test dependencies
#   scripts/setup-deps.sh --bench    also the peers of the benchmarks (Open3D, SciPy, ViSP)
#   scripts/setup-deps.sh --fuzz     also clang and libFuzzer
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libeigen3-dev libopencv-dev libembree-dev libtbb-dev libassimp-dev
  libocct-data-exchange-dev libocct-modeling-algorithms-dev libocct-modeling-data-dev
  libocct-foundation-dev libocct-visualization-dev
  libpcl-dev  # point clouds (~80 MB download with its Boost, VTK and Qt headers)
  libglpk-dev nlohmann-json3-dev libcli11-dev libspdlog-dev libfmt-dev libsqlite3-dev sqlite3
  libgtest-dev libgmock-dev libbenchmark-dev
  chromium  # tests only: report_chromium_test opens report.html headless (~120 MB download, ~410 MB installed)
  libaravis-dev aravis-tools  # GenICam cameras; the tools' fake GigE Vision camera serves the camera tests
  python3  # tests only: cli_test.sh compares calibrate's camera.json with the simulation's truth
)
for arg in "$@"; do
  case "$arg" in
    # libvisp-dev: ViSP's model-based tracker, track_bench's peer; ViSP's CMake package
    # comes only with the whole libvisp-dev (every module), not with libvisp-mbt-dev
    --bench) packages+=(python3 python3-numpy python3-open3d python3-scipy libvisp-dev) ;;
    --fuzz) packages+=(clang libclang-rt-dev) ;;
    *) echo "setup-deps.sh: unknown option $arg" >&2; exit 2 ;;
  esac
done

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
echo "setup-deps.sh: installing ${missing[*]}"
sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
