#!/usr/bin/python3
"""Kernel study: the five smoothing kernels of sphark (sph.kernel = cubic_spline,
quintic_spline, wendland_c2, wendland_c4, wendland_c6) on two problems.

  shock    The paper's shock tube cases/shock_tube_1d.toml (rk2, K = 0.3, t = 0.3) for each
           kernel at N = 1000 and 10000, with (a) h/dx = the kernel's equal-sigma factor (the
           h/dx giving the cubic spline's standard deviation at h/dx = 1.3, the 1D column of
           `sphark bench kernels`, Dehnen & Aly 2012), (b) h/dx = 1.3 for all and (c) any
           h/dx of --shock-h (wide kernels: the Wendland functions want h >= 2 dx). Reports
           L1(rho), L1(p), L1(u) at t = 0.3 (the last line of `sphark compare`, window
           |x| < 0.5) and the step count, and checks the cubic spline at 1.3 against the known
           L1(rho) = 0.01649 (N = 1000) and 0.0109 (N = 10000).
  lattice  A 2D square lattice at rest: periodic unit box, rho = 1, p = 1, gamma = 5/3,
           50 x 50 particles, viscosity on, rk2 K = 0.3, snapshots t = 1, 2, 3, 4; each kernel
           at h/dx = 1.0, 1.1, ..., 2.0. Reports max|rho/rho0 - 1| and max|u| at the last
           snapshot, and "stable" (max|rho/rho0 - 1| < 1e-6 at the end). Because an unstable
           mode can still be at round-off level by the end, also the growth of the velocity
           noise: the e-folding rate of max|u| between the last two snapshots and the ratio
           max|u|(t_end) / max|u|(t_end/2); a run stable by the density test whose ratio
           exceeds 100 is marked "growing". A run the code refuses or stops is reported with
           its message.

Markdown tables go to stdout, progress to stderr; --csv FILE writes the rows as CSV (with
--part all: FILE's stem + _shock / _lattice). Every sphark run is niced (os.nice(19)), one
at a time, with --threads (default 1: the machine is shared).

Usage:
  /usr/bin/python3 tools/kernel_study.py --part shock   [--sphark build/sphark] [--csv shock.csv]
  /usr/bin/python3 tools/kernel_study.py --part lattice [--csv lattice.csv] [--t-end 4]
  /usr/bin/python3 tools/kernel_study.py --part all --csv kernels.csv
Options: --kernels K ..., --counts N ... (shock), --h-factors F ... (lattice),
  --threads N, --keep DIR (keep the HDF5 outputs there). Exit status 1 if the cubic-spline
  reference check fails or a shock run fails; the tables are written all the same.

Needs Debian's python3 (h5py, numpy) and a built sphark (sphark_cli target).
"""
import argparse
import csv
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

KERNELS = ["cubic_spline", "quintic_spline", "wendland_c2", "wendland_c4", "wendland_c6"]
HERE = Path(__file__).resolve().parent.parent
# The known figures of the cubic spline at h/dx = 1.3 (docs/validation.md), with the digits
# they are quoted to.
REFERENCE = {1000: (0.01649, 5), 10000: (0.0109, 4)}
STABLE_LIMIT = 1e-6
GROWING_RATIO = 100.0


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def equal_sigma_factors(sphark):
    """{(kernel, dimension): h/dx} from `sphark bench kernels` (CSV on stdout)."""
    out = subprocess.run([sphark, "bench", "kernels"], check=True, capture_output=True,
                         text=True).stdout
    rows = list(csv.DictReader(line for line in out.splitlines() if line.strip()))
    return {(r["kernel"], int(r["dimension"])): float(r["equal_sigma_h_factor"]) for r in rows}, \
        {(r["kernel"], int(r["dimension"])): float(r["support_over_h"]) for r in rows}


def run_case(sphark, case, out, sets, threads):
    """Runs sphark; returns (returncode, message of stderr, wall seconds)."""
    cmd = [sphark, "run", str(case), "-o", str(out), "-f", "-q", "--threads", str(threads)]
    for k, v in sets.items():
        cmd += ["--set", f"{k}={v}"]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    msg = " ".join(p.stderr.split())
    return p.returncode, msg, wall


def last_step(h5):
    with h5py.File(h5, "r") as f:
        snaps = sorted(f["snapshots"])
        g = f["snapshots"][snaps[-1]]
        return int(g.attrs["step"]), float(g.attrs["time"])


def compare_last(sphark, h5):
    """The last line of `sphark compare`: (time, count, L1 rho, L1 p, L1 u)."""
    out = subprocess.run([sphark, "compare", str(h5)], check=True, capture_output=True,
                         text=True).stdout
    lines = [l for l in out.splitlines() if l.strip() and not l.lstrip().startswith("#")]
    f = lines[-1].split()
    return float(f[1]), int(f[2]), float(f[3]), float(f[4]), float(f[5])


def fmt(x, spec):
    return "" if x is None else format(x, spec)


# ---------------------------------------------------------------------------------------
def part_shock(args, factors, work):
    case = HERE / "cases" / "shock_tube_1d.toml"
    t_end = 0.3
    rows, failed = [], False
    done = {}  # (kernel, N, h) -> row, so the cubic spline's equal-sigma run (= 1.3) runs once
    for n in args.counts:
        for choice in ["equal_sigma", "h1.3"] + [f"h{x:g}" for x in args.shock_h if x != 1.3]:
            for k in args.kernels:
                hf = factors[(k, 1)] if choice == "equal_sigma" else float(choice[1:])
                key = (k, n, hf)
                if key in done:
                    row = dict(done[key], h_choice=choice, reused=True)
                    rows.append(row)
                    continue
                out = work / f"shock_{k}_{n}_{hf:g}.h5"
                log(f"shock: {k} N={n} h/dx={hf:g} ...")
                rc, msg, wall = run_case(args.sphark, case, out,
                                         {"sph.kernel": f'"{k}"', "particles.count": n,
                                          "particles.h_factor": repr(hf)}, args.threads)
                row = dict(kernel=k, N=n, h_choice=choice, h_factor=hf, status="ok",
                           L1_rho=None, L1_p=None, L1_u=None, steps=None, wall_s=wall,
                           message="", reused=False)
                if rc != 0:
                    row.update(status=f"exit {rc}", message=msg)
                    failed = True
                else:
                    t, count, r, p, u = compare_last(args.sphark, out)
                    steps, t_h5 = last_step(out)
                    if abs(t - t_end) > 1e-9 or abs(t_h5 - t_end) > 1e-9:
                        row.update(status=f"last snapshot at t = {t:g}, not {t_end}")
                        failed = True
                    row.update(L1_rho=r, L1_p=p, L1_u=u, steps=steps, count=count)
                log(f"   {row['status']} L1(rho)={fmt(row['L1_rho'], '.5g')} steps={row['steps']}"
                    f" {wall:.1f} s {row['message']}")
                done[key] = row
                rows.append(row)

    print("### Shock tube (cases/shock_tube_1d.toml, rk2, K = 0.3, t = 0.3, L1 over |x| < 0.5)\n")
    print("| N | h choice | kernel | h/Δx | support/Δx | L1(ρ) | L1(p) | L1(u) | steps | wall s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        sup = args.support[(r["kernel"], 1)] * r["h_factor"]
        label = "equal σ" if r["h_choice"] == "equal_sigma" else f"h = {r['h_choice'][1:]} Δx"
        wall = "(same run)" if r["reused"] else f"{r['wall_s']:.1f}"
        if r["status"] != "ok":
            print(f"| {r['N']} | {label} | {r['kernel']} | {r['h_factor']:.4g} | {sup:.3g} | "
                  f"{r['status']}: {r['message']} | | | | {wall} |")
            continue
        print(f"| {r['N']} | {label} | {r['kernel']} | {r['h_factor']:.4g} | {sup:.3g} | "
              f"{r['L1_rho']:.5f} | {r['L1_p']:.5f} | {r['L1_u']:.5f} | {r['steps']} | {wall} |")

    # The reference check of the cubic spline at 1.3.
    print()
    ok = True
    for n, (ref, digits) in REFERENCE.items():
        r = next((r for r in rows if r["kernel"] == "cubic_spline" and r["N"] == n
                  and r["h_factor"] == 1.3 and r["status"] == "ok"), None)
        if r is None:
            if n in args.counts and "cubic_spline" in args.kernels:
                print(f"Reference check N = {n}: the cubic-spline run failed. **FAILED**")
                ok = False
            continue
        good = round(r["L1_rho"], digits) == round(ref, digits)
        ok &= good
        print(f"Reference check N = {n}: cubic spline at h/Δx = 1.3 gives L1(ρ) = "
              f"{r['L1_rho']:.6f}, known {ref:.{digits}f} (to {digits} decimals): "
              f"{'reproduced' if good else '**NOT reproduced**'}.  ")
    print()
    return rows, ok and not failed


# ---------------------------------------------------------------------------------------
LATTICE_CASE = """\
# 2D square lattice at rest (written by tools/kernel_study.py): periodic unit box,
# uniform rho = 1, p = 1, gamma = 5/3, 50 x 50 particles.
dimension = 2
gamma = 1.6666666666666667

[domain]
min = [0.0, 0.0]
max = [1.0, 1.0]

[boundary]
x = "periodic"
y = "periodic"

[[regions]]
name = "box"
min = [0.0, 0.0]
max = [1.0, 1.0]
density = 1.0
pressure = 1.0
velocity = [0.0, 0.0]

[particles]
count = {count}
h_factor = 1.3

[viscosity]
enabled = true

[integrator]
method = "rk2"
courant = 0.3

[output]
times = [{times}]
"""


def lattice_metrics(h5, rho0):
    """Per snapshot (time, max|rho/rho0-1|, max|u|, n)."""
    res = []
    with h5py.File(h5, "r") as f:
        for k in sorted(f["snapshots"]):
            g = f["snapshots"][k]
            rho = g["density"][:]
            v = g["velocity"][:]
            speed = np.sqrt((v * v).sum(axis=1)) if v.size else np.zeros(0)
            res.append((float(g.attrs["time"]), float(np.abs(rho / rho0 - 1).max()),
                        float(speed.max()), int(rho.size), int(g.attrs["step"])))
    return res


def part_lattice(args, work):
    times = [args.t_end * (i + 1) / 4 for i in range(4)]
    case = work / "lattice_2d.toml"
    case.write_text(LATTICE_CASE.format(count=args.lattice_count,
                                        times=", ".join(repr(t) for t in times)))
    rho0 = 1.0
    rows = []
    for k in args.kernels:
        for hf in args.h_factors:
            out = work / f"lattice_{k}_{hf:g}.h5"
            log(f"lattice: {k} h/dx={hf:g} ...")
            rc, msg, wall = run_case(args.sphark, case, out,
                                     {"sph.kernel": f'"{k}"', "particles.h_factor": repr(hf)},
                                     args.threads)
            row = dict(kernel=k, h_factor=hf, support_dx=args.support[(k, 2)] * hf,
                       status="ok" if rc == 0 else f"exit {rc}", message=msg if rc else "",
                       wall_s=wall)
            if out.exists() and rc in (0, 1):
                m = lattice_metrics(out, rho0)
                for t, dr, du, n, step in m[1:]:
                    row[f"drho_t{t:g}"] = dr
                    row[f"umax_t{t:g}"] = du
                t, dr, du, n, step = m[-1]
                row.update(t_last=t, n=n, steps=step, drho=dr, umax=du)
                # e-folding rate of max|u| between the last two snapshots (per unit time).
                if len(m) >= 3 and m[-2][2] > 0 and du > 0:
                    row["u_growth_rate"] = math.log(du / m[-2][2]) / (t - m[-2][0])
                mid = next((s for s in m if abs(s[0] - t / 2) < 1e-9), None)
                if mid is not None and mid[2] > 0:
                    row["u_ratio_half"] = du / mid[2]
                if rc == 0:
                    row["stable"] = dr < STABLE_LIMIT
                    row["growing"] = row["stable"] and row.get("u_ratio_half", 0) > GROWING_RATIO
            log(f"   {row['status']} max|drho|={fmt(row.get('drho'), '.3g')} "
                f"max|u|={fmt(row.get('umax'), '.3g')} {wall:.1f} s {row['message']}")
            rows.append(row)

    print(f"### 2D square lattice at rest ({args.lattice_count} particles, periodic [0,1]², "
          f"ρ = p = 1, γ = 5/3, rk2 K = 0.3, to t = {args.t_end:g})\n")
    print(f"Stable: max|ρ/ρ0 − 1| < {STABLE_LIMIT:g} at t = {args.t_end:g}. "
          "u rate: ln of the ratio of max|u| at the last two snapshots / Δt, the e-folding rate of the velocity noise "
          "over the last interval (docs/boundaries.md's e-folding time 12 h/c is a rate "
          "c/(12h) = 5.4/(h/Δx) here); u ratio: max|u|(t_end)/max|u|(t_end/2); \"growing\": "
          f"stable by the density test but u ratio > {GROWING_RATIO:g}.\n")
    print("| kernel | h/Δx | support/Δx | max\\|ρ/ρ0−1\\| | max\\|u\\| | u rate | u ratio | "
          "verdict | n | steps | wall s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        if r["status"] != "ok" and "drho" not in r:
            print(f"| {r['kernel']} | {r['h_factor']:.1f} | {r['support_dx']:.1f} | "
                  f"{r['status']}: {r['message']} | | | | | | {r['wall_s']:.1f} |")
            continue
        st = (("stable, u growing" if r["growing"] else "stable") if r.get("stable")
              else "**unstable**") if r["status"] == "ok" else \
            f"{r['status']} at t = {r['t_last']:g}: {r['message']}"
        print(f"| {r['kernel']} | {r['h_factor']:.1f} | {r['support_dx']:.1f} | {r['drho']:.2e} | "
              f"{r['umax']:.2e} | {fmt(r.get('u_growth_rate'), '.2f')} | "
              f"{fmt(r.get('u_ratio_half'), '.3g')} | {st} | {r['n']} | "
              f"{r['steps']} | {r['wall_s']:.1f} |")
    # The same as a kernel x h/dx matrix of max|rho/rho0 - 1|.
    print("\nmax|ρ/ρ0 − 1| at the end, kernel × h/Δx (↑: stable by it, but max|u| grew "
          f"more than {GROWING_RATIO:g}-fold over the second half):\n")
    print("| kernel | " + " | ".join(f"{h:.1f}" for h in args.h_factors) + " |")
    print("|---|" + "---|" * len(args.h_factors))
    for k in args.kernels:
        cells = []
        for hf in args.h_factors:
            r = next(r for r in rows if r["kernel"] == k and r["h_factor"] == hf)
            cells.append((f"{r['drho']:.0e}" + (" ↑" if r.get("growing") else ""))
                         if "drho" in r else r["status"])
        print(f"| {k} | " + " | ".join(cells) + " |")
    print()
    return rows


def write_csv(path, rows):
    keys = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else
                            (f"{r[k]:.6g}" if isinstance(r[k], float) else r[k])) for k in keys})


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="See the module docstring for the details.")
    ap.add_argument("--part", choices=["shock", "lattice", "all"], required=True)
    ap.add_argument("--sphark", default="build/sphark", help="sphark binary (build/sphark)")
    ap.add_argument("--csv", help="write the rows as CSV (with --part all: STEM_shock.csv, "
                    "STEM_lattice.csv)")
    ap.add_argument("--kernels", nargs="+", default=KERNELS, choices=KERNELS)
    ap.add_argument("--shock-h", nargs="+", type=float, default=[],
                    help="shock: h/dx values run beside the equal-sigma h and 1.3 (e.g. 2.0 3.0)")
    ap.add_argument("--counts", nargs="+", type=int, default=[1000, 10000],
                    help="shock: particle counts (1000 10000)")
    ap.add_argument("--h-factors", nargs="+", type=float,
                    default=[round(1.0 + 0.1 * i, 1) for i in range(11)],
                    help="lattice: h/dx values (1.0 1.1 ... 2.0)")
    ap.add_argument("--lattice-count", type=int, default=2500, help="lattice: particles (2500)")
    ap.add_argument("--t-end", type=float, default=4.0,
                    help="lattice: end time; snapshots at 1/4, 2/4, 3/4 and 4/4 of it (4)")
    ap.add_argument("--threads", type=int, default=1, help="threads per run (1)")
    ap.add_argument("--keep", help="keep the HDF5 outputs and the lattice case in this directory")
    args = ap.parse_args()

    sphark = shutil.which(args.sphark) or args.sphark
    if not os.access(sphark, os.X_OK):
        sys.exit(f"kernel_study: no sphark binary at {args.sphark} (build the sphark_cli target)")
    args.sphark = str(Path(sphark).resolve())
    os.nice(19)

    factors, args.support = equal_sigma_factors(args.sphark)
    if args.keep:
        work = Path(args.keep).resolve()
        work.mkdir(parents=True, exist_ok=True)
        tmp = None
    else:
        tmp = tempfile.TemporaryDirectory(prefix="kernel_study_")
        work = Path(tmp.name)

    ok = True
    t0 = time.perf_counter()
    print(f"<!-- tools/kernel_study.py --part {args.part}; sphark: {args.sphark}; "
          f"threads {args.threads} -->\n")
    if args.part in ("shock", "all"):
        print("Equal-σ h/Δx (1D, `sphark bench kernels`): " +
              ", ".join(f"{k} {factors[(k, 1)]:g}" for k in args.kernels) + "\n")
        t = time.perf_counter()
        shock_rows, ok = part_shock(args, factors, work)
        print(f"Shock part: {time.perf_counter() - t:.0f} s wall.\n")
        if args.csv:
            write_csv(args.csv if args.part == "shock" else
                      str(Path(args.csv).with_name(Path(args.csv).stem + "_shock.csv")), shock_rows)
    if args.part in ("lattice", "all"):
        print("Equal-σ h/Δx (2D, for reference): " +
              ", ".join(f"{k} {factors[(k, 2)]:g}" for k in args.kernels) + "\n")
        t = time.perf_counter()
        lattice_rows = part_lattice(args, work)
        print(f"Lattice part: {time.perf_counter() - t:.0f} s wall.\n")
        if args.csv:
            write_csv(args.csv if args.part == "lattice" else
                      str(Path(args.csv).with_name(Path(args.csv).stem + "_lattice.csv")),
                      lattice_rows)
    log(f"kernel_study: {time.perf_counter() - t0:.0f} s in all")
    if tmp:
        tmp.cleanup()
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
