#!/usr/bin/env bash
# Installs what is missing (Debian packages), configures and builds sphark in build/.
# Used by tools/run and tools/test; safe to run again (only missing packages are installed,
# the build is incremental).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${SPHARK_BUILD_DIR:-$here/build}"

packages=(cmake g++ make libsundials-dev libeigen3-dev libboost-test-dev libhdf5-dev
          libtomlplusplus-dev libcli11-dev libmuparser-dev libopenmpi-dev openmpi-bin libhdf5-openmpi-dev
          python3-h5py python3-matplotlib python3-numpy)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "bootstrap: installing ${missing[*]}" >&2
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
fi

if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=Release >&2
fi
cmake --build "$build" -j"$(nproc)" >&2
