#!/usr/bin/python3
"""compare_outputs.py REFERENCE.h5 OTHER.h5...: every snapshot of each OTHER against REFERENCE.

Passes when the times and particle ids agree exactly and every field agrees to round-off:
max |a - b| <= 1e-12 * max |a| per field and snapshot (the same operations in another order —
ARKStep's stage combination instead of N_VLinearSum — may differ in the last bit of a step,
and ~100 steps of a shock tube amplify that far less than 1e-12; measured: see the output).
"""
import sys

import h5py
import numpy as np

TOL = 1e-12
FIELDS = ["position", "velocity", "density", "internal_energy", "pressure", "mass", "id"]


def snaps(path):
    with h5py.File(path, "r") as f:
        names = sorted(f["snapshots"], key=lambda s: (len(s), s))
        return [(float(f["snapshots"][n].attrs["time"]), {k: f["snapshots"][n][k][()] for k in FIELDS}) for n in names]


ref = snaps(sys.argv[1])
ok = True
for other in sys.argv[2:]:
    got = snaps(other)
    if [t for t, _ in got] != [t for t, _ in ref]:
        print("FAIL %s: times %s, reference %s" % (other, [t for t, _ in got], [t for t, _ in ref]))
        ok = False
        continue
    worst, identical = 0.0, True
    for (t, a), (_, b) in zip(ref, got):
        if not np.array_equal(a["id"], b["id"]):
            print("FAIL %s t = %g: ids differ" % (other, t))
            ok = False
        for k in FIELDS:
            identical &= a[k].tobytes() == b[k].tobytes()
            scale = max(float(np.max(np.abs(a[k]))), 1e-300)
            rel = float(np.max(np.abs(a[k] - b[k]))) / scale
            worst = max(worst, rel)
            if rel > TOL:
                print("FAIL %s t = %g: %s differs by %.3g (relative to max |%s|)" % (other, t, k, rel, k))
                ok = False
    print("%s: %d snapshots, %d particles: %s (largest relative difference %.3g, tolerance %g)" %
          (other, len(got), len(got[-1][1]["id"]), "bitwise identical" if identical else "round-off", worst, TOL))
sys.exit(0 if ok else 1)
