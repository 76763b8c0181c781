#!/usr/bin/python3
"""Compares the snapshots of two sphark outputs particle by particle (matched by id).

    tools/compare_snapshots.py A.h5 B.h5 [--snapshot K] [--all] [--tolerance REL]

For each compared snapshot (default: the last; --all: every one) and each field it prints
"bitwise" when the two files hold the same bits for every particle, else the largest
difference relative to the field's largest magnitude. Exit status 0 when every field is
bitwise identical or within --tolerance (default 0: bitwise), 1 otherwise, 2 when the
files cannot be compared (different particle ids, snapshot counts or times).

Used to show that a refactor changed nothing (same final snapshot, bitwise where the
arithmetic is unchanged) and, later, that runs on any number of threads or ranks agree.
Needs Debian's /usr/bin/python3 with h5py and numpy.
"""
import argparse
import sys

import h5py
import numpy as np

FIELDS = ["position", "velocity", "density", "internal_energy", "pressure", "mass"]


def snapshot_names(f):
    return sorted(f["snapshots"], key=lambda s: (len(s), s))


def load(f, name):
    g = f["snapshots"][name]
    ids = g["id"][()]
    order = np.argsort(ids, kind="stable")
    data = {k: g[k][()][order] for k in FIELDS}
    return float(g.attrs["time"]), int(g.attrs["step"]), ids[order], data


def compare(a, b, tolerance):
    ta, sa, ida, da = a
    tb, sb, idb, db = b
    if ida.shape != idb.shape or not np.array_equal(ida, idb):
        print("  particle ids differ (%d vs %d particles)" % (ida.size, idb.size))
        return 2, []
    if ta != tb:
        print("  times differ: %r vs %r" % (ta, tb))
        return 2, []
    worst = 0
    rows = []
    for k in FIELDS:
        x, y = da[k], db[k]
        if x.tobytes() == y.tobytes():
            rows.append((k, "bitwise", 0.0))
            continue
        scale = max(np.max(np.abs(x)), np.max(np.abs(y)), np.finfo(float).tiny)
        rel = float(np.max(np.abs(x - y)) / scale)
        rows.append((k, "%.3e" % rel, rel))
        if rel > tolerance:
            worst = max(worst, 1)
    return worst, rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--snapshot", type=int, default=-1, help="snapshot index (default -1: the last)")
    ap.add_argument("--all", action="store_true", help="compare every snapshot")
    ap.add_argument("--tolerance", type=float, default=0.0, help="largest relative difference accepted (default 0)")
    o = ap.parse_args()
    with h5py.File(o.a, "r") as fa, h5py.File(o.b, "r") as fb:
        na, nb = snapshot_names(fa), snapshot_names(fb)
        if len(na) != len(nb):
            print("snapshot counts differ: %d vs %d" % (len(na), len(nb)))
            return 2
        picks = range(len(na)) if o.all else [o.snapshot % len(na)]
        status = 0
        for k in picks:
            a, b = load(fa, na[k]), load(fb, nb[k])
            print("snapshot %d (t = %.10g, steps %d / %d, %d particles)" % (k, a[0], a[1], b[1], a[2].size))
            s, rows = compare(a, b, o.tolerance)
            if a[1] != b[1]:
                print("  step counts differ")
                s = max(s, 1)
            for name, text, _ in rows:
                print("  %-16s %s" % (name, text))
            status = max(status, s)
        print("IDENTICAL" if status == 0 and o.tolerance == 0 else "WITHIN %g" % o.tolerance if status == 0 else "DIFFERENT")
        return status


if __name__ == "__main__":
    sys.exit(main())
