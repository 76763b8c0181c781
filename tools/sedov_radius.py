#!/usr/bin/python3
"""Shock radius of a sphark Sedov–Taylor output (a case with [blast]) against the similarity
solution, in 2D or 3D.

    tools/sedov_radius.py OUTPUT.h5 [--time T] [--tolerance F] [--plot PNG]

The radius is measured as `sphark bench stability` part (c) does for cases/sedov_2d.toml
(bench/stability.cpp), so 2D and 3D figures mean the same thing:
  * rho_bar(r): the mean density of the particles in shells (2D: rings) about blast.centre,
    one lattice spacing wide (the spacing (m/rho0)^(1/D) of the uniform start), out to half
    the smallest box side;
  * the peak: the shell with the largest rho_bar;
  * R: outside the peak, the radius where rho_bar falls to (rho_bar_peak + rho0)/2 — the
    middle of the smeared jump — linearly interpolated between shell centres.
The radius of the peak shell is printed too. The measurement resolves about one shell: a
sharp jump is found within one spacing (tests/cli/cli_cases_tests.py sedov_3d plants one). The similarity solution is
R = xi0 (E t^2 / rho0)^(1/(D+2)), xi0 from tools/sedov_similarity.py (the similarity ODEs)
for the case's gamma; E = blast.energy, rho0 = the density of the first region.

Prints one line per snapshot shown (default: the last; --time T: the one nearest T). With
--tolerance F it exits 1 unless |R/R_exact - 1| <= F for that snapshot. --plot writes the
particles' density against r (every particle a dot), rho_bar and the similarity profile.
Needs /usr/bin/python3 with h5py and numpy (matplotlib for --plot).
"""
import argparse
import math
import os
import sys
import tomllib

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from sedov_similarity import xi0_and_alpha  # noqa: E402


def load(path, time):
    """The case (parsed TOML) and the snapshot nearest `time` (the last if None)."""
    with h5py.File(path, "r") as f:
        text = f.attrs["case"]
        case = tomllib.loads(text if isinstance(text, str) else text.decode())
        names = sorted(f["snapshots"])
        times = [float(f["snapshots"][n].attrs["time"]) for n in names]
        k = len(names) - 1 if time is None else min(range(len(names)), key=lambda i: abs(times[i] - time))
        g = f["snapshots"][names[k]]
        snap = {"time": times[k], "pos": g["position"][...], "rho": g["density"][...], "mass": g["mass"][...]}
    return case, snap


def measure(case, snap):
    """Dictionary of the measured and exact radius (see the module doc)."""
    D = int(case["dimension"])
    if D not in (2, 3):
        raise ValueError(f"dimension = {D}: the shock radius is measured in 2D or 3D")
    if "blast" not in case:
        raise ValueError("the case has no [blast] table: not a Sedov–Taylor output")
    blast = case["blast"]
    lo, hi = case["domain"]["min"], case["domain"]["max"]
    centre = blast.get("centre", [0.5 * (a + b) for a, b in zip(lo, hi)])[:D]
    rho0 = float(case["regions"][0]["density"])
    E = float(blast["energy"])
    gamma = float(case.get("gamma", 5.0 / 3.0))
    t = snap["time"]

    spacing = (float(np.mean(snap["mass"])) / rho0) ** (1.0 / D)
    bins = int(0.5 * min(b - a for a, b in zip(lo, hi)) / spacing)
    r = np.sqrt(np.sum((snap["pos"][:, :D] - np.asarray(centre)) ** 2, axis=1))
    b = (r / spacing).astype(np.int64)
    inside = b < bins
    count = np.bincount(b[inside], minlength=bins)
    total = np.bincount(b[inside], weights=snap["rho"][inside], minlength=bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        rho_bar = np.where(count > 0, total / np.maximum(count, 1), np.nan)
    peak = int(np.nanargmax(rho_bar))
    half = 0.5 * (rho_bar[peak] + rho0)
    radius = math.nan
    for k in range(peak, bins - 1):
        if rho_bar[k] >= half and rho_bar[k + 1] < half:
            f = (rho_bar[k] - half) / (rho_bar[k] - rho_bar[k + 1])
            radius = (k + 0.5 + f) * spacing
            break
    xi0, _ = xi0_and_alpha(gamma, D)
    exact = xi0 * (E * t * t / rho0) ** (1.0 / (D + 2))
    return {
        "D": D, "t": t, "n": len(r), "spacing": spacing, "gamma": gamma, "xi0": xi0, "E": E, "rho0": rho0,
        "radius": radius, "exact": exact, "error": radius / exact - 1.0,
        "peak_radius": (peak + 0.5) * spacing, "peak_rho": float(rho_bar[peak]),
        "r": r, "rho_bar": rho_bar, "shell_r": (np.arange(bins) + 0.5) * spacing,
    }


def plot(m, snap, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    prof = []
    xi0_and_alpha(m["gamma"], m["D"], profile=prof)
    lam = np.array([p[0] for p in prof])[::-1]  # from the centre out to the shock
    psi = np.array([p[2] for p in prof])[::-1]
    fig, ax = plt.subplots(figsize=(7, 4.2))
    ax.plot(m["r"], snap["rho"], ",", color="0.6", label="particles")
    ax.plot(m["shell_r"], m["rho_bar"], "b-", lw=1.4, label=r"shell mean $\bar\rho(r)$")
    rs = np.concatenate([lam * m["exact"], [m["exact"], m["shell_r"][-1]]])
    rhos = np.concatenate([psi * m["rho0"], [m["rho0"], m["rho0"]]])
    ax.plot(rs, rhos, "k--", lw=1.2, label=f"similarity solution, $\\xi_0$ = {m['xi0']:.4f}")
    ax.axvline(m["radius"], color="r", lw=0.8, label=f"measured R = {m['radius']:.4f} ({100 * m['error']:+.1f}%)")
    ax.set_xlim(0, m["shell_r"][-1])
    ax.set_xlabel("r")
    ax.set_ylabel(r"$\rho$")
    ax.set_title(f"Sedov–Taylor {m['D']}D, {m['n']} particles, t = {m['t']:g}")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("output")
    ap.add_argument("--time", type=float, help="the snapshot nearest this time (default: the last)")
    ap.add_argument("--tolerance", type=float, help="exit 1 unless |R/R_exact - 1| <= this")
    ap.add_argument("--plot", help="write the density profile figure here (PNG)")
    a = ap.parse_args()
    try:
        case, snap = load(a.output, a.time)
        m = measure(case, snap)
    except (OSError, KeyError, ValueError) as e:
        print(f"sedov_radius.py: {a.output}: {e}", file=sys.stderr)
        return 2
    print(f"{a.output}: t = {m['t']:g}, {m['n']} particles, spacing {m['spacing']:.5g}: shock radius "
          f"{m['radius']:.5f} vs similarity {m['exact']:.5f} (xi0 = {m['xi0']:.5f}, gamma = {m['gamma']:g}, "
          f"D = {m['D']}): {100 * m['error']:+.2f}%; density peak {m['peak_rho']:.4g} at r = {m['peak_radius']:.4f}")
    if a.plot:
        plot(m, snap, a.plot)
    if a.tolerance is not None and not abs(m["error"]) <= a.tolerance:
        print(f"sedov_radius.py: shock radius off by {100 * m['error']:+.2f}%, more than the tolerance "
              f"{100 * a.tolerance:g}%", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
