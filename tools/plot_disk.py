#!/usr/bin/python3
"""Pictures of a galactic-disk run (cases/galactic_disk_2d.toml, SPEC §2.5).

    /usr/bin/python3 tools/plot_disk.py RUN.h5 OUTDIR [--prefix disk_] [--times 0 6.5 13 19.5]

Writes into OUTDIR (created if needed):
  PREFIXdensity.png     particles coloured by density at four times (nearest snapshots)
  PREFIXprofile.png     azimuthally averaged density against radius at those times, with the
                        initial profile and the continuum profile (28) rho0 / cosh(r/L)
  PREFIXneighbours.png  number of neighbours within 2h against radius, at the first and last time
  PREFIXhistory.png     relative change of L_z about the disk centre and the mean radius, per snapshot
and prints the figures (L_z drift, mass, max speed, worst profile deviation inside 0.7 R).
h is the set-up's: particles.h_factor * sqrt(m / rho(R)) (setup.hpp, make_disk); the case is
read from the file's `case` attribute. Needs h5py, matplotlib, numpy, scipy (Debian's python3).
"""
import argparse
import os
import tomllib

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402


def load(path):
    with h5py.File(path, "r") as f:
        case = tomllib.loads(f.attrs["case"] if isinstance(f.attrs["case"], str) else f.attrs["case"].decode())
        snaps = []
        for name in sorted(f["snapshots"]):
            g = f["snapshots"][name]
            snaps.append({
                "time": float(g.attrs["time"]),
                "pos": g["position"][...],
                "vel": g["velocity"][...],
                "rho": g["density"][...],
                "mass": g["mass"][...],
            })
    return case, snaps


def nearest(snaps, t):
    return min(snaps, key=lambda s: abs(s["time"] - t))


def radius(s, centre):
    return np.hypot(s["pos"][:, 0] - centre[0], s["pos"][:, 1] - centre[1])


def profile(s, centre, edges):
    r = radius(s, centre)
    idx = np.digitize(r, edges) - 1
    out = np.full(len(edges) - 1, np.nan)
    for b in range(len(edges) - 1):
        sel = idx == b
        if sel.any():
            out[b] = s["rho"][sel].mean()
    return out


def angular_momentum(s, centre):
    x = s["pos"][:, 0] - centre[0]
    y = s["pos"][:, 1] - centre[1]
    return np.sum(s["mass"] * (x * s["vel"][:, 1] - y * s["vel"][:, 0]))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run")
    ap.add_argument("outdir")
    ap.add_argument("--prefix", default="disk_")
    ap.add_argument("--times", type=float, nargs="*", help="times to show (default: 0 and each rotation period at r = L)")
    a = ap.parse_args()
    os.makedirs(a.outdir, exist_ok=True)

    case, snaps = load(a.run)
    disk = case["disk"]
    centre = disk.get("centre", [0.0, 0.0])
    L, R, rho0 = disk["scale"], disk["radius"], disk["rho0"]
    h_factor = case.get("particles", {}).get("h_factor", 1.3)
    s0 = snaps[0]
    m = s0["mass"][0]
    h = h_factor * np.sqrt(m / (rho0 / np.cosh(R / L)))
    r0 = radius(s0, centre)
    near_L = np.abs(r0 - L) < 0.1 * L
    v_L = np.mean(np.hypot(s0["vel"][near_L, 0], s0["vel"][near_L, 1]))
    period = 2 * np.pi * L / v_L if v_L > 0 else np.inf  # a disk set up without rotation: no period
    times = a.times if a.times else [k * period if np.isfinite(period) else k for k in range(4)]
    shown = [nearest(snaps, t) for t in times]

    # 1. particles coloured by density
    fig, axes = plt.subplots(1, len(shown), figsize=(4.2 * len(shown), 4.4), constrained_layout=True)
    axes = np.atleast_1d(axes)
    vmax = max(s["rho"].max() for s in shown)
    lim = 1.6 * R
    for ax, s in zip(axes, shown):
        sc = ax.scatter(s["pos"][:, 0], s["pos"][:, 1], c=s["rho"], s=1.0, cmap="viridis", vmin=0.0, vmax=vmax,
                        linewidths=0)
        ax.add_patch(plt.Circle(centre, R, fill=False, ls="--", lw=0.6, color="0.5"))
        ax.set_aspect("equal")
        ax.set_xlim(centre[0] - lim, centre[0] + lim)
        ax.set_ylim(centre[1] - lim, centre[1] + lim)
        turns = f" ({s['time'] / period:.1f} rotations at r = L)" if np.isfinite(period) else ""
        ax.set_title(f"t = {s['time']:.2f}{turns}", fontsize=9)
        ax.set_xlabel("x / L")
    axes[0].set_ylabel("y / L")
    fig.colorbar(sc, ax=axes, shrink=0.8, label="density")
    fig.savefig(os.path.join(a.outdir, a.prefix + "density.png"), dpi=110)
    plt.close(fig)

    # 2. azimuthally averaged density profile
    edges = np.linspace(0.0, 1.5 * R, 46)
    mid = 0.5 * (edges[1:] + edges[:-1])
    fig, ax = plt.subplots(figsize=(6.4, 4.4), constrained_layout=True)
    rr = np.linspace(0, R, 400)
    ax.plot(rr, rho0 / np.cosh(rr / L), "k:", lw=1, label=r"(28) $\rho_0/\cosh(r/L)$")
    p_init = profile(s0, centre, edges)
    ax.plot(mid, p_init, "k-", lw=2, label=f"t = 0 (SPH)")
    for s in shown[1:]:
        ax.plot(mid, profile(s, centre, edges), "-", lw=1, label=f"t = {s['time']:.1f}")
    ax.axvline(0.7 * R, color="0.6", lw=0.6, ls="--")
    ax.text(0.7 * R, 0.02 * rho0, " 0.7 R", color="0.4", fontsize=8)
    ax.set_xlabel("r / L")
    ax.set_ylabel("azimuthally averaged density")
    ax.legend(fontsize=8)
    fig.savefig(os.path.join(a.outdir, a.prefix + "profile.png"), dpi=110)
    plt.close(fig)

    # 3. neighbours within 2h against radius
    fig, ax = plt.subplots(figsize=(6.4, 4.4), constrained_layout=True)
    for s, style in ((s0, "k."), (shown[-1], "r.")):
        tree = cKDTree(s["pos"])
        counts = np.array([len(n) - 1 for n in tree.query_ball_point(s["pos"], 2 * h)])
        ax.plot(radius(s, centre), counts, style, ms=1.5, alpha=0.5, label=f"t = {s['time']:.1f}")
    ax.axhline(np.pi * (2 * h_factor) ** 2, color="0.5", ls="--", lw=0.8,
               label=rf"nominal $\pi(2h/\Delta x)^2$ = {np.pi * (2 * h_factor) ** 2:.0f}")
    ax.axvline(R, color="0.6", lw=0.6, ls=":")
    ax.set_xlabel("r / L")
    ax.set_ylabel("neighbours within 2h")
    ax.set_xlim(0, 1.5 * R)
    ax.legend(fontsize=8, markerscale=6)
    fig.savefig(os.path.join(a.outdir, a.prefix + "neighbours.png"), dpi=110)
    plt.close(fig)

    # 4. conservation / stability history
    t = np.array([s["time"] for s in snaps])
    lz = np.array([angular_momentum(s, centre) for s in snaps])
    rmean = np.array([radius(s, centre).mean() for s in snaps])
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6), constrained_layout=True)
    ax[0].plot(t / period, lz / lz[0] - 1, "o-", ms=3)
    ax[0].set_xlabel("rotations at r = L")
    ax[0].set_ylabel(r"$L_z(t)/L_z(0) - 1$")
    ax[1].plot(t / period, rmean / rmean[0], "o-", ms=3)
    ax[1].set_xlabel("rotations at r = L")
    ax[1].set_ylabel("mean radius / initial")
    fig.savefig(os.path.join(a.outdir, a.prefix + "history.png"), dpi=110)
    plt.close(fig)

    # figures
    inner = mid < 0.7 * R
    worst = max(np.nanmax(np.abs(profile(s, centre, edges)[inner] / p_init[inner] - 1)) for s in shown[1:])
    vmax0 = np.hypot(s0["vel"][:, 0], s0["vel"][:, 1]).max()
    vmax_all = max(np.hypot(s["vel"][:, 0], s["vel"][:, 1]).max() for s in snaps)
    print(f"{a.run}: {len(s0['mass'])} particles, h = {h:.4g}, period at r = L: {period:.4g}, "
          f"last snapshot t = {snaps[-1]['time']:.4g} ({snaps[-1]['time'] / period:.2f} rotations)")
    print(f"  L_z: max |relative change| over the snapshots {np.max(np.abs(lz / lz[0] - 1)):.3e}, "
          f"at the end {lz[-1] / lz[0] - 1:.3e}")
    print(f"  mass: {snaps[-1]['mass'].sum():.17g} (initial {s0['mass'].sum():.17g})")
    print(f"  max speed: {vmax_all:.4g} (initial {vmax0:.4g}, ratio {vmax_all / vmax0:.3f})")
    print(f"  mean radius: final / initial {rmean[-1] / rmean[0]:.4f}")
    print(f"  density inside 0.7 R (bins of {edges[1]:.3g}): worst |profile / initial - 1| at the shown times {worst:.3%}")


if __name__ == "__main__":
    main()
