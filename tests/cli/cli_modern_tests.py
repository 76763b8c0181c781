#!/usr/bin/python3
"""The modern scheme (sph.scheme = "modern", issue 14) through the command line.

    cli_modern_tests.py SPHARK_EXE SOURCE_DIR TEST_NAME

TEST_NAME:
- restart_rk2, restart_arkode_fixed: the Gresho vortex (50 x 50, periodic) run to t = 0.1, and
  the same run restarted from its t = 0.05 snapshot: the final snapshots are bitwise identical,
  every dataset, the viscosity switch's alpha (part of the ODE state) and the smoothing lengths
  included;
- restart_refusals: a file written by the modern scheme does not restart the paper scheme (exit 2,
  the message names the scheme), and a snapshot whose alpha is NaN is refused (exit 2, names alpha
  and the particle);
- raw_step: Toro's Test 1 from its raw initial step at N = 400 runs to its end time with the
  modern scheme (its consistent start: summation density at an adaptive h), with rk2, ARKODE
  and CVODE; the paper scheme refuses `sphark run cases/toro_1.toml` up front (exit 2, one line
  naming toro_1.toml:44's density and what to set, no output file), and with an explicit
  particles.smooth_interfaces = false runs it raw: one warning line, then the measured stop at
  step 7 (particle 2385's density < 0);
- unsupported: the modern scheme with walls is refused before set-up (exit 2, the message names
  the key, the boundary and the way out).
Each works in a fresh temporary directory and fails with a message (exit 1).
"""
import os
import re
import shutil
import subprocess
import sys
import tempfile

import h5py
import numpy as np

SPHARK, SRC, NAME = sys.argv[1], sys.argv[2], sys.argv[3]
GRESHO = os.path.join(SRC, "cases", "gresho_2d.toml")
MODERN = ["--set", 'sph.scheme="modern"']


def fail(msg):
    print("FAIL: " + msg, flush=True)
    sys.exit(1)


def run(args, expect, tmp):
    p = subprocess.run([SPHARK, "run"] + args, capture_output=True, text=True, timeout=240, cwd=tmp)
    if p.returncode != expect:
        fail("sphark run %s: exit %d, expected %d: %s" % (" ".join(args), p.returncode, expect, p.stderr))
    return p


def last(path):
    f = h5py.File(path, "r")
    g = f["snapshots"]
    return f, g[sorted(g)[-1]]


def test_restart(tmp, method):
    case = [GRESHO] + MODERN + ["--set", "particles.count=2500", "--set", 'integrator.method="%s"' % method,
                                "-q", "-f"]
    run(case + ["--set", "output.times=[0.05, 0.1]", "-o", "full.h5"], 0, tmp)
    run(case + ["--set", "output.times=[0.05]", "-o", "half.h5"], 0, tmp)
    run(case + ["--set", "output.times=[0.05, 0.1]", "--restart", "half.h5", "-o", "cont.h5"], 0, tmp)
    fa, a = last(os.path.join(tmp, "full.h5"))
    fb, b = last(os.path.join(tmp, "cont.h5"))
    if a.attrs["time"] != 0.1 or b.attrs["time"] != 0.1:
        fail("final times %r, %r" % (a.attrs["time"], b.attrs["time"]))
    for name in ("alpha", "smoothing_length"):
        if name not in a:
            fail("the modern scheme's snapshot has no dataset %s" % name)
    ia, ib = np.argsort(a["id"][:]), np.argsort(b["id"][:])
    for name in a:
        if name == "boundary":
            continue
        if not np.array_equal(a[name][:][ia], b[name][:][ib]):
            fail("%s: restarted run differs from the uninterrupted one" % name)
    print("restart %s: final snapshot bitwise identical (%d particles, %d datasets)" % (method, len(ia), len(a)))


def test_restart_refusals(tmp):
    case = [GRESHO, "--set", "particles.count=2500", "--set", "output.times=[0.02, 0.04]", "-q", "-f"]
    run(case + MODERN + ["--set", "output.times=[0.02]", "-o", "m.h5"], 0, tmp)
    p = run(case + ["--restart", "m.h5", "-o", "paper.h5"], 2, tmp)
    if "scheme" not in p.stderr:
        fail("paper scheme from a modern file: the message does not name the scheme: " + p.stderr)
    # The preset's gated conductivity against Price's everywhere: another Rhs, refused alike.
    p = run(case + MODERN + ["--set", 'sph.conductivity_signal="price"', "--restart", "m.h5", "-o", "price.h5"], 2, tmp)
    if "scheme" not in p.stderr or os.path.exists(os.path.join(tmp, "price.h5")):
        fail("Price's signal speed from a gated file: not refused by name, or an output written: " + p.stderr)
    p = run(case + MODERN + ["--set", "sph.conductivity_threshold=0", "--restart", "m.h5", "-o", "theta.h5"], 2, tmp)
    if "scheme" not in p.stderr or os.path.exists(os.path.join(tmp, "theta.h5")):
        fail("another conductivity threshold: not refused by name, or an output written: " + p.stderr)
    shutil.copy(os.path.join(tmp, "m.h5"), os.path.join(tmp, "nan.h5"))
    with h5py.File(os.path.join(tmp, "nan.h5"), "r+") as f:
        g = f["snapshots"]
        s = g[sorted(g)[-1]]
        a = s["alpha"][:]
        a[7] = np.nan
        s["alpha"][...] = a
        bad_id = int(s["id"][7])
    p = run(case + MODERN + ["--restart", "nan.h5", "-o", "x.h5"], 2, tmp)
    if "alpha" not in p.stderr or ("particle id %d" % bad_id) not in p.stderr:
        fail("a NaN alpha: the message does not name alpha and particle id %d: %s" % (bad_id, p.stderr))
    print("refusals: " + p.stderr.strip())


def test_raw_step(tmp):
    toro1 = os.path.join(SRC, "cases", "toro_1.toml")
    for method in ("rk2", "arkode", "cvode"):
        run([toro1] + MODERN + ["--set", "particles.count=680", "--set", 'integrator.method="%s"' % method,
                                "-o", "t1_%s.h5" % method, "-q", "-f"], 0, tmp)
        f, s = last(os.path.join(tmp, "t1_%s.h5" % method))
        if abs(s.attrs["time"] - 0.25) > 1e-12:
            fail("%s: the last snapshot is at t = %r, not 0.25" % (method, s.attrs["time"]))
    # The paper scheme refuses the raw step up front (setup.hpp check_consistent_start): exit 2,
    # the key and what to set, nothing written; `sphark run cases/toro_1.toml` as it stands.
    p = run([toro1, "-o", "paper.h5"], 2, tmp)
    for word in ("toro_1.toml:44: regions.1.density = 0.125", "ratio 8", "particles.smooth_interfaces = true",
                 'sph.scheme = "modern"'):
        if word not in p.stderr:
            fail("paper scheme, raw step: the message lacks %r: %s" % (word, p.stderr))
    if len(p.stderr.strip().splitlines()) != 1:
        fail("paper scheme, raw step: expected one line: %r" % p.stderr)
    for f in ("paper.h5", "paper.xmf"):
        if os.path.exists(os.path.join(tmp, f)):
            fail("the refused raw step left %s" % f)
    # An explicit particles.smooth_interfaces = false runs it as asked: one warning line, then the
    # measured failure (the thin side's first particle, id 2385 at N = 2720, at step 7).
    p = run([toro1, "--set", "particles.smooth_interfaces=false", "-o", "raw.h5"], 1, tmp)
    warnings = [l for l in p.stderr.splitlines() if l.startswith("sphark: warning: ")]
    if len(warnings) != 1 or "regions.1.density = 0.125" not in warnings[0]:
        fail("explicit smooth_interfaces = false: expected one warning line naming the step: %r" % p.stderr)
    if not re.search(r"step 7: non-physical state \(particle id 2385: density", p.stderr):
        fail("explicit smooth_interfaces = false: not the measured failure at step 7: %s" % p.stderr)
    print("raw step: the modern scheme runs Toro 1 to t = 0.25 (rk2, ARKODE, CVODE); the paper scheme refuses it "
          "(exit 2, nothing written); smooth_interfaces = false runs it raw and stops at step 7 as measured")


def test_unsupported(tmp):
    p = run([os.path.join(SRC, "cases", "wall_morris_1d.toml")] + MODERN + ["-o", "w.h5", "-q"], 2, tmp)
    for word in ("sph.scheme", "morris", "paper scheme"):
        if word not in p.stderr:
            fail("modern with walls: the message lacks %r: %s" % (word, p.stderr))
    if os.path.exists(os.path.join(tmp, "w.h5")):
        fail("a refused case left an output file")
    print("unsupported: " + p.stderr.strip())


TESTS = {
    "restart_rk2": lambda t: test_restart(t, "rk2"),
    "restart_arkode_fixed": lambda t: test_restart(t, "arkode"),
    "restart_refusals": test_restart_refusals,
    "raw_step": test_raw_step,
    "unsupported": test_unsupported,
}

if __name__ == "__main__":
    if NAME not in TESTS:
        fail("unknown test %s (known: %s)" % (NAME, ", ".join(TESTS)))
    tmp = tempfile.mkdtemp(prefix="sphark_modern_")
    try:
        TESTS[NAME](tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
