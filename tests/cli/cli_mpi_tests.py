#!/usr/bin/python3
"""The command under mpirun (issue 13).

    cli_mpi_tests.py SPHARK_EXE SOURCE_DIR TEST_NAME

bitwise_CASE_METHOD (step 1): `mpirun -np 1 sphark run CASE` (the state an MPIPlusX vector over
sphark's own) writes every snapshot and the diagnostics bitwise as the plain `sphark run` (sphark's
vector alone); METHOD is rk2, arkode_fixed, arkode_adaptive or cvode, CASE shock_tube_2d (reduced
end time) or channel_subsonic_2d (inflow and outflow: the vectors are made again as the particle
set changes).

decomposed_CASE_METHOD (step 2, domain decomposition): on 2, 3 and 4 ranks (oversubscribed) every
snapshot is bitwise that of the plain run — rk2 and ARKODE fixed-step, shock_tube_2d,
galactic_disk_2d, sound_wave_1d (a periodic seam between ranks), wall_monaghan_2d and
wall_morris_2d (walls), channel_subsonic_2d (inflow and buffered outflow) and reentry_2d
(re-entry), rk2 on shock_tube_3d —; the diagnostics' times, steps and evaluations are the same and their
totals equal to round-off (summed over ranks in another order). decomposed_shock_tube_2d_adaptive:
adaptive ARKODE and CVODE, whose norms are sums over ranks (and which restart when particles
migrate), agree with the plain run to their tolerance.

failure_np3: a run that blows up (K = 1.9) stops every rank with the plain run's one message and
exit 1, its snapshots (the last accepted state last) bitwise the plain run's.
restart_across_rank_counts: a file written on 3 ranks restarts on 2 and on one process, bitwise
the uninterrupted run (shock_tube_2d; wall_morris_2d, whose walls' ρ and E change owners;
channel_subsonic_2d, whose inflow and buffer particles are in the file's boundary group). rank_killed: rank 1 of 2 killed mid-run: the job ends, the file opens with
every snapshot complete. output_np3: the file every rank writes (parallel HDF5) on 3 ranks: an
existing output and a locked one refused with one message, exit 3, nothing changed; at a size
limit exit 3, one message, the complete snapshots kept and bitwise the plain run's; an output
directory that rank 1 sees differently (its own tmpfs, as a node-local /tmp on a cluster)
refused with one message, exit 3, nothing left. refused_np2: on 2 ranks every command but run, the modern scheme and an
output that cannot be written end with one message, their exit status, no file written, within
a timeout (no rank waits for another).
mpirun is run as root with OMPI_ALLOW_RUN_AS_ROOT(_CONFIRM) and --oversubscribe, as in CI.
Needs Debian's /usr/bin/python3 with h5py and numpy, and Open MPI's mpirun (openmpi-bin).
"""
import os
import re
import shutil
import signal
import subprocess
import sys
import time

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
# mpi_yield_when_idle: a rank waiting in a collective yields its core instead of polling. With
# more ranks than cores (3 and 4 here, or two tests at once) polling ranks starve the ones with
# work: a 4-rank sound_wave_1d took 76-81 s polling and 10-13 s yielding on this 2-core
# machine under load (CI's build beside it), and a 240 s timeout was hit once.
MPI_ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1", OMPI_MCA_mpi_yield_when_idle="1")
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


# Decomposed runs: reduced cases (a few hundred steps; the disk through t = 6.38, about a
# rotation at its edge, so particles cross the cuts and migrate).
# sound_wave_1d: 1D, periodic along the cut axis (the seam between the first and the last rank);
# shock_tube_3d: 3D (60 000 particles, 10 steps).
DECOMPOSED = {
    "shock_tube_2d": ["--set", "output.times=[0.01, 0.03]"],
    "galactic_disk_2d": ["--set", "particles.count=4000", "--set", "output.times=[2.0, 6.38]"],
    "sound_wave_1d": ["--set", "output.times=[2.0, 5.0]"],
    "shock_tube_3d": ["--set", "particles.count=60000", "--set", "output.times=[0.01]"],
    # Monaghan walls at both ends (their particles on every rank, the repulsion (25) on each
    # rank's gas): to t = 0.4 (853 steps).
    "wall_monaghan_2d": ["--set", "output.times=[0.2, 0.4]"],
    # Morris walls at both ends, owned by the first and the last rank (their ρ and E in its
    # state, their mirror values from its gas and the copies, shared with every rank each Rhs):
    # to t = 0.4 (853 steps; the rarefaction has lowered the left wall's densities to 0.92).
    "wall_morris_2d": ["--set", "output.times=[0.2, 0.4]"],
    # Inflow at x = -1 (its zone's particles on the first rank, new ones made there), a buffered
    # outflow at x = 1 (gas becomes buffer particles, which leave) on the last: both change the
    # serial state's order, which the ranks' keys follow (renumbered over all ranks at each
    # event), and the new ids are the serial run's. To t = 1 (half a layer of the lattice
    # enters every 0.01).
    "channel_subsonic_2d": ["--set", "particles.count=2000", "--set", "output.times=[0.5, 1.0]"],
    # Re-entry at both ends: a particle leaving at x = 1 comes back at x = -1 with a new id — from
    # the last rank to the first, across the seam of the search's periodic x axis.
    "reentry_2d": ["--set", "particles.count=2000", "--set", "output.times=[0.5, 1.0]"],
}
DECOMPOSED_METHODS = {"shock_tube_3d": ("rk2",)}
DIAGNOSTICS_EXACT = ("time", "dt", "step")


def decomposed_runs(tmp, case, method, ranks):
    """The plain run and the runs on `ranks` ranks of CASE with METHOD (1 thread each): the files."""
    args = ["run", os.path.join(SRC, "cases", case + ".toml"), "--threads", "1", "-v", "-f"] + DECOMPOSED[case] + METHODS[method]
    code, _, err = command(args + ["-o", "plain.h5"], tmp)
    if code != 0:
        fail("plain run: exit %d: %s" % (code, err))
    files = {}
    for p in ranks:
        out = "np%d.h5" % p
        code, _, err = command(args + ["-o", out], tmp, ranks=p)
        if code != 0:
            fail("mpirun -np %d: exit %d: %s" % (p, code, err))
            continue
        if ("MPI: %d ranks" % p) not in err:
            fail("mpirun -np %d: the run does not say it runs on %d ranks: %s" % (p, p, err))
        if "halo copies received" not in err:
            fail("mpirun -np %d -v: no line on the halo exchange: %s" % (p, err))
        m = re.search(r"migrated in (\d+) steps", err)
        files[p] = (out, int(m.group(1)) if m else -1)
        # The halo is what the neighbours need: rank 0 sends about what it receives (slabs of
        # equal counts; one halo record is (2D + 4) doubles). A span that covers the whole ring
        # of a periodic axis made rank 0 send its every particle to a neighbour holding one just
        # past the seam (reentry_2d: 56 times what it received); 4 leaves room for unequal
        # neighbours.
        h = re.search(r"halo copies received ([0-9.e+]+) and bytes sent ([0-9.e+]+) per Rhs", err)
        dim = 3 if "3d" in case else 1 if "1d" in case else 2
        if h and float(h.group(2)) > 4 * float(h.group(1)) * (2 * dim + 4) * 8:
            fail("np %d: rank 0 sent %s bytes per Rhs for %s halo copies received: more than its neighbours need"
                 % (p, h.group(2), h.group(1)))
        print("np %d: %s" % (p, [l for l in err.splitlines() if "halo copies" in l]))
    return files


def snapshots(path):
    with h5py.File(path, "r") as f:
        return {k: contents(f["snapshots"][k]) for k in f["snapshots"]}, {k: f["diagnostics"][k][()] for k in f["diagnostics"]}


def decomposed_bitwise_test(tmp, case, method):
    files = decomposed_runs(tmp, case, method, [2, 3, 4])
    plain, plain_diag = snapshots(os.path.join(tmp, "plain.h5"))
    for p, (out, migrations) in files.items():
        snaps, diag = snapshots(os.path.join(tmp, out))
        if sorted(snaps) != sorted(plain):
            fail("np %d: snapshots %s, the plain run %s" % (p, sorted(snaps), sorted(plain)))
            continue
        compared = 0
        for k in plain:
            if sorted(plain[k]) != sorted(snaps[k]):
                fail("np %d, snapshot %s: datasets differ: %s" % (p, k, sorted(set(plain[k]) ^ set(snaps[k]))))
                continue
            for name in plain[k]:
                if not same(plain[k][name], snaps[k][name]):
                    fail("np %d, snapshot %s: %s differs from the plain run's" % (p, k, name))
                compared += 1
        for name in DIAGNOSTICS_EXACT:
            if not same(plain_diag[name], diag[name]):
                fail("np %d: diagnostics %s differ from the plain run's" % (p, name))
        # A migration re-initialises the integrator: ARKODE evaluates f(t^n, y^n) once more
        # (its first stage is not taken from the old particle set), rk2 not.
        extra = int(diag["rhs_evals"][-1]) - int(plain_diag["rhs_evals"][-1])
        if not (0 <= extra <= (migrations if method != "rk2" else 0)):
            fail("np %d: %d Rhs evaluations more than the plain run, with %d migrations" % (p, extra, migrations))
        # The totals are sums over the ranks' sums: the serial sum's round-off, not its bits —
        # at most n eps (3e4 x 1.1e-16 ~ 3e-12 for 30 000 particles; 1e-11 allowed) of the sum of
        # the terms' magnitudes: M, E, and for the momentum (whose sum is ~0) Σ m|u| <=
        # sqrt(2 M E) (Cauchy–Schwarz; E = Σ m(½u² + e) >= Σ ½ m u²).
        M, E = np.asarray(plain_diag["mass"], float), np.asarray(plain_diag["energy"], float)
        scales = {"mass": np.max(np.abs(M)), "energy": np.max(np.abs(E)), "momentum": np.max(np.sqrt(2 * M * np.abs(E)))}
        for name, scale in scales.items():
            a, b = np.asarray(plain_diag[name], float), np.asarray(diag[name], float)
            if a.shape != b.shape or np.max(np.abs(a - b)) > 1e-11 * scale:
                fail("np %d: diagnostics %s differ beyond round-off (%g of %g)"
                     % (p, name, np.max(np.abs(a - b)) if a.shape == b.shape else -1, scale))
        steps = int(plain_diag["step"][-1])
        print("%s %s np %d: %d snapshot datasets bitwise the plain run's (%d snapshots, %d steps)"
              % (case, method, p, compared, len(plain), steps))


def test_decomposed_shock_tube_2d_adaptive(tmp):
    # Adaptive ARKODE and CVODE, rtol 1e-4: their error norms are sums over the ranks (another
    # rounding) and a migration restarts their step-size history (CVODE: its order). Measured
    # (issue 13 note): largest field difference 5e-6 (ARKODE) and 3.7e-5 (CVODE) of the field's
    # largest value after two migrations on 2 ranks, ~1e-7 on 3 ranks without; 10 rtol leaves
    # room and still catches a lost halo (a missing neighbour changes densities by ~1e-2).
    rtol = 1e-4
    for method in ("arkode_adaptive", "cvode"):
        files = decomposed_runs(tmp, "shock_tube_2d", method, [2, 3])
        with h5py.File(os.path.join(tmp, "plain.h5"), "r") as P:
            ref = {k: P["snapshots"][k] for k in P["snapshots"]}
            for p, (out, _) in files.items():
                with h5py.File(os.path.join(tmp, out), "r") as M:
                    for k, g in ref.items():
                        h = M["snapshots"][k]
                        if float(g.attrs["time"]) != float(h.attrs["time"]):
                            fail("%s np %d snapshot %s: time %r, the plain run %r" % (method, p, k, h.attrs["time"], g.attrs["time"]))
                        if not np.array_equal(g["id"][()], h["id"][()]):
                            fail("%s np %d snapshot %s: particle ids differ" % (method, p, k))
                            continue
                        worst = 0.0
                        for name in ("position", "velocity", "density", "internal_energy", "pressure"):
                            a, b = g[name][()], h[name][()]
                            worst = max(worst, float(np.max(np.abs(a - b)) / max(np.max(np.abs(a)), 1e-300)))
                        if worst > 10 * rtol:
                            fail("%s np %d snapshot %s: fields differ by %.3g of their largest value (> 10 rtol)" % (method, p, k, worst))
                    print("%s np %d: largest relative difference at the last snapshot %.3g" % (method, p, worst))


def test_failure_np3(tmp):
    # K = 1.9: the run blows up (a density goes negative) on one rank's particle.
    args = ["run", os.path.join(SRC, "cases", "shock_tube_2d.toml"), "--threads", "1", "-q",
            "--set", "integrator.courant=1.9", "--set", "output.times=[0.005, 0.05]"]
    code, _, err = command(args + ["-o", "plain.h5"], tmp)
    if code != 1 or "FAILED" not in err:
        fail("test bug: the plain run with K = 1.9 did not fail (exit %d): %s" % (code, err))
    code, out, err_mpi = command(args + ["-o", "np3.h5"], tmp, ranks=3)
    if code != 1:
        fail("np 3: exit %d, expected 1: %s" % (code, err_mpi))
    lines = [l for l in (out + err_mpi).splitlines() if "FAILED" in l]
    if lines != [l for l in err.splitlines() if "FAILED" in l]:
        fail("np 3: the failure message %s, the plain run's %s (once, the same)" % (lines, err))
    a, _ = snapshots(os.path.join(tmp, "plain.h5"))
    b, _ = snapshots(os.path.join(tmp, "np3.h5"))
    if sorted(a) != sorted(b) or any(not same(a[k][n], b[k][n]) for k in a for n in a[k]):
        fail("np 3: the snapshots of the failed run are not the plain run's")
    print("np 3: %s; %d snapshots bitwise the plain run's" % (lines, len(a)))


def test_restart_across_rank_counts(tmp):
    # A file written on 3 ranks restarts on 2 (and on one process): each continuation's last
    # snapshot is bitwise that of the one uninterrupted plain run (rk2 and ARKODE fixed-step keep
    # no history; the snapshot holds the unwrapped positions of the periodic axis: docs/output.md).
    # wall_morris_2d: the Morris walls' ρ and E (the file's boundary group) go back to the ranks
    # that own them on the new count.
    # channel_subsonic_2d: the inflow zone's and the outflow buffer's particles (the file's boundary
    # group, with their kinds and owners) go back to the ranks whose slabs hold them, the next id
    # with them, and the run goes on creating and removing particles.
    runs = [("shock_tube_2d", "rk2", 0.01, []), ("shock_tube_2d", "arkode_fixed", 0.01, []),
            ("wall_morris_2d", "rk2", 0.1, []), ("channel_subsonic_2d", "rk2", 0.3, ["--set", "particles.count=2000"])]
    for case_name, method, t1, extra in runs:
        case = os.path.join(SRC, "cases", case_name + ".toml")
        base_args = ["run", case, "--threads", "1", "-q", "-f"] + METHODS[method] + extra
        full = ["--set", "output.times=[%r, %r]" % (t1, 2 * t1)]
        for args, ranks in [(base_args + full + ["-o", "full.h5"], None),
                            (base_args + ["--set", "output.times=[%r]" % t1, "-o", "np3.h5"], 3),
                            (base_args + full + ["--restart", "np3.h5", "-o", "np2.h5"], 2),
                            (base_args + full + ["--restart", "np3.h5", "-o", "np1.h5"], None)]:
            code, _, err = command(args, tmp, ranks=ranks)
            if code != 0:
                fail("%s %s %s on %s ranks: exit %d: %s" % (case_name, method, args[-1], ranks or 1, code, err))
        a, _ = snapshots(os.path.join(tmp, "full.h5"))
        last = sorted(a, key=lambda k: (len(k), k))[-1]
        for out in ("np2.h5", "np1.h5"):
            b, _ = snapshots(os.path.join(tmp, out))
            lb = sorted(b, key=lambda k: (len(k), k))[-1]
            if a[last]["@time"] != b[lb]["@time"] or sorted(a[last]) != sorted(b[lb]):
                fail("%s %s %s: last snapshot t = %r, the full run's %r" % (case_name, method, out, b[lb]["@time"], a[last]["@time"]))
                continue
            bad = [n for n in a[last] if not same(a[last][n], b[lb][n])]
            if bad:
                fail("%s %s %s: the last snapshot differs from the uninterrupted run's in %s" % (case_name, method, out, bad))
        print("%s %s: written on 3 ranks, restarted on 2 and on 1: last snapshot (t = %g, %d datasets) bitwise the "
              "uninterrupted run's" % (case_name, method, a[last]["@time"], len(a[last])))


def rank_pid(parent, rank):
    """The pid of rank `rank` among the children of mpirun `parent` (Open MPI sets
    OMPI_COMM_WORLD_RANK in each rank's environment), or None."""
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            with open("/proc/%s/stat" % pid) as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            if ppid != parent:
                continue
            with open("/proc/%s/environ" % pid, "rb") as f:
                env = f.read().split(b"\0")
        except (OSError, ValueError, IndexError):
            continue
        if ("OMPI_COMM_WORLD_RANK=%d" % rank).encode() in env:
            return int(pid)
    return None


def signal_rank_mid_run(tmp, out, sig, what):
    """mpirun -np 2 of shock_tube_2d (3000 particles, a snapshot every 0.01 to t = 50: the run
    cannot end before the signal) into out; once its .xmf lists 3 snapshots, rank 1 alone is
    sent sig. Returns (snapshots listed then, mpirun's exit status, its stderr), or None after
    a fail() (the run ended first, rank 1 not found, or the job not over within 60 s)."""
    xmf = out[:-3] + ".xmf"
    times = "[" + ",".join("%.2f" % (0.01 * k) for k in range(1, 5001)) + "]"
    cmd = [mpirun(), "--oversubscribe", "--bind-to", "none", "-np", "2", SPHARK, "run",
           os.path.join(SRC, "cases", "shock_tube_2d.toml"), "--threads", "1", "-q", "-o", out,
           "--set", "particles.count=3000", "--set", "output.times=" + times]
    p = subprocess.Popen(cmd, cwd=tmp, env=MPI_ENV, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    listed, waited = 0, 0.0
    while listed < 3 and p.poll() is None and waited < 120:
        time.sleep(0.05)
        waited += 0.05
        if os.path.exists(xmf):  # replaced atomically (rename) after each flushed snapshot
            listed = len(base.xmf_grids(xmf))
    if p.poll() is not None or listed < 3:
        fail("the run ended (exit %s) or listed %d snapshots in %g s before rank 1 was %s" %
             (p.poll(), listed, waited, what))
        p.kill()
        return None
    victim = rank_pid(p.pid, 1)
    if victim is None:
        p.kill()
        fail("rank 1 of mpirun %d not found" % p.pid)
        return None
    os.kill(victim, sig)
    try:
        _, err = p.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        p.kill()
        fail("rank 1 %s: the job did not end within 60 s (rank 0 waits for it?)" % what)
        return None
    if p.returncode == 0:
        fail("rank 1 %s: mpirun exit 0" % what)
    return listed, p.returncode, err


def test_rank_killed(tmp):
    # Rank 1 of 2 killed (SIGKILL) in the middle of a run: mpirun ends the job (no rank waits
    # for it forever), and the file rank 0 was writing opens, every snapshot in it complete.
    out = os.path.join(tmp, "killed.h5")
    ran = signal_rank_mid_run(tmp, out, signal.SIGKILL, "killed")
    if ran is None:
        return
    listed, code, _ = ran
    grids = base.xmf_grids(out[:-3] + ".xmf")
    snaps = base.snapshots(out)
    if not len(grids) >= 3 or not len(grids) <= len(snaps) <= len(grids) + 1:
        fail("the .xmf lists %d snapshots, the file has %d" % (len(grids), len(snaps)))
    n = len(snaps[0][2]["density"]) if snaps else 0  # the lattice's count near 3000
    for k, (t, step, d) in enumerate(snaps):
        if abs(t - 0.01 * k) > 1e-12 or len(d["density"]) != n or n < 2000 or not np.all(np.isfinite(d["density"])):
            fail("snapshot %d: t = %g, %d particles" % (k, t, len(d["density"])))
    print("rank 1 killed after %d snapshots listed: mpirun exit %d; the file opens with %d complete snapshots (last t = %g)"
          % (listed, code, len(snaps), snaps[-1][0]))


def test_rank_interrupted(tmp):
    # Rank 1 of 2 sent SIGTERM (a signal to one rank only) in the middle of a run: both ranks
    # stop after the same step (the stop request is a collective maximum), the file ends with
    # that state as a snapshot beside the complete ones before it, rank 0 says so once, and each
    # rank exits 143 (mpirun then reports a failure of its own).
    out = os.path.join(tmp, "stopped.h5")
    ran = signal_rank_mid_run(tmp, out, signal.SIGTERM, "sent SIGTERM")
    if ran is None:
        return
    listed, code, err = ran
    said = [l for l in err.splitlines() if l.startswith("sphark: interrupted (SIGTERM)")]
    if len(said) != 1 or "--restart " + out not in said[0]:
        fail("expected one line 'sphark: interrupted (SIGTERM) ... --restart %s' (rank 0's): %s" % (out, err[-2000:]))
    snaps = base.snapshots(out)
    n = len(snaps[0][2]["density"]) if snaps else 0
    for k, (t, step, d) in enumerate(snaps[:-1]):
        if abs(t - 0.01 * k) > 1e-12 or len(d["density"]) != n or not np.all(np.isfinite(d["density"])):
            fail("snapshot %d: t = %g, %d particles" % (k, t, len(d["density"])))
    t_last = snaps[-1][0] if snaps else -1.0
    if len(snaps) < listed or not (snaps[-2][0] < t_last < snaps[-2][0] + 0.01) or len(snaps[-1][2]["density"]) != n:
        fail("the last snapshot (t = %g) is not the stopped state after t = %g" % (t_last, snaps[-2][0] if len(snaps) > 1 else -1))
    if len(base.xmf_grids(out[:-3] + ".xmf")) != len(snaps):
        fail("the .xmf lists %d snapshots, the file has %d" % (len(base.xmf_grids(out[:-3] + ".xmf")), len(snaps)))
    print("rank 1 sent SIGTERM after %d snapshots listed: mpirun exit %d; %s" % (listed, code, said[0] if said else "?"))


def test_output_np3(tmp):
    # The one file written by every rank (parallel HDF5): its refusals are every rank's, with one
    # message each (exit 3), and what was there stays as it was; at the size limit the file
    # keeps its complete snapshots, bitwise the plain run's.
    case = os.path.join(SRC, "cases", "shock_tube_2d.toml")
    run = ["run", case, "-q", "--threads", "1", "--set", "output.times=[0.002, 0.004]"]
    code, _, err = command(run + ["-o", "plain.h5"], tmp)
    if code != 0:
        fail("plain run: exit %d: %s" % (code, err))
    with open(os.path.join(tmp, "plain.h5"), "rb") as f:
        plain_bytes = f.read()
    # Exists, no -f.
    shutil.copy(os.path.join(tmp, "plain.h5"), os.path.join(tmp, "kept.h5"))
    code, out, err = command(run + ["-o", "kept.h5"], tmp, ranks=3, timeout=60)
    if code != 3 or (out + err).count("already exists") != 1:
        fail("an existing output on 3 ranks: exit %d (expected 3), the refusal not printed once: %s" % (code, out + err))
    with open(os.path.join(tmp, "kept.h5"), "rb") as f:
        if f.read() != plain_bytes:
            fail("the refused run on 3 ranks changed the existing file")
    # Another run holds the lock.
    import fcntl
    with open(os.path.join(tmp, "locked.h5.lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        code, out, err = command(run + ["-o", "locked.h5"], tmp, ranks=3, timeout=60)
    if code != 3 or (out + err).count("another run is writing this output") != 1:
        fail("a locked output on 3 ranks: exit %d (expected 3), the refusal not printed once: %s" % (code, out + err))
    if os.path.exists(os.path.join(tmp, "locked.h5")) or os.path.exists(os.path.join(tmp, "locked.h5.tmp")):
        fail("the refused run on 3 ranks wrote locked.h5")
    # The size limit (RLIMIT_FSIZE on each rank: writes past it fail as on a full disk) lets the
    # first snapshot in and not the second (each ~2.2 MB at 30 000 particles).
    limit = len(plain_bytes) * 2 // 3
    wrap = [sys.executable, "-c", "import os, resource, sys; resource.setrlimit(resource.RLIMIT_FSIZE, (%d, %d)); "
            "os.execv(sys.argv[1], sys.argv[1:])" % (limit, limit)]
    cmd = [mpirun(), "--oversubscribe", "--bind-to", "none", "-np", "3"] + wrap + [SPHARK] + run + ["-o", "full.h5"]
    try:
        p = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True, timeout=TIMEOUT, env=MPI_ENV)
    except subprocess.TimeoutExpired:
        fail("at the size limit on 3 ranks the run did not end within %d s (a rank waits for another?)" % TIMEOUT)
        return
    text = p.stdout + p.stderr
    if p.returncode != 3 or text.count("no space for snapshot") != 1:
        fail("at the size limit on 3 ranks: exit %d (expected 3), 'no space' not printed once: %s" % (p.returncode, text))
    kept = base.snapshots(os.path.join(tmp, "full.h5"))
    whole = base.snapshots(os.path.join(tmp, "plain.h5"))
    if not 1 <= len(kept) < len(whole):
        fail("at the size limit the file keeps %d snapshots of %d" % (len(kept), len(whole)))
    for k, (t, step, d) in enumerate(kept):
        if (t, step) != whole[k][:2] or any(not np.array_equal(d[f], whole[k][2][f]) for f in d):
            fail("snapshot %d written on 3 ranks at the size limit differs from the plain run's" % k)
    # Rank 1 sees another directory at the output's path (its own tmpfs mounted there, in a
    # mount namespace of its own: a node-local /tmp on a cluster): refused before HDF5 creates
    # anything, one message, exit 3, nothing left in rank 0's directory.
    shared = os.path.join(tmp, "shared")
    os.mkdir(shared)
    private = ("import os, subprocess, sys\n"
               "if os.environ.get('OMPI_COMM_WORLD_RANK') == '1':\n"
               "    os.execvp('unshare', ['unshare', '-m', 'sh', '-c', 'mount -t tmpfs none \"$0\" && exec \"$@\"', %r] + sys.argv[1:])\n"
               "os.execv(sys.argv[1], sys.argv[1:])\n" % shared)
    probe = subprocess.run(["unshare", "-m", "true"], capture_output=True)
    if probe.returncode != 0:
        print("a directory rank 1 does not share: not tried (unshare -m not permitted here: %s)" % probe.stderr.strip())
    else:
        cmd = [mpirun(), "--oversubscribe", "--bind-to", "none", "-np", "3", sys.executable, "-c", private, SPHARK] + \
            run + ["-o", os.path.join(shared, "out.h5")]
        try:
            p = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True, timeout=60, env=MPI_ENV)
        except subprocess.TimeoutExpired:
            fail("a directory rank 1 does not share: the run did not end within 60 s (a rank waits for another?)")
            return
        text = p.stdout + p.stderr
        if p.returncode != 3 or text.count("does not see this output as rank 0 does") != 1:
            fail("a directory rank 1 does not share: exit %d (expected 3), the refusal not printed once: %s"
                 % (p.returncode, text))
        if os.listdir(shared):
            fail("a directory rank 1 does not share: the refused run left %s" % os.listdir(shared))
        print("a directory rank 1 does not share (its own tmpfs there): exit 3, one message, nothing left")
    print("3 ranks: an existing output and a locked one refused (exit 3, one message, nothing changed); "
          "at a size limit of %d B exit 3, one message, the file keeps %d complete snapshots of %d, bitwise"
          % (limit, len(kept), len(whole)))


def test_refused_np2(tmp):
    case = os.path.join(SRC, "cases", "shock_tube_2d.toml")
    code, _, err = command(["run", case, "-q", "-o", "first.h5", "--set", "output.times=[0.002]"], tmp)
    if code != 0:
        fail("plain run for the restart file: exit %d: %s" % (code, err))
    before = sorted(os.listdir(tmp))
    commands = {
        "compare": (["compare", "first.h5"], 2, "only `sphark run` is domain-decomposed"),
        "bench rhs": (["bench", "rhs", "--dims", "1"], 2, "only `sphark run` is domain-decomposed"),
        "--version": (["--version"], 2, "only `sphark run` is domain-decomposed"),
        "run sph.scheme=modern": (["run", case, "-o", "np2.h5", "--set", "sph.scheme=modern"], 2,
                                  "take the paper's scheme only so far"),
        "run -o /nonexistent/x.h5": (["run", case, "-o", "/nonexistent/dir/x.h5"], 3, "does not exist"),
    }
    for label, (args, status, text_expected) in commands.items():
        code, out, err = command(args, tmp, ranks=2, timeout=60)
        text = out + err
        if code != status:
            fail("%s on 2 ranks: exit %d, expected %d: %s" % (label, code, status, text))
        n = text.count(text_expected)
        if n != 1:
            fail("%s on 2 ranks: %r printed %d times, expected once (by rank 0): %s" % (label, text_expected, n, text))
        if "issue 13" not in text and status == 2:
            fail("%s on 2 ranks: the message does not say what is missing (issue 13): %s" % (label, text))
        if sorted(os.listdir(tmp)) != before:
            fail("%s on 2 ranks wrote %s" % (label, sorted(set(os.listdir(tmp)) - set(before))))
        print("%s on 2 ranks: exit %d, one message" % (label, status))


if __name__ == "__main__":
    # cli_tests.main runs test_NAME: one bitwise test per case and method.
    tests = dict(globals())
    for c in CASES:
        for m in METHODS:
            tests["test_bitwise_%s_%s" % (c, m)] = (lambda c, m: lambda tmp: bitwise_test(tmp, c, m))(c, m)
    for c in DECOMPOSED:
        for m in DECOMPOSED_METHODS.get(c, ("rk2", "arkode_fixed")):
            tests["test_decomposed_%s_%s" % (c, m)] = (lambda c, m: lambda tmp: decomposed_bitwise_test(tmp, c, m))(c, m)
    base.main(tests, "sphark-mpi-")
