#!/usr/bin/env bash
# ParaView opens a sphark output for real: runs a 1D and a 2D case, loads each .xmf with
# pvbatch (under a private Xvfb) and checks the points, fields and times of
# every snapshot (check_output.py); renders the 2D density to OUT_DIR/paraview.png.
#   paraview_test.sh SPHARK_EXE SOURCE_DIR OUT_DIR
set -euo pipefail
sphark="$1" src="$2" out="$3"
mkdir -p "$out"
cd "$out"
"$sphark" run "$src/cases/shock_tube_1d.toml" -q -f -o st1d.h5 --set particles.count=200 \
  --set "output.times=[0.05, 0.1, 0.2, 0.3]"
"$sphark" run "$src/cases/shock_tube_2d.toml" -q -f -o st2d.h5 --set particles.count=4000 \
  --set "output.times=[0.1, 0.2]"
# What ParaView must show, read with h5py (not inside pvbatch: two HDF5 libraries in one process).
/usr/bin/python3 "$src/tests/paraview/expected.py" st1d.h5 st1d.json
/usr/bin/python3 "$src/tests/paraview/expected.py" st2d.h5 st2d.json
# A private virtual X server (Debian's ParaView renders through GLX only). -displayfd lets
# Xvfb pick a free display itself; -noreset: no server reset between the two clients (a
# client connecting during the reset fails with "bad X server connection").
rm -f display
Xvfb -displayfd 3 -screen 0 1280x1024x24 -nolisten tcp -noreset 3> display 2> xvfb.log &
xvfb=$!
trap 'kill "$xvfb" 2> /dev/null || true' EXIT
for _ in $(seq 200); do [ -s display ] && break; sleep 0.05; done
[ -s display ] || { echo "FAIL: Xvfb did not start"; cat xvfb.log; exit 1; }
export DISPLAY=":$(head -n1 display)"
pvbatch "$src/tests/paraview/check_output.py" "$out/st1d.xmf" "$out/st1d.json" 1 "0,0.05,0.1,0.2,0.3" -  # -: no PNG
pvbatch "$src/tests/paraview/check_output.py" "$out/st2d.xmf" "$out/st2d.json" 2 "0,0.1,0.2" "$out/paraview.png"
