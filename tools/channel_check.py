#!/usr/bin/python3
"""Checks a channel / re-entry output against its inflow state: per snapshot, the particle
count and the largest relative deviation of density and x-velocity from the state of the
first region, over the particles more than 2h from the ends of the domain.
   /usr/bin/python3 tools/channel_check.py OUTPUT.h5"""
import sys
import tomllib
import h5py
import numpy as np

f = h5py.File(sys.argv[1], "r")
case = tomllib.loads(f.attrs["case"].decode() if isinstance(f.attrs["case"], bytes) else f.attrs["case"])
reg = case["regions"][0]
rho0, u0 = reg["density"], reg["velocity"][0]
lo, hi = case["domain"]["min"][0], case["domain"]["max"][0]
snaps = sorted(f["snapshots"])
n0 = f["snapshots"][snaps[0]]["density"].shape[0]
count = case["particles"]["count"]
dim = case["dimension"]
dx = (hi - lo) / (count if dim == 1 else round((count * (hi - lo) / np.prod(
    [case["domain"]["max"][d] - case["domain"]["min"][d] for d in range(1, dim)])) ** (1 / dim)))
h = case["particles"].get("h_factor", 1.3) * dx
print("# snapshot time count count-n0 max|rho/rho0-1| max|u/u0-1|   (x in [%g, %g], 2h = %.4g)" % (lo + 2 * h, hi - 2 * h, 2 * h))
for k in snaps:
    g = f["snapshots"][k]
    x = g["position"][:, 0]
    m = (x > lo + 2 * h) & (x < hi - 2 * h)
    dr = np.abs(g["density"][m] / rho0 - 1).max()
    du = np.abs(g["velocity"][m, 0] / u0 - 1).max()
    print("%s %8.3f %6d %+5d %10.3e %10.3e" % (k, g.attrs["time"], x.size, x.size - n0, dr, du))
