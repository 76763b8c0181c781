#!/usr/bin/python3
"""The Sedov–Taylor similarity constant xi0 of a point blast, computed from the similarity ODEs.

    tools/sedov_similarity.py [--gamma G] [--dimension NU] [--check]

A strong blast of energy E in a cold gas of density rho0 has its shock at
    R(t) = xi0 (E t^2 / rho0)^(1/(nu+2)),      nu = 1 planar, 2 cylindrical, 3 spherical,
and E = alpha rho0 R^(nu+2) / t^2 with alpha = xi0^-(nu+2). Prints xi0 and alpha.

How: with lambda = r/R and the shock speed D = dR/dt = delta R/t, delta = 2/(nu+2), write
    u = D phi(lambda),  rho = rho0 psi(lambda),  p = rho0 D^2 pi(lambda).
The Euler equations (continuity, momentum, entropy p/rho^gamma constant along paths) become
three ODEs that are linear in (phi', psi', pi'):
    (phi - lambda) psi' + psi phi'                     = -(nu-1) psi phi / lambda
    (phi - lambda) phi' + pi'/psi                      = -c1 phi
    (phi - lambda) (pi'/pi - gamma psi'/psi)           = -2 c1
with c1 = R R''/R'^2 = (delta - 1)/delta. They are solved for the derivatives at each lambda and
integrated inward (classical RK4 in log lambda) from the strong-shock jump at lambda = 1,
    phi = 2/(gamma+1),  psi = (gamma+1)/(gamma-1),  pi = 2/(gamma+1),
and the energy inside the shock gives alpha:
    E = sigma_nu rho0 D^2 R^nu I,  I = int_0^1 (psi phi^2/2 + pi/(gamma-1)) lambda^(nu-1) dlambda,
    alpha = sigma_nu delta^2 I,  sigma = 1 (planar: E per unit area on one side, x > 0, the
    convention of Kamm & Timmes; a slab blast spending E on both sides has 2 alpha), 2 pi, 4 pi.
Near the centre psi vanishes like a power of lambda and the integrand with it; the integration
stops at lambda = 1e-6 (the rest is far below the printed digits).

--check compares with Kamm & Timmes (2007, LA-UR-07-2849) for gamma = 1.4, alpha = 0.538,
0.984, 0.851 (planar, cylindrical, spherical), and gamma = 5/3 spherical, alpha = 0.4936
(xi0 = 1.152), and exits 1 if any differs by more than 0.2% (they give three digits).
"""
import argparse
import math
import sys


def xi0_and_alpha(gamma, nu, steps=20000, lam_end=1e-6, profile=None):
    """xi0 and alpha for ratio of specific heats gamma in nu dimensions (see the module doc).
    With a list `profile`, appends (lambda, phi, psi, pi) at every step (lambda from 1 down)."""
    delta = 2.0 / (nu + 2)
    c1 = (delta - 1.0) / delta
    sigma = {1: 1.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}[nu]

    def rhs(lam, y):
        phi, psi, pi = y
        w = phi - lam
        # From the entropy equation: pi'/pi = gamma psi'/psi - 2 c1 / w. Put it into the momentum
        # equation and eliminate phi' with the continuity equation; one unknown (psi') is left.
        a = -(nu - 1) * psi * phi / lam  # continuity: w psi' + psi phi' = a
        # momentum: w phi' + pi/psi (gamma psi'/psi - 2 c1/w) = -c1 phi
        # phi' = (a - w psi') / psi  ->  w (a - w psi')/psi + gamma pi psi'/psi^2 - 2 c1 pi/(psi w) = -c1 phi
        coef = -w * w / psi + gamma * pi / (psi * psi)
        dpsi = (-c1 * phi - w * a / psi + 2.0 * c1 * pi / (psi * w)) / coef
        dphi = (a - w * dpsi) / psi
        dpi = pi * (gamma * dpsi / psi - 2.0 * c1 / w)
        return (dphi, dpsi, dpi)

    def integrand(lam, y):
        phi, psi, pi = y
        return (0.5 * psi * phi * phi + pi / (gamma - 1.0)) * lam ** (nu - 1)

    # Steps uniform in log(lambda) from 1 down to lam_end: the profiles change fast near the
    # shock (psi drops from its jump value) and slowly, as powers of lambda, near the centre.
    y = (2.0 / (gamma + 1.0), (gamma + 1.0) / (gamma - 1.0), 2.0 / (gamma + 1.0))
    s, ds = 0.0, math.log(lam_end) / steps  # s = log(lambda), ds < 0
    total = 0.0
    f_prev = integrand(1.0, y) * 1.0  # d(lambda) = lambda ds: integrate f(lambda) lambda in s
    if profile is not None:
        profile.append((1.0,) + y)

    def deriv(s, y):
        lam = math.exp(s)
        d = rhs(lam, y)
        return tuple(lam * v for v in d)

    for _ in range(steps):
        k1 = deriv(s, y)
        k2 = deriv(s + 0.5 * ds, tuple(v + 0.5 * ds * k for v, k in zip(y, k1)))
        k3 = deriv(s + 0.5 * ds, tuple(v + 0.5 * ds * k for v, k in zip(y, k2)))
        k4 = deriv(s + ds, tuple(v + ds * k for v, k in zip(y, k3)))
        y = tuple(v + ds / 6.0 * (a + 2 * b + 2 * c + d) for v, a, b, c, d in zip(y, k1, k2, k3, k4))
        s += ds
        lam = math.exp(s)
        f = integrand(lam, y) * lam
        total += 0.5 * (f_prev + f) * (-ds)  # trapezoid in s
        f_prev = f
        if profile is not None:
            profile.append((lam,) + y)
    alpha = sigma * delta * delta * total
    return alpha ** (-1.0 / (nu + 2)), alpha


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--gamma", type=float, default=1.4)
    ap.add_argument("--dimension", type=int, choices=(1, 2, 3), default=3)
    ap.add_argument("--check", action="store_true", help="compare with Kamm & Timmes' alpha values")
    a = ap.parse_args()
    if a.check:
        bad = 0
        for gamma, nu, ref in ((1.4, 1, 0.538), (1.4, 2, 0.984), (1.4, 3, 0.851), (5.0 / 3.0, 3, 0.4936)):
            xi0, alpha = xi0_and_alpha(gamma, nu)
            err = alpha / ref - 1.0
            ok = abs(err) <= 2e-3
            bad += not ok
            print(f"gamma = {gamma:.4f}, nu = {nu}: alpha = {alpha:.5f} (Kamm & Timmes {ref}: {100 * err:+.2f}%), "
                  f"xi0 = {xi0:.5f}  {'ok' if ok else 'DIFFERS'}")
        return 1 if bad else 0
    xi0, alpha = xi0_and_alpha(a.gamma, a.dimension)
    print(f"gamma = {a.gamma}, nu = {a.dimension}: xi0 = {xi0:.5f}, alpha = {alpha:.5f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
