#!/usr/bin/python3
"""The Gresho vortex's azimuthal velocity in a sphark output (cases/gresho_2d.toml).

    tools/gresho_profile.py OUTPUT.h5 [--bin 0.02] [--csv FILE]

For every snapshot: L1(v_phi) = the mean over the particles with r < 0.5 of
|v_phi,i - v_phi(r_i)| against the initial (= exact, steady) profile, the peak of the
azimuthally averaged v_phi (bins of width --bin in r; 0.953 at t = 0 with 0.02: the bin
[0.18, 0.2) averages 5r) and where it is, and the largest v_phi of a particle; the exact peak
is 1 at r = 0.2. The vortex is centred at the origin of the box [-0.5, 0.5]^2.
Needs /usr/bin/python3 with h5py and numpy.
"""
import argparse

import h5py
import numpy as np


def exact_vphi(r):
    return np.where(r < 0.2, 5 * r, np.where(r < 0.4, 2 - 5 * r, 0.0))


def profile(position, velocity, bin_width):
    x, y = position[:, 0], position[:, 1]
    r = np.hypot(x, y)
    with np.errstate(invalid="ignore", divide="ignore"):
        vphi = np.where(r > 0, (x * velocity[:, 1] - y * velocity[:, 0]) / r, 0.0)
    inside = r < 0.5
    l1 = float(np.mean(np.abs(vphi[inside] - exact_vphi(r[inside]))))
    edges = np.arange(0.0, 0.5 + bin_width / 2, bin_width)
    which = np.digitize(r[inside], edges) - 1
    sums = np.bincount(which, weights=vphi[inside], minlength=len(edges))
    counts = np.bincount(which, minlength=len(edges))
    mean = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
    k = int(np.nanargmax(mean))
    return (l1, float(mean[k]), float(0.5 * (edges[k] + edges[min(k + 1, len(edges) - 1)])), float(vphi[inside].max()),
            int(inside.sum()))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("output")
    ap.add_argument("--bin", type=float, default=0.02, help="bin width in r of the averaged profile (0.02)")
    ap.add_argument("--csv", help="also write the rows to this CSV file")
    a = ap.parse_args()
    rows = []
    with h5py.File(a.output, "r") as f:
        for name in sorted(f["snapshots"], key=lambda s: (len(s), s)):
            g = f["snapshots"][name]
            rows.append((float(g.attrs["time"]),) + profile(g["position"][()], g["velocity"][()], a.bin))
    print(f"{'t':>6} {'L1(v_phi, r<0.5)':>17} {'peak v_phi':>11} {'at r':>6} {'max v_phi':>10} {'particles':>9}")
    for t, l1, peak, r_peak, vmax, n in rows:
        print(f"{t:6.3f} {l1:17.4e} {peak:11.4f} {r_peak:6.3f} {vmax:10.4f} {n:9d}")
    if a.csv:
        with open(a.csv, "w") as out:
            out.write("time,l1_vphi,peak_vphi,r_peak,max_vphi,particles\n")
            for row in rows:
                out.write(",".join(str(v) for v in row) + "\n")


if __name__ == "__main__":
    main()
