#!/usr/bin/python3
"""The command under mpirun (issue 13, step 1: before domain decomposition).

    cli_mpi_tests.py SPHARK_EXE SOURCE_DIR TEST_NAME

bitwise_CASE_METHOD: `mpirun -np 1 sphark run CASE` (the state an MPIPlusX vector over sphark's
own) writes every snapshot and the diagnostics bitwise as the plain `sphark run` (sphark's vector
alone); METHOD is rk2, arkode_fixed, arkode_adaptive or cvode, CASE shock_tube_2d (reduced end
time) or channel_subsonic_2d (inflow and outflow: the vectors are made again as the particle
set changes). refused_np2: on 2 ranks every command refuses with one message, exit 2, no file
written, within a timeout (no rank waits for another).
mpirun is run as root with OMPI_ALLOW_RUN_AS_ROOT(_CONFIRM) and --oversubscribe, as in CI.
Needs Debian's /usr/bin/python3 with h5py and numpy, and Open MPI's mpirun (openmpi-bin).
"""
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np

SPHARK, SRC, NAME = sys.argv[1], sys.argv[2], sys.argv[3]
TIMEOUT = 240
METHODS = {
    "rk2": ["--set", "integrator.method=rk2"],
    "arkode_fixed": ["--set", "integrator.method=arkode", "--set", "integrator.mode=fixed"],
    "arkode_adaptive": ["--set", "integrator.method=arkode", "--set", "integrator.mode=adaptive"],
    "cvode": ["--set", "integrator.method=cvode"],
}
# Reduced: a few hundred steps, every snapshot still compared.
CASES = {
    "shock_tube_2d": ["--set", "output.times=[0.005, 0.01]"],
    "channel_subsonic_2d": ["--set", "particles.count=2000", "--set", "output.times=[0.1, 0.3]"],
}
MPI_ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1")
MARK = "MPI: 1 rank"  # the run's first line under MPI


# fail() is cli_tests.py's; contents() and same() (every dataset and attribute of a group, and
# bitwise equality) are cli_restart_tests.py's.
import cli_tests as base  # noqa: E402
from cli_tests import fail  # noqa: E402
from cli_restart_tests import contents, same  # noqa: E402


def mpirun():
    exe = shutil.which("mpirun")
    if not exe:
        fail("mpirun not found: install Open MPI's openmpi-bin (tools/bootstrap.sh does)")
    return exe


def command(args, cwd, ranks=None, timeout=TIMEOUT):
    """sphark ARGS, plain or under `mpirun -np RANKS`: (status, stdout, stderr)."""
    cmd = [SPHARK] + args
    env = None
    if ranks is not None:
        # Unbound: Open MPI would bind the rank to one core, and --threads 2 share it.
        cmd = [mpirun(), "--oversubscribe", "--bind-to", "none", "-np", str(ranks)] + cmd
        env = MPI_ENV
    try:
        p = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
    except subprocess.TimeoutExpired:
        fail("%s did not end within %d s (a rank waits for another?)" % (" ".join(cmd), timeout))
        return -1, "", "timed out"
    return p.returncode, p.stdout, p.stderr


def bitwise_test(tmp, case, method):
    args = ["run", os.path.join(SRC, "cases", case + ".toml"), "--threads", "2"] + CASES[case] + METHODS[method]
    code, _, err = command(args + ["-o", "plain.h5"], tmp)
    if code != 0:
        fail("plain run: exit %d: %s" % (code, err))
    if MARK in err:
        fail("the plain run (no mpirun) says it runs under MPI: %s" % err)
    code, _, err_mpi = command(args + ["-o", "mpi.h5"], tmp, ranks=1)
    if code != 0:
        fail("mpirun -np 1: exit %d: %s" % (code, err_mpi))
    if "warning" in err_mpi:
        fail("mpirun -np 1 --bind-to none: a warning: %s" % err_mpi)
    if MARK not in err_mpi:
        fail("mpirun -np 1: the run does not say it runs under MPI (%r missing): %s" % (MARK, err_mpi))
    compared = 0
    with h5py.File(os.path.join(tmp, "plain.h5"), "r") as P, h5py.File(os.path.join(tmp, "mpi.h5"), "r") as M:
        # Every snapshot and the diagnostics (the file's own attributes name the file and the run).
        a = {g + "/" + k: v for g in ("snapshots", "diagnostics") for k, v in contents(P[g]).items()}
        b = {g + "/" + k: v for g in ("snapshots", "diagnostics") for k, v in contents(M[g]).items()}
        if sorted(a) != sorted(b):
            fail("the files differ in their datasets: plain %s, mpi %s" % (sorted(set(a) - set(b)), sorted(set(b) - set(a))))
        for k in a:
            if not same(a[k], b[k]):
                diff = ""
                if np.asarray(a[k]).shape == np.asarray(b[k]).shape and np.asarray(a[k]).dtype.kind == "f":
                    diff = " (max |difference| %g)" % np.max(np.abs(np.asarray(a[k]) - np.asarray(b[k])))
                fail("%s differs between the plain run and mpirun -np 1%s" % (k, diff))
            compared += 1
        snaps = len(P["snapshots"])
        steps = int(P["diagnostics"]["step"][()][-1])
        if case.startswith("channel"):
            # The particle set changed (inflow created particles). The state's length changes too
            # between t = 0.1 and 0.3 (the vectors are made again: 12 N_VMake_MPIPlusX for ARKODE
            # fixed-step to t = 0.3 against 4 to t = 0.1, counted with gdb), not at the snapshots.
            ordered = sorted(P["snapshots"], key=lambda s: (len(s), s))
            first, last = P["snapshots"][ordered[0]], P["snapshots"][ordered[-1]]
            if int(last["boundary"].attrs["next_id"]) <= int(first["boundary"].attrs["next_id"]):
                fail("test bug: no particle was created during the run (next_id %d at the start and the end)"
                     % int(first["boundary"].attrs["next_id"]))
    print("%s %s: %d datasets and attributes (%d snapshots, %d steps) bitwise identical, plain and mpirun -np 1"
          % (case, method, compared, snaps, steps))
    print(err_mpi.strip())


def test_refused_np2(tmp):
    case = os.path.join(SRC, "cases", "shock_tube_2d.toml")
    code, _, err = command(["run", case, "-q", "-o", "first.h5", "--set", "output.times=[0.002]"], tmp)
    if code != 0:
        fail("plain run for the restart file: exit %d: %s" % (code, err))
    before = sorted(os.listdir(tmp))
    commands = {
        "run": ["run", case, "-o", "np2.h5"],
        "run --restart": ["run", case, "-o", "np2.h5", "--restart", "first.h5"],
        "compare": ["compare", "first.h5"],
        "bench rhs": ["bench", "rhs", "--dims", "1"],
        "--version": ["--version"],
    }
    for label, args in commands.items():
        code, out, err = command(args, tmp, ranks=2, timeout=60)
        text = out + err
        if code != 2:
            fail("%s on 2 ranks: exit %d, expected 2: %s" % (label, code, text))
        n = text.count("need domain decomposition")
        if n != 1:
            fail("%s on 2 ranks: the refusal printed %d times, expected once (by rank 0): %s" % (label, n, text))
        if "launched on 2 MPI ranks" not in text or "issue 13" not in text:
            fail("%s on 2 ranks: the message does not say what and why: %s" % (label, text))
        if sorted(os.listdir(tmp)) != before:
            fail("%s on 2 ranks wrote %s" % (label, sorted(set(os.listdir(tmp)) - set(before))))
        print("%s on 2 ranks: exit 2, one message" % label)
    print(err.strip())


if __name__ == "__main__":
    # cli_tests.main runs test_NAME: one bitwise test per case and method.
    tests = dict(globals())
    for c in CASES:
        for m in METHODS:
            tests["test_bitwise_%s_%s" % (c, m)] = (lambda c, m: lambda tmp: bitwise_test(tmp, c, m))(c, m)
    base.main(tests, "sphark-mpi-")
