#!/usr/bin/python3
"""Tests of the case files shipped in cases/ (issue 15): every one parses, sets up and runs a
few steps, and the 3D cases give what their comments and docs/validation.md promise.

    cli_cases_tests.py SPHARK_EXE SOURCE_DIR TEST_NAME

TEST_NAME: every_case_runs, shock_tube_3d, sedov_3d. Each test works in a fresh temporary
directory and fails with a message (exit 1). Needs Debian's /usr/bin/python3 with h5py, numpy.
"""
import glob
import math
import os
import re
import subprocess
import sys
import tempfile
import tomllib

import h5py
import numpy as np

SPHARK, SRC, NAME = sys.argv[1], sys.argv[2], sys.argv[3]
CASES = os.path.join(SRC, "cases")


def fail(msg):
    print("FAIL: " + msg, flush=True)
    sys.exit(1)


def run(args, cwd, timeout=240):
    p = subprocess.run([SPHARK] + args, cwd=cwd, capture_output=True, text=True, timeout=timeout)
    return p.returncode, p.stdout, p.stderr


def case_of(name):
    path = os.path.join(CASES, name + ".toml")
    if not os.path.isfile(path):
        fail("%s: no such case file" % path)
    with open(path, "rb") as f:
        return path, tomllib.load(f)


def short_run(path, case, tmp, out, divide=1, fraction=0.01, t_end=None, sets=()):
    """Run `path` with particles.count / divide to t_end (default: fraction x its first output
    time) and the overrides `sets`; returns that end time."""
    if t_end is None:
        t_end = fraction * float(case["output"]["times"][0])
    count = max(int(case["particles"]["count"]) // divide, 1)
    args = ["run", path, "-f", "--threads", "1", "-o", out, "--set", "particles.count=%d" % count,
            "--set", "output.times=[%r]" % t_end]
    for s in sets:
        args += ["--set", s]
    code, _, err = run(args, tmp)
    if code != 0:
        fail("%s: sphark %s: exit %d: %s" % (os.path.basename(path), " ".join(args), code, err.strip()))
    return t_end


def last_snapshot(path):
    with h5py.File(path, "r") as f:
        name = sorted(f["snapshots"], key=lambda s: (len(s), s))[-1]
        g = f["snapshots"][name]
        return int(f.attrs["dimension"]), float(g.attrs["time"]), {k: g[k][()] for k in g if isinstance(g[k], h5py.Dataset)}  # not the "boundary" group


# Toro's Tests 1, 3 and 4 start from their raw steps, which the paper's scheme refuses up front
# (raw, it stops within 7 steps: issue 14, docs/cases.md "A raw step between regions").
# Here they run with the step smoothed, so that the rest of each case is checked.
RAW_STEP_SMOOTHED = {name: ["particles.smooth_interfaces=true"] for name in ("toro_1", "toro_3", "toro_4")}


# ----------------------------------------------------------------------------------------
def test_every_case_runs(tmp):
    """Every cases/*.toml (a few steps; 3D cases at a quarter of their count): exit 0, the output reaches
    the end time in the case's dimension with a physical state; every case has a row in the
    case table of docs/cases.md; cases/ has a case in each of 1D, 2D and 3D."""
    paths = sorted(glob.glob(os.path.join(CASES, "*.toml")))
    if len(paths) < 3:
        fail("%s: only %d case files" % (CASES, len(paths)))
    table = open(os.path.join(SRC, "docs", "cases.md")).read()
    dims = set()
    for path in paths:
        name = os.path.splitext(os.path.basename(path))[0]
        with open(path, "rb") as f:
            case = tomllib.load(f)
        out = os.path.join(tmp, name + ".h5")
        # A quarter of a 3D count makes its set-up cheap and keeps the periodic axes at least 3
        # kernel supports wide (shock_tube_3d: 9.4 spacings across, 7.8 needed); fewer 2D
        # particles would make the strips' periodic axes too narrow (channel_2d).
        t_end = short_run(path, case, tmp, out, divide=4 if case["dimension"] == 3 else 1,
                          sets=RAW_STEP_SMOOTHED.get(name, ()))
        D, t, s = last_snapshot(out)
        if D != case["dimension"]:
            fail("%s: output dimension %d, case dimension %d" % (name, D, case["dimension"]))
        if not math.isclose(t, t_end, rel_tol=1e-9):
            fail("%s: last snapshot at t = %g, expected %g" % (name, t, t_end))
        if len(s["density"]) == 0:
            fail("%s: no particle in the last snapshot" % name)
        for k in ("position", "velocity", "density", "internal_energy", "pressure"):
            if not np.all(np.isfinite(s[k])):
                fail("%s: non-finite %s at t = %g" % (name, k, t))
        if not (np.all(s["density"] > 0) and np.all(s["internal_energy"] >= 0)):
            fail("%s: density <= 0 or internal energy < 0 at t = %g" % (name, t))
        if not re.search(r"^\| `%s` \|" % re.escape(name), table, re.M):
            fail("%s: no row `| `%s` | ...` in the case table of docs/cases.md" % (name, name))
        dims.add(D)
        print("%-24s D = %d, %6d particles, t = %g: ok" % (name, D, len(s["density"]), t))
    if dims != {1, 2, 3}:
        fail("cases/ has cases in dimension(s) %s only, not in each of 1, 2 and 3" % sorted(dims))


def test_shock_tube_3d(tmp):
    """cases/shock_tube_3d.toml at a quarter of its count (spacing 0.00317) to t = 0.05: the bar
    stays a 1D flow (no transverse speed) and `sphark compare` gives L1 errors no more than 1.25 x
    those of the 1D case at the same spacing along x (N = 630): the 3D code solves the 1D problem
    as well as the 1D code (measured: rho 0.81 x, p 1.13 x, u 0.98 x the 1D errors)."""
    path, case = case_of("shock_tube_3d")
    t_end = short_run(path, case, tmp, "st3.h5", divide=4, fraction=0.5)
    D, t, s = last_snapshot(os.path.join(tmp, "st3.h5"))
    if D != 3:
        fail("shock_tube_3d: dimension %d" % D)
    transverse = float(np.max(np.abs(s["velocity"][:, 1:3])))
    if not transverse < 1e-6:
        fail("shock_tube_3d: largest |v|, |w| = %g at t = %g, a 1D flow has none" % (transverse, t))

    def l1(out):
        code, stdout, err = run(["compare", out], tmp)
        if code != 0:
            fail("sphark compare %s: exit %d: %s" % (out, code, err.strip()))
        rows = [line.split() for line in stdout.splitlines() if line.strip() and not line.startswith("#")]
        return [float(v) for v in rows[-1][3:6]]

    e3 = l1("st3.h5")
    # The same spacing along x: 2 / (0.002 * 4^(1/3)) = 630 particles in 1D.
    path1, case1 = case_of("shock_tube_1d")
    n1 = round(2.0 / (0.002 * 4 ** (1.0 / 3.0)))
    code, _, err = run(["run", path1, "-f", "-o", "st1.h5", "--set", "particles.count=%d" % n1,
                        "--set", "output.times=[%r]" % t_end], tmp)
    if code != 0:
        fail("shock_tube_1d: exit %d: %s" % (code, err.strip()))
    e1 = l1("st1.h5")
    print("L1(rho, p, u) 3D", e3, "1D", e1)
    for what, a, b in zip(("rho", "p", "u"), e3, e1):
        if not (math.isfinite(a) and a <= 1.25 * b):
            fail("shock_tube_3d: L1(%s) = %g at t = %g, more than 1.25 x the 1D case's %g at the same spacing"
                 % (what, a, t, b))


def synthetic_blast(path, case_text, t, radius, n_side=80):
    """A sphark-like output of one snapshot at time t: a cubic lattice in [-0.5, 0.5]^3 whose
    density is the similarity profile psi(r/radius) inside `radius` and rho0 = 1 outside (what
    tools/sedov_radius.py reads: the case text, time, position, density, mass)."""
    sys.path.insert(0, os.path.join(SRC, "tools"))
    from sedov_similarity import xi0_and_alpha
    prof = []
    xi0_and_alpha(1.4, 3, profile=prof)
    lam = np.array([p[0] for p in prof])[::-1]
    psi = np.array([p[2] for p in prof])[::-1]
    x = (np.arange(n_side) + 0.5) / n_side - 0.5
    pos = np.stack(np.meshgrid(x, x, x, indexing="ij"), axis=-1).reshape(-1, 3)
    r = np.linalg.norm(pos, axis=1)
    rho = np.where(r < radius, np.interp(r / radius, lam, psi), 1.0)
    with h5py.File(path, "w") as f:
        f.attrs["case"] = case_text
        f.attrs["dimension"] = 3
        g = f.create_group("snapshots").create_group("000000")
        g.attrs["time"] = t
        g["position"] = pos
        g["density"] = rho
        g["mass"] = np.full(len(r), 1.0 / len(r))


def test_sedov_3d(tmp):
    """tools/sedov_similarity.py reproduces Kamm & Timmes' alpha; tools/sedov_radius.py on
    cases/sedov_3d.toml's case text with the similarity density profile planted on a lattice
    finds the planted shock to within one shell (1/80), and --tolerance fails (exit 1) a shock
    planted 10% short. (The case itself runs in every_case_runs; its full-count radius is in
    docs/validation.md.)"""
    tools = os.path.join(SRC, "tools")
    p = subprocess.run([sys.executable, os.path.join(tools, "sedov_similarity.py"), "--check"], capture_output=True,
                       text=True, timeout=120)
    print(p.stdout.strip())
    if p.returncode != 0:
        fail("sedov_similarity.py --check: exit %d: %s %s" % (p.returncode, p.stdout.strip(), p.stderr.strip()))
    path, case = case_of("sedov_3d")
    text = open(path).read()
    t = float(case["output"]["times"][-1])
    E, rho0 = float(case["blast"]["energy"]), float(case["regions"][0]["density"])
    exact = 0.851 ** -0.2 * (E * t * t / rho0) ** 0.2  # Kamm & Timmes: alpha = 0.851 (3D, gamma = 1.4)
    for planted, code_wanted in ((exact, 0), (0.9 * exact, 1)):
        out = os.path.join(tmp, "planted.h5")
        synthetic_blast(out, text, t, planted)
        p = subprocess.run([sys.executable, os.path.join(tools, "sedov_radius.py"), out, "--tolerance", "0.05"],
                           capture_output=True, text=True, timeout=120)
        print(p.stdout.strip(), p.stderr.strip())
        m = re.search(r"shock radius (\S+) vs similarity (\S+) ", p.stdout)
        if not m:
            fail("sedov_radius.py: exit %d, no radius line: %s" % (p.returncode, p.stderr.strip()))
        measured, similarity = float(m.group(1)), float(m.group(2))
        if abs(similarity - exact) > 1e-3 * exact:
            fail("sedov_radius.py: similarity radius %g, Kamm & Timmes' alpha gives %g" % (similarity, exact))
        if abs(measured - planted) > 1.0 / 80:
            fail("sedov_radius.py: measured %g, the shock was planted at %g (shells 0.0125 wide)" % (measured, planted))
        if p.returncode != code_wanted:
            fail("sedov_radius.py --tolerance 0.05: exit %d for a shock at %.3f x the similarity radius, expected %d"
                 % (p.returncode, planted / exact, code_wanted))


if __name__ == "__main__":
    with tempfile.TemporaryDirectory(prefix="sphark-cases-") as tmp:
        globals()["test_" + NAME](tmp)
    print("PASS", NAME)
