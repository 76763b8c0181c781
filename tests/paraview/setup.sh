#!/usr/bin/env bash
# CTest fixture of the "paraview" tests: installs Debian's ParaView Python (pvpython, pvbatch)
# and a virtual X server (Debian's ParaView renders through X/GLX only: no EGL or OSMesa
# build), if missing. Safe to run again.
set -euo pipefail
packages=(python3-paraview paraview xvfb libglx-mesa0 libgl1-mesa-dri)  # Mesa: software GLX under Xvfb
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "paraview setup: installing ${missing[*]}" >&2
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
fi
command -v pvbatch && command -v xvfb-run
