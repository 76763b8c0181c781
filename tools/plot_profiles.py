#!/usr/bin/python3
"""Density, pressure and velocity against x of a sphark shock-tube output, with the exact
Riemann solution overlaid.

    tools/plot_profiles.py OUTPUT.h5 [-o PNG] [--time T] [--xlim XMIN XMAX]

The exact solution is computed here, from the case text stored in the output (its two
regions, split at the face they share along x, and gamma): an exact Riemann solver for the
ideal-gas Euler equations (Toro, "Riemann Solvers and Numerical Methods for Fluid Dynamics",
ch. 4: Newton iteration on the pressure function, then sampling the self-similar solution).
The snapshot plotted is the one at time T (default: the last). 2D/3D outputs are plotted
against their x coordinate (every particle a dot). Needs /usr/bin/python3 with h5py,
numpy and matplotlib (Agg: no display).
"""
import argparse
import math
import sys
import tomllib

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


# --------------------------------------------------------------------------------------
# Exact Riemann solver (ideal gas)
class Riemann:
    def __init__(self, left, right, gamma):
        (self.rl, self.ul, self.pl), (self.rr, self.ur, self.pr) = left, right
        self.g = gamma
        self.cl = math.sqrt(gamma * self.pl / self.rl) if self.pl > 0 else 0.0
        self.cr = math.sqrt(gamma * self.pr / self.rr) if self.pr > 0 else 0.0
        g = gamma
        if 2 * (self.cl + self.cr) / (g - 1) <= self.ur - self.ul:
            raise ValueError("the initial states generate a vacuum: not handled here")
        self.p, self.u = self._star()

    def _f(self, p, r, pk, c):
        """Toro (4.6)-(4.7): the velocity change across a shock (p > pk) or rarefaction."""
        g = self.g
        if p > pk:
            a, b = 2 / ((g + 1) * r), (g - 1) / (g + 1) * pk
            q = math.sqrt(a / (p + b))
            return (p - pk) * q, q * (1 - 0.5 * (p - pk) / (p + b))
        e = (g - 1) / (2 * g)
        return 2 * c / (g - 1) * ((p / pk) ** e - 1), (p / pk) ** (-(g + 1) / (2 * g)) / (r * c)

    def _star(self):
        g = self.g
        # Two-rarefaction guess (Toro 4.46), then Newton on f_L + f_R + du = 0.
        e = (g - 1) / (2 * g)
        p = ((self.cl + self.cr - 0.5 * (g - 1) * (self.ur - self.ul)) /
             (self.cl / self.pl ** e + self.cr / self.pr ** e)) ** (1 / e)
        p = max(p, 1e-12)
        for _ in range(100):
            fl, dl = self._f(p, self.rl, self.pl, self.cl)
            fr, dr = self._f(p, self.rr, self.pr, self.cr)
            step = (fl + fr + self.ur - self.ul) / (dl + dr)
            p_new = max(p - step, 1e-14)
            if abs(p_new - p) <= 1e-14 * (p_new + p):
                p = p_new
                break
            p = p_new
        fl, _ = self._f(p, self.rl, self.pl, self.cl)
        fr, _ = self._f(p, self.rr, self.pr, self.cr)
        return p, 0.5 * (self.ul + self.ur) + 0.5 * (fr - fl)

    def sample(self, s):
        """(rho, u, p) at x/t = s (Toro 4.5)."""
        g, p, u = self.g, self.p, self.u
        if s <= u:  # left of the contact
            r, uk, pk, c, sign = self.rl, self.ul, self.pl, self.cl, 1
        else:
            r, uk, pk, c, sign = self.rr, self.ur, self.pr, self.cr, -1
        # Mirror the right side onto the left: x -> -x, u -> -u.
        s_, uk_, u_ = sign * s, sign * uk, sign * u
        if p > pk:  # shock
            speed = uk_ - c * math.sqrt((g + 1) / (2 * g) * p / pk + (g - 1) / (2 * g))
            if s_ <= speed:
                return r, uk, pk
            rs = r * (p / pk + (g - 1) / (g + 1)) / ((g - 1) / (g + 1) * p / pk + 1)
            return rs, u, p
        head = uk_ - c
        cs = c * (p / pk) ** ((g - 1) / (2 * g))
        tail = u_ - cs
        if s_ <= head:
            return r, uk, pk
        if s_ >= tail:
            return r * (p / pk) ** (1 / g), u, p
        cf = 2 / (g + 1) * (c + (g - 1) / 2 * (uk_ - s_))
        uf = 2 / (g + 1) * (c + (g - 1) / 2 * uk_ + s_)
        rf = r * (cf / c) ** (2 / (g - 1))
        return rf, sign * uf, pk * (cf / c) ** (2 * g / (g - 1))


# --------------------------------------------------------------------------------------
def shock_tube_of(case):
    """(left (rho, u, p), right (rho, u, p), x0) of a two-region case split along x."""
    regions = case.get("regions", [])
    if len(regions) != 2:
        raise ValueError("not a shock tube: %d regions (need 2)" % len(regions))
    a, b = sorted(regions, key=lambda r: r["min"][0])
    if a["max"][0] != b["min"][0]:
        raise ValueError("not a shock tube: the regions do not share a face along x")
    state = lambda r: (float(r["density"]), float(r.get("velocity", [0.0])[0]), float(r["pressure"]))
    return state(a), state(b), float(a["max"][0])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("output", help="sphark HDF5 output of a shock tube")
    ap.add_argument("-o", "--png", help="PNG to write (default: OUTPUT with .png)")
    ap.add_argument("--time", type=float, help="snapshot time (default: the last snapshot)")
    ap.add_argument("--xlim", type=float, nargs=2, help="x range shown (default: the domain)")
    a = ap.parse_args()

    with h5py.File(a.output, "r") as f:
        text = f.attrs["case"]  # bytes when fixed-length (sphark since issue 15), str before
        case = tomllib.loads(text if isinstance(text, str) else text.decode())
        gamma = float(f.attrs["gamma"])
        dim = int(f.attrs["dimension"])
        names = sorted(f["snapshots"], key=lambda s: (len(s), s))
        times = [float(f["snapshots"][n].attrs["time"]) for n in names]
        k = len(names) - 1 if a.time is None else int(np.argmin([abs(t - a.time) for t in times]))
        g = f["snapshots"][names[k]]
        t = times[k]
        x = g["position"][()].reshape(-1, dim)[:, 0]
        u = g["velocity"][()].reshape(-1, dim)[:, 0]
        rho, p = g["density"][()], g["pressure"][()]

    left, right, x0 = shock_tube_of(case)
    exact = Riemann(left, right, gamma)
    lo, hi = a.xlim if a.xlim else (case["domain"]["min"][0], case["domain"]["max"][0])
    xe = np.linspace(lo, hi, 4001)
    sol = np.array([exact.sample((xi - x0) / t) if t > 0 else (left if xi < x0 else right) for xi in xe])
    if t == 0:
        sol = sol[:, [0, 1, 2]]
    ex = {"rho": sol[:, 0], "u": sol[:, 1], "p": sol[:, 2]}

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
    for ax, (key, label, data) in zip(axes, [("rho", r"density $\rho$", rho), ("p", "pressure $p$", p),
                                             ("u", "velocity $u$", u)]):
        ax.plot(x, data, ".", ms=2.5, color="C0", label="sphark (%d particles)" % len(x))
        ax.plot(xe, ex[key], "-", lw=1.2, color="C3", label="exact")
        ax.set_xlim(lo, hi)
        ax.set_xlabel("x")
        ax.set_title(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=9)
    fig.suptitle("%s: t = %g, gamma = %.4g; exact p* = %.5g, u* = %.5g" %
                 (a.output.split("/")[-1], t, gamma, exact.p, exact.u))
    png = a.png or (a.output[:-3] if a.output.endswith(".h5") else a.output) + ".png"
    fig.savefig(png, dpi=110)
    print("%s: snapshot %d (t = %g), %d particles; exact p* = %.6g, u* = %.6g -> %s" %
          (a.output, k, t, len(x), exact.p, exact.u, png))


if __name__ == "__main__":
    try:
        main()
    except (ValueError, KeyError, OSError) as e:
        print("plot_profiles.py: %s" % e, file=sys.stderr)
        sys.exit(2)
