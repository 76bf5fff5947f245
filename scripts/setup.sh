#!/usr/bin/env bash
# Installs what Undergrowth needs from Debian 12 (only the missing packages), then configures and
# builds. Usage: bash scripts/setup.sh [BUILD_DIR] [extra cmake args...]   (as root for apt)
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${1:-build/release}
shift || true

packages=(cmake ninja-build g++ pkg-config libeigen3-dev catch2 libfmt-dev libcli11-dev
          libyaml-cpp-dev libopencv-dev libbenchmark-dev opencv-doc
          pybind11-dev python3-dev python3-numpy python3-pytest python3-matplotlib
          libtiff-dev libgeotiff-dev gdal-bin dpkg-dev
          ros-base-dev librosbag-dev libtf2-ros-dev libsensor-msgs-dev libnav-msgs-dev
          libstd-msgs-dev libtf2-msgs-dev libdiagnostic-msgs-dev python3-rosmaster)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}" >&2
  if [ "$(id -u)" -ne 0 ]; then
    echo "setup: need root to install packages (re-run with sudo)" >&2
    exit 1
  fi
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@"
cmake --build "$build_dir" -j"$(nproc)"
