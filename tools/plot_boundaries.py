#!/usr/bin/python3
"""The paper's boundary figures from a sphark output (HDF5): for every snapshot after t = 0,
the particle positions coloured by density, and the density along x (all particles, so the
scatter across y shows the noise). Writes OUT_DIR/NAME_particles.png and NAME_density.png.
   /usr/bin/python3 tools/plot_boundaries.py OUTPUT.h5 OUT_DIR [--xlim XMIN XMAX]"""
import argparse
import os

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("output")
ap.add_argument("out_dir")
ap.add_argument("--xlim", nargs=2, type=float)
args = ap.parse_args()

f = h5py.File(args.output, "r")
dim = int(f.attrs["dimension"])
name = os.path.splitext(os.path.basename(args.output))[0]
snaps = [f["snapshots"][k] for k in sorted(f["snapshots"]) if f["snapshots"][k].attrs["time"] > 0]
if not snaps:
    raise SystemExit("no snapshot after t = 0 in " + args.output)
vmax = max(s["density"][:].max() for s in snaps)
os.makedirs(args.out_dir, exist_ok=True)

if dim >= 2:
    fig, axes = plt.subplots(len(snaps), 1, figsize=(9, 1.2 + 1.1 * len(snaps)), sharex=True, squeeze=False)
    for ax, s in zip(axes[:, 0], snaps):
        x = s["position"][:, 0]
        y = s["position"][:, 1]
        sc = ax.scatter(x, y, c=s["density"][:], s=1.5, cmap="viridis", vmin=0, vmax=vmax, linewidths=0)
        ax.set_ylabel("y")
        ax.set_title("t = %g  (%d particles)" % (s.attrs["time"], x.size), fontsize=9)
        if args.xlim:
            ax.set_xlim(*args.xlim)
    axes[-1, 0].set_xlabel("x")
    fig.colorbar(sc, ax=axes[:, 0], label="density", fraction=0.03)
    p = os.path.join(args.out_dir, name + "_particles.png")
    fig.savefig(p, dpi=110)
    print(p)

fig, ax = plt.subplots(figsize=(8, 4))
for s in snaps:
    ax.plot(s["position"][:, 0], s["density"][:], ".", ms=1.5, label="t = %g" % s.attrs["time"])
ax.set_xlabel("x")
ax.set_ylabel("density")
ax.set_title(name)
if args.xlim:
    ax.set_xlim(*args.xlim)
ax.legend(markerscale=6)
p = os.path.join(args.out_dir, name + "_density.png")
fig.savefig(p, dpi=110)
print(p)
