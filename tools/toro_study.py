#!/usr/bin/python3
"""Toro's five 1D Riemann tests (cases/toro_1.toml ... toro_5.toml) at several resolutions, with
what issue 14 asks a scheme to show: the run finishes (or how it failed), L1(rho) over a window
the free ends cannot reach, its rate of convergence, no particle overtaking another, Toro 3's left
star pressure and the contact's pressure blip.

    tools/toro_study.py [--tests 1 2 3 4 5] [--counts 400 1600 6400] [--set KEY=VALUE]...
                        [--sphark PATH] [--threads T] [--csv FILE] [--keep DIR]
    tools/toro_study.py --paper-tube [--counts 1000 10000] ...     the paper's tube (shock_tube_1d)
    tools/toro_study.py --analyse OUT.h5 ...                        measure existing outputs

N (--counts) is the resolution: N particles on Toro's [0, 1] at the mean density of the two
states. The cases extend that domain where a free end would otherwise disturb the waves by the
end time (see their comments), so a run gets particles.count = round(N x domain length)
(column "count"). --set is passed to every `sphark run` (e.g. --set sph.scheme=modern).

Measured per run (the case as the output stores it, overrides applied; h = h_factor x the
largest initial spacing: the paper scheme's constant h, the nominal one of an adaptive h):
- window: the clean region [a + 0.1, b - 0.1] cut to the waves +- 0.05, where a (b) is where the
  disturbance of the left (right) free end is at the end time: the C+ (C-) characteristic from the
  end, integrated through the exact solution (speed u + c, resp. u - c: that of the outer state,
  then of the waves it enters); the window must contain every wave, else the row says so;
- L1(rho): `sphark compare OUT --window a b` (the mean over the particles in the window); this
  tool's exact solution gives the same L1 over the same particles (checked on each run: column
  "exact", CSV "exact_ok");
- overtaking: the ids ordered by x at t = 0 and at the end must be the same sequence; the count of
  neighbours (in the initial order) whose order in x has reversed;
- left star pressure: the median p of the particles in [left wave's tail + 3h, contact - 3h]
  against the exact p*;
- contact blip: max |p/p* - 1| over the particles within 3h of the exact contact (their number
  is given).
The exact solution is tools/plot_profiles.py's Riemann solver (Toro, ch. 4), checked on every run
against `sphark compare` (include/sphark/analysis/riemann.hpp).
"""
import argparse
import csv
import math
import os
import re
import subprocess
import sys
import tempfile
import tomllib

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from plot_profiles import Riemann, shock_tube_of  # noqa: E402  the exact solver the plots use

END_MARGIN = 0.1   # kept between a free end's disturbance and the window
WAVE_PAD = 0.05    # undisturbed gas kept in the window beyond the outermost waves
H_WIDTH = 3.0      # "within a few h": the contact's neighbourhood, the star region's inset


def waves(sol):
    """The two waves of the exact solution `sol` (plot_profiles.Riemann) as (kind, head speed,
    tail speed); a shock's head and tail are its speed."""
    g, out = sol.g, []
    for uk, pk, c, side in ((sol.ul, sol.pl, sol.cl, -1.0), (sol.ur, sol.pr, sol.cr, +1.0)):
        if sol.p > pk:
            s = uk + side * c * math.sqrt((g + 1.0) / (2.0 * g) * sol.p / pk + (g - 1.0) / (2.0 * g))
            out.append(("shock", s, s))
        else:
            out.append(("rarefaction", uk + side * c, sol.u + side * c * (sol.p / pk) ** ((g - 1.0) / (2.0 * g))))
    return out


def profile(sol, x, x0, t):
    """Exact rho at the positions x and time t > 0."""
    return np.array([sol.sample((xx - x0) / t)[0] for xx in x], dtype=float)


def end_disturbance(sol, x_end, x0, t_end, sign, steps=4000):
    """Where the disturbance a free end starts at t = 0 is at t_end: the characteristic
    dx/dt = u + sign c (sign +1 from the left end, -1 from the right) through the exact solution
    (classical RK4). Returns (x, None), or (None, t) if it meets a shock at time t: a shock it
    overtakes changes, and the exact solution no longer holds beyond it."""
    def speed(x, t):
        xi = (x - x0) / t if t > 0.0 else math.copysign(math.inf, x - x0)
        rho, u, p = sol.sample(xi)
        return u + sign * math.sqrt(sol.g * p / rho)

    x, t, dt = x_end, 0.0, t_end / steps
    shocks = [w[1] for w in waves(sol) if w[0] == "shock"]
    for _ in range(steps):
        k1 = speed(x, t)
        k2 = speed(x + 0.5 * dt * k1, t + 0.5 * dt)
        k3 = speed(x + 0.5 * dt * k2, t + 0.5 * dt)
        k4 = speed(x + dt * k3, t + dt)
        new = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        for s in shocks:
            if (x - (x0 + s * t)) * (new - (x0 + s * (t + dt))) <= 0.0:
                return None, t
        x, t = new, t + dt
    return x, None


def clean_window(case, sol, x0, t_end):
    """(a, b, note): the L1 window at t_end (module docstring) and what limits it."""
    xmin, xmax = float(case["domain"]["min"][0]), float(case["domain"]["max"][0])
    a, ta = end_disturbance(sol, xmin, x0, t_end, +1.0)
    b, tb = end_disturbance(sol, xmax, x0, t_end, -1.0)
    if a is None or b is None:
        side = "left" if a is None else "right"
        return None, None, "the %s end's disturbance reaches a shock at t = %.4g < %g" % (side, ta if a is None else tb, t_end)
    (_, left_head, _), (_, right_head, _) = waves(sol)
    lo, hi = x0 + left_head * t_end, x0 + right_head * t_end  # the outermost waves
    wa, wb = max(a + END_MARGIN, lo - WAVE_PAD), min(b - END_MARGIN, hi + WAVE_PAD)
    if not (wa < lo and hi < wb):
        return wa, wb, "the window [%.4f, %.4f] does not hold every wave [%.4f, %.4f]" % (wa, wb, lo, hi)
    return wa, wb, ""


def read(path):
    """case (dict), gamma, the first and the last snapshot of an output."""
    with h5py.File(path, "r") as f:
        text = f.attrs["case"]  # bytes when fixed-length (sphark since issue 15), str before
        case = tomllib.loads(text if isinstance(text, str) else text.decode())
        gamma = float(f.attrs["gamma"])
        names = sorted(f["snapshots"], key=lambda s: (len(s), s))

        def snap(name):
            g = f["snapshots"][name]
            return {"time": float(g.attrs["time"]), "step": int(g.attrs["step"]), "x": g["position"][:, 0],
                    "u": g["velocity"][:, 0], "rho": g["density"][()], "p": g["pressure"][()], "id": g["id"][()]}

        return case, gamma, snap(names[0]), snap(names[-1])


def overtaken(first, last):
    """Neighbours (in the order of x at the first snapshot) whose order in x has reversed by the
    last: 0 if the ids are in the same order by x at both times."""
    ids0 = first["id"][np.argsort(first["x"], kind="stable")]
    x_by_id = dict(zip(last["id"].tolist(), last["x"].tolist()))
    xs = np.array([x_by_id[i] for i in ids0.tolist() if i in x_by_id])
    return int(np.count_nonzero(np.diff(xs) < 0.0))


def sphark_l1(sphark, path, window):
    """L1(rho) of the last snapshot by `sphark compare` (over `window`, or its default one)."""
    args = [sphark, "compare", path] + (["--window", repr(window[0]), repr(window[1])] if window else [])
    p = subprocess.run(args, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError("%s: exit %d: %s" % (" ".join(args), p.returncode, p.stderr.strip()))
    rows = [line.split() for line in p.stdout.splitlines() if line.strip() and not line.startswith("#")]
    head = [line for line in p.stdout.splitlines() if line.startswith("#")][0]
    m = re.search(r"with (\S+) <= x <= (\S+)", head)
    return float(rows[-1][3]), int(rows[-1][2]), (float(m.group(1)), float(m.group(2)))


def analyse(sphark, path, paper_window=False):
    """The measurements of one output (module docstring), as a dict."""
    case, gamma, first, last = read(path)
    left, right, x0 = shock_tube_of(case)
    sol = Riemann(left, right, gamma)
    t = last["time"]
    r = {"file": os.path.basename(path), "time": t, "step": last["step"], "count": len(first["x"]),
         "p_star": sol.p}
    h = float(case.get("particles", {}).get("h_factor", 1.3)) * float(np.max(np.diff(np.sort(first["x"]))))
    r["h"] = h
    r["overtaken"] = overtaken(first, last)
    if paper_window:
        wa, wb, note = None, None, ""
    else:
        wa, wb, note = clean_window(case, sol, x0, t)
    r["window_note"] = note
    if note and wa is None:
        r.update(l1_rho=math.nan, window="", exact_ok="")
    else:
        l1, n, shown = sphark_l1(sphark, path, (wa, wb) if wa is not None else None)
        if wa is None:
            wa, wb = shown  # compare's default window, as it prints it (6 digits)
        r["l1_rho"], r["window"], r["window_count"] = l1, "[%.4f, %.4f]" % (wa, wb), n
        inside = (last["x"] >= wa) & (last["x"] <= wb)
        rho_e = profile(sol, last["x"][inside], x0, t)
        mine = float(np.mean(np.abs(last["rho"][inside] - rho_e))) if inside.any() else math.nan
        # sphark compare and this solver must agree (both are exact; compare prints 6 digits): a
        # disagreement means one of them, or this reading of the case, is wrong; the row says so.
        agree = int(np.count_nonzero(inside)) == n and math.isclose(mine, l1, rel_tol=1e-5, abs_tol=1e-12)
        r["exact_ok"] = "yes" if agree else "NO (%.6g over %d)" % (mine, int(np.count_nonzero(inside)))
    x, p = last["x"], last["p"]
    x_contact = x0 + sol.u * t
    near = np.abs(x - x_contact) <= H_WIDTH * h
    r["blip_count"] = int(np.count_nonzero(near))
    r["blip"] = float(np.max(np.abs(p[near] / sol.p - 1.0))) if near.any() else math.nan
    tail = x0 + waves(sol)[0][2] * t
    star = (x >= tail + H_WIDTH * h) & (x <= x_contact - H_WIDTH * h)
    r["star_count"] = int(np.count_nonzero(star))
    r["star_p_err"] = float(np.median(p[star]) / sol.p - 1.0) if star.any() else math.nan
    return r


FAILED = re.compile(r"integration stopped at t = (\S+), step (\d+): (.*)")


def run_one(sphark, case_path, n, extra, threads, out, per_length=True):
    """`sphark run` of the case at resolution n (per unit length, or the count itself) into out;
    returns (count, status dict)."""
    with open(case_path, "rb") as f:
        case = tomllib.load(f)
    length = float(case["domain"]["max"][0]) - float(case["domain"]["min"][0])
    count = max(1, round(n * length)) if per_length else n
    args = [sphark, "run", case_path, "-q", "-f", "-o", out, "--threads", str(threads),
            "--set", "particles.count=%d" % count, "--set", "output.initial_snapshot=true"]
    for s in extra:
        args += ["--set", s]
    p = subprocess.run(args, capture_output=True, text=True)
    status = {"exit": p.returncode, "finished": p.returncode == 0, "message": ""}
    if p.returncode != 0:
        lines = [line for line in p.stderr.splitlines() if line.strip()]
        status["message"] = lines[-1] if lines else "(no message)"
        m = FAILED.search(p.stderr)
        if m:
            status["fail_time"], status["fail_step"], status["reason"] = float(m.group(1)), int(m.group(2)), m.group(3)
    return count, status


def fmt(v, spec):
    return "" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


COLUMNS = ["test", "N", "count", "finished", "exit", "fail_step", "reason", "message", "l1_rho", "rate", "window",
           "exact_ok", "overtaken", "p_star", "star_p_err", "star_count", "blip", "blip_count", "time", "step", "h",
           "window_note", "settings"]


def print_table(rows, header=True):
    if header:
        print("%-6s %6s %6s %-8s %-10s %9s %6s %-18s %5s %9s %8s %-12s" % (
        "test", "N", "count", "finished", "L1(rho)", "rate", "ovtk", "window", "exact", "p*L err", "blip",
        "(n near)"))
    for r in rows:
        if not r["finished"]:
            # A run that started names its step; a case sphark refuses before the run (exit 2: the
            # paper scheme's raw Toro 1, 3 and 4, docs/cases.md "Checked before the run") has only
            # its message.
            where = "exit %d at step %d: %s" % (r["exit"], r["fail_step"], r["reason"]) if "fail_step" in r else \
                    "refused up front (exit 2): %s" % r["message"] if r["exit"] == 2 else \
                    "exit %d: %s" % (r["exit"], r["message"])
            print("%-6s %6s %6s %-8s %s" % (r["test"], r["N"], r["count"], "no", where))
            continue
        print("%-6s %6s %6s %-8s %-10s %9s %6d %-18s %5s %9s %8s %-12s%s" % (
            r["test"], r["N"], r["count"], "yes", fmt(r["l1_rho"], ".4g"), fmt(r.get("rate"), ".2f"),
            r["overtaken"], r["window"], r["exact_ok"], fmt(r["star_p_err"], "+.4f"), fmt(r["blip"], ".4f"),
            "(%d)" % r["blip_count"], ("  " + r["window_note"]) if r["window_note"] else ""))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tests", type=int, nargs="+", default=[1, 2, 3, 4, 5], choices=[1, 2, 3, 4, 5])
    ap.add_argument("--counts", type=int, nargs="+", help="resolutions N (default 400 1600 6400; --paper-tube 1000 10000)")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="passed to every sphark run (e.g. sph.scheme=modern)")
    ap.add_argument("--sphark", default=os.path.join(SOURCE, "build", "sphark"), help="the sphark command")
    ap.add_argument("--cases", default=os.path.join(SOURCE, "cases"), help="the directory with toro_K.toml")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--csv", metavar="FILE", help="also write the rows to FILE")
    ap.add_argument("--keep", metavar="DIR", help="write the outputs into DIR (default: a temporary directory, removed)")
    ap.add_argument("--paper-tube", action="store_true",
                    help="the paper's tube (cases/shock_tube_1d.toml): L1(rho) over `sphark compare`'s default window")
    ap.add_argument("--analyse", nargs="+", metavar="OUT.h5", help="measure these outputs; run nothing")
    a = ap.parse_args()
    if a.analyse:
        rows = []
        for path in a.analyse:
            try:
                r = analyse(a.sphark, path)
            except (OSError, KeyError, ValueError, RuntimeError) as e:  # not a readable shock-tube output
                sys.exit("toro_study.py: --analyse %s: %s" % (path, e))
            r.update(test=os.path.basename(path), N="", finished=True, exit=0, settings="")
            rows.append(r)
        print_table(rows)
        write_csv(a.csv, rows)
        return 0
    if not (os.path.isfile(a.sphark) and os.access(a.sphark, os.X_OK)):
        sys.exit("toro_study.py: --sphark %s: not an executable file" % a.sphark)
    counts = a.counts or ([1000, 10000] if a.paper_tube else [400, 1600, 6400])
    if any(n < 1 for n in counts):
        sys.exit("toro_study.py: --counts: every N must be >= 1")
    cases = [("tube", os.path.join(a.cases, "shock_tube_1d.toml"))] if a.paper_tube else \
            [(str(k), os.path.join(a.cases, "toro_%d.toml" % k)) for k in a.tests]
    for _, path in cases:
        if not os.path.isfile(path):
            sys.exit("toro_study.py: %s: no such case file" % path)
    tmp = tempfile.TemporaryDirectory(prefix="toro_study_") if not a.keep else None
    out_dir = a.keep or tmp.name
    os.makedirs(out_dir, exist_ok=True)
    rows = []
    for name, path in cases:
        previous = None
        for n in counts:
            out = os.path.join(out_dir, "%s_%d.h5" % (os.path.splitext(os.path.basename(path))[0], n))
            count, status = run_one(a.sphark, path, n, a.sets, a.threads, out, per_length=not a.paper_tube)
            r = {"test": name, "N": n, "count": count, "settings": " ".join(a.sets)}
            r.update(status)
            if status["finished"]:
                r.update(analyse(a.sphark, out, paper_window=a.paper_tube))
                r["count"] = count
                if previous and math.isfinite(previous[1]) and math.isfinite(r["l1_rho"]) and r["l1_rho"] > 0:
                    r["rate"] = math.log(previous[1] / r["l1_rho"]) / math.log(n / previous[0])
                previous = (n, r["l1_rho"])
            else:
                previous = None
            rows.append(r)
            print_table([r], header=len(rows) == 1)  # as it comes; the whole table at the end
            sys.stdout.flush()
    print()
    print_table(rows)
    print("N: particles on Toro's [0, 1] (count = N x the case's domain length)%s; rate = log(L1(N)/L1(N')) / log(N'/N)"
          " between successive N; ovtk: neighbours overtaken; p*L err: median p / p* - 1 in the left star region"
          " (>= %gh from its ends); blip: max |p/p* - 1| within %gh of the contact (n particles)"
          % (" (paper tube: count = N)" if a.paper_tube else "", H_WIDTH, H_WIDTH))
    write_csv(a.csv, rows)
    return 0


def write_csv(path, rows):
    if not path:
        return
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in COLUMNS})


if __name__ == "__main__":
    sys.exit(main())
