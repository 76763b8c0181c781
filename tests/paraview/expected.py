#!/usr/bin/python3
"""expected.py FILE.h5 OUT.json: what ParaView must show of each snapshot, read with h5py."""
import json
import sys

import h5py

out = []
with h5py.File(sys.argv[1], "r") as f:
    dim = int(f.attrs["dimension"])
    for name in sorted(f["snapshots"], key=lambda s: (len(s), s)):
        g = f["snapshots"][name]
        e = {"time": float(g.attrs["time"]), "n": int(g["density"].shape[0])}
        for k in ["density", "pressure", "internal_energy"]:
            e[k] = [float(g[k][()].min()), float(g[k][()].max())]
        pos = g["position"][()].reshape(-1, dim)
        e["position"] = [[float(pos[:, d].min()), float(pos[:, d].max())] for d in range(dim)]
        out.append(e)
json.dump(out, open(sys.argv[2], "w"))
