#!/usr/bin/python3
"""Tests of tools/toro_study.py (issue 14): the tool's measurements, not a scheme's results.

    cli_toro_tests.py SPHARK_EXE SOURCE_DIR TEST_NAME

TEST_NAME:
- study: Toro's Test 2 at N = 400 (the paper's scheme finishes it): the row says finished, the
  window holds every wave, the tool's exact solver agrees with `sphark compare`, its p* is Toro's,
  L1(rho) is at most 0.11 (measured 0.1007: a 10% margin), the table and the CSV agree, and no
  particle has overtaken another;
- overtaking: the detector on that output, altered: two neighbours' positions swapped at the end
  (exactly one pair reversed), a block of particles shuffled (flagged), and every dataset of the
  last snapshot permuted alike (nothing flagged: the check goes by id, not by array order);
- failures: runs sphark refuses (exit 2: integrator.max_steps, and Toro 1 from its raw step with
  the paper scheme) are reported "refused up front (exit 2)" with sphark's message, and Toro 1
  with particles.smooth_interfaces = false (run raw as asked) with sphark's own exit status (1),
  step and message; the paper's tube (--paper-tube) uses `sphark compare`'s default window
  [-0.5, 0.5].
Each works in a fresh temporary directory and fails with a message (exit 1). Needs Debian's
/usr/bin/python3 with h5py and numpy.
"""
import csv
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile

import h5py
import numpy as np

SPHARK, SRC, NAME = sys.argv[1], sys.argv[2], sys.argv[3]
TOOL = os.path.join(SRC, "tools", "toro_study.py")


def fail(msg):
    print("FAIL: " + msg, flush=True)
    sys.exit(1)


def study(tmp, *args, expect=0):
    """Runs the tool; returns its stdout and the rows of its CSV."""
    out_csv = os.path.join(tmp, "rows%d.csv" % len(os.listdir(tmp)))
    cmd = [sys.executable, TOOL, "--sphark", SPHARK, "--cases", os.path.join(SRC, "cases"), "--csv", out_csv] + list(args)
    if not os.path.isfile(TOOL):
        fail("%s: no such file" % TOOL)
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=tmp)
    if p.returncode != expect:
        fail("%s: exit %d, expected %d: %s %s" % (" ".join(cmd), p.returncode, expect, p.stdout, p.stderr))
    with open(out_csv, newline="") as f:
        return p.stdout, list(csv.DictReader(f))


def one_row(rows, what):
    if len(rows) != 1:
        fail("%s: %d CSV rows, expected 1" % (what, len(rows)))
    return rows[0]


def test2_at_400(tmp):
    keep = os.path.join(tmp, "out")
    stdout, rows = study(tmp, "--tests", "2", "--counts", "400", "--keep", keep)
    r = one_row(rows, "toro_study --tests 2 --counts 400")
    return stdout, r, os.path.join(keep, "toro_2_400.h5")


def test_study(tmp):
    stdout, r, out = test2_at_400(tmp)
    print(stdout)
    if r["finished"] != "True" or r["exit"] != "0":
        fail("Test 2 at N = 400: finished %s, exit %s (the paper's scheme finishes it): %s"
             % (r["finished"], r["exit"], r["message"]))
    if r["window_note"]:
        fail("Test 2: window %s: %s" % (r["window"], r["window_note"]))
    if r["exact_ok"] != "yes":
        fail("Test 2: the tool's exact solver and sphark compare disagree on L1(rho): %s" % r["exact_ok"])
    # Toro's Table 4.2: p* = 0.00189 for Test 2.
    if not math.isclose(float(r["p_star"]), 0.00189, rel_tol=5e-3):
        fail("Test 2: p* = %s, Toro's is 0.00189" % r["p_star"])
    m = re.match(r"\[(\S+), (\S+)\]$", r["window"])
    if not m or not (float(m.group(1)) < 0.5 - 2.7483 * 0.15 and float(m.group(2)) > 0.5 + 2.7483 * 0.15):
        fail("Test 2: window %s does not hold both rarefaction heads (0.0878, 0.9122)" % r["window"])
    l1 = float(r["l1_rho"])
    if not (0.0 < l1 <= 0.11):
        fail("Test 2 at N = 400: L1(rho) = %g, measured 0.1007 (bound 0.11)" % l1)
    if int(r["overtaken"]) != 0:
        fail("Test 2 at N = 400: %s neighbours overtaken, the paper's scheme keeps the order" % r["overtaken"])
    line = [s for s in stdout.splitlines() if s.startswith("2 ")]
    if not line or ("%.4g" % l1) not in line[-1].split():
        fail("the table's row %r does not show the CSV's L1(rho) %.4g" % (line[-1] if line else None, l1))
    if not os.path.isfile(out):
        fail("--keep: %s not written" % out)


def altered(src, dst, change):
    """A copy of the output src whose last snapshot's datasets `change` rewrites."""
    shutil.copy(src, dst)
    with h5py.File(dst, "r+") as f:
        names = sorted(f["snapshots"], key=lambda s: (len(s), s))
        g = f["snapshots"][names[-1]]
        data = {k: g[k][()] for k in g if isinstance(g[k], h5py.Dataset)}
        for k, v in change(data).items():
            g[k][...] = v


def test_overtaking(tmp):
    _, r, out = test2_at_400(tmp)
    if int(r["overtaken"]) != 0:
        fail("Test 2 at N = 400: the unaltered output has %s overtaken neighbours" % r["overtaken"])
    with h5py.File(out, "r") as f:
        first = f["snapshots"]["000000"]
        order = np.argsort(first["position"][:, 0])
        ids0 = first["id"][()][order]

    def swap(d):  # the particles 100th and 101st from the left at t = 0 trade places
        x = d["position"].copy()
        i, j = [int(np.nonzero(d["id"] == ids0[k])[0][0]) for k in (100, 101)]
        x[[i, j]] = x[[j, i]]
        return {"position": x}

    def shuffle(d):  # 30 particles from the 200th on take each other's places at random
        x = d["position"].copy()
        idx = [int(np.nonzero(d["id"] == ids0[k])[0][0]) for k in range(200, 230)]
        perm = np.random.default_rng(14).permutation(idx)
        x[idx] = x[perm]
        return {"position": x}

    def permute(d):  # the same particles in another order in the file
        perm = np.random.default_rng(7).permutation(len(d["id"]))
        return {k: v[perm] for k, v in d.items()}

    cases = (("swap", swap, lambda n: n == 1), ("shuffle", shuffle, lambda n: n >= 1),
             ("permute", permute, lambda n: n == 0))
    paths = [os.path.join(tmp, name + ".h5") for name, _, _ in cases]
    for (name, change, _), path in zip(cases, paths):
        altered(out, path, change)
    stdout, rows = study(tmp, "--analyse", *paths)  # one call: the tool's rows in the files' order
    if len(rows) != len(paths):
        fail("--analyse of %d files: %d rows" % (len(paths), len(rows)))
    for (name, _, check), row in zip(cases, rows):
        n = int(row["overtaken"])
        print("%-8s overtaken neighbours: %d" % (name, n))
        if not check(n):
            fail("%s: the detector gives %d overtaken neighbours:\n%s" % (name, n, stdout))


def test_failures(tmp):
    # Refused before the run: the tool gives sphark's status and its message.
    stdout0, rows = study(tmp, "--tests", "2", "--counts", "400", "--set", "integrator.max_steps=5")
    r = one_row(rows, "max_steps=5")
    if r["finished"] != "False" or r["exit"] != "2" or "integrator.max_steps" not in r["message"]:
        fail("Test 2 with integrator.max_steps = 5: finished %s, exit %s, message %r; sphark refuses it with exit 2"
             % (r["finished"], r["exit"], r["message"]))
    if "refused up front (exit 2)" not in stdout0:
        fail("Test 2 with integrator.max_steps = 5: the table does not say 'refused up front (exit 2)': %s" % stdout0)
    # Toro 1 from its raw step: the paper scheme refuses it up front (exit 2, what to set).
    stdout, rows = study(tmp, "--tests", "1", "--counts", "400")
    r = one_row(rows, "Test 1 at N = 400")
    if r["exit"] != "2" or r["finished"] != "False" or r["fail_step"] or "particles.smooth_interfaces = true" not in r["message"]:
        fail("Test 1 (raw, paper scheme): exit %s, step %r, message %r; expected the refusal up front (exit 2)"
             % (r["exit"], r["fail_step"], r["message"]))
    if "refused up front (exit 2)" not in stdout:
        fail("Test 1: the table does not say 'refused up front (exit 2)': %s" % stdout)
    # With particles.smooth_interfaces = false it runs raw and stops: run by the tool and by hand,
    # the same outcome (status, step, reason).
    stdout, rows = study(tmp, "--tests", "1", "--counts", "400", "--set", "particles.smooth_interfaces=false")
    r = one_row(rows, "Test 1 at N = 400, smooth_interfaces = false")
    direct = subprocess.run([SPHARK, "run", os.path.join(SRC, "cases", "toro_1.toml"), "-q", "-f", "-o",
                             os.path.join(tmp, "direct.h5"), "--set", "particles.count=%s" % r["count"],
                             "--set", "particles.smooth_interfaces=false"],
                            capture_output=True, text=True, timeout=60)
    print(stdout, direct.stderr)
    if r["exit"] != str(direct.returncode) or r["finished"] != str(direct.returncode == 0):
        fail("Test 1: the tool says exit %s (finished %s), sphark run exits %d"
             % (r["exit"], r["finished"], direct.returncode))
    if direct.returncode != 1:
        fail("Test 1, smooth_interfaces = false: sphark run exits %d; measured, it stops mid-run (exit 1)"
             % direct.returncode)
    if direct.returncode == 1:
        m = re.search(r"step (\d+): (.*)", direct.stderr)
        if not m or r["fail_step"] != m.group(1) or r["reason"] != m.group(2).strip():
            fail("Test 1: the tool says step %s, %r; sphark: %s" % (r["fail_step"], r["reason"], direct.stderr.strip()))
    # The paper's tube: compare's own default window, the count itself.
    _, rows = study(tmp, "--paper-tube", "--counts", "1000")
    r = one_row(rows, "--paper-tube --counts 1000")
    if r["window"] != "[-0.5000, 0.5000]" or r["count"] != "1000" or r["exact_ok"] != "yes":
        fail("--paper-tube: window %s, count %s, exact %s; expected [-0.5000, 0.5000], 1000, yes"
             % (r["window"], r["count"], r["exact_ok"]))


if __name__ == "__main__":
    test = globals().get("test_" + NAME)
    if test is None:
        fail("unknown test %r" % NAME)
    with tempfile.TemporaryDirectory() as tmp:
        test(tmp)
    print("ok")
