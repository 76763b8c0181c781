#!/usr/bin/python3
"""Tests of the `sphark run` command as a user meets it (issue 7): bad case files, existing
and unwritable outputs, a run killed with SIGKILL, a run stopped by SIGTERM or SIGINT, restart,
blow-ups, logs.

    cli_tests.py SPHARK_EXE SOURCE_DIR TEST_NAME

Each test works in a fresh temporary directory and fails with a message (exit 1). With
SPHARK_CLI_KEEP_GOING set in the environment a failure does not stop the test: it goes on,
reports every failure (and any exception that follows from one) at the end and still exits 1;
PASS is printed only by a test without failures.
Needs Debian's /usr/bin/python3 with h5py and numpy.
"""
import fcntl
import os
import re
import signal
import subprocess
import sys
import tempfile
import traceback
import xml.etree.ElementTree as ET

import h5py
import numpy as np

SPHARK, SRC, NAME = sys.argv[1], sys.argv[2], sys.argv[3]
CASE = os.path.join(SRC, "cases", "shock_tube_1d.toml")
SMALL = ["--set", "particles.count=200"]
FIELDS = ["position", "velocity", "density", "internal_energy", "pressure", "mass", "id"]


KEEP_GOING = bool(os.environ.get("SPHARK_CLI_KEEP_GOING"))
FAILURES = []  # every fail() message, in order (the summary of a keep-going run)


def fail(msg):
    print("FAIL: " + msg, flush=True)
    FAILURES.append(msg)
    if not KEEP_GOING:
        sys.exit(1)


def run(args, cwd, timeout=240, env=None):
    p = subprocess.run([SPHARK, "run"] + args, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
    return p.returncode, p.stdout, p.stderr


def snapshots(path):
    """[(time, step, {field: array})] in write order."""
    out = []
    with h5py.File(path, "r") as f:
        for name in sorted(f["snapshots"], key=lambda s: (len(s), s)):
            g = f["snapshots"][name]
            out.append((float(g.attrs["time"]), int(g.attrs["step"]), {k: g[k][()] for k in FIELDS}))
    return out


def case_text(edit=None):
    text = open(CASE).read()
    if edit:
        old, new = edit
        if old not in text:
            fail("test bug: %r not in the case file" % old)
        text = text.replace(old, new, 1)
    return text


# ----------------------------------------------------------------------------------------
def test_bad_inputs(tmp):
    """Every class of bad case: exit 2, no output file, the message names the key (and more)."""
    # (label, edit of shock_tube_1d.toml or None, overrides, strings the message must hold)
    bad = [
        ("unknown top-level key", ("\ngamma = ", "\ngama = 1.4\ngamma = "), [], ["gama", "gamma"]),
        ("unknown key in a table", ("count = 1000", "cuont = 1000\ncount = 1000"), [], ["cuont", "particles.count"]),
        ("unknown table", ("[viscosity]", "[viscosty]"), [], ["viscosty"]),
        ("TOML syntax error", ("dimension = 1", "dimension = = 1"), [], ["bad.toml"]),
        ("wrong type: string for number", ("gamma = 1.6666666666666667", 'gamma = "five thirds"'), [], ["gamma"]),
        ("wrong type: float for integer", ("count = 1000", "count = 10.5"), [], ["particles.count"]),
        ("gamma = 1", None, ["gamma=1.0"], ["gamma", "1"]),
        ("gamma < 1", None, ["gamma=0.5"], ["gamma", "0.5"]),
        ("h_factor = 0", None, ["particles.h_factor=0"], ["h_factor", "0"]),
        ("h_factor < 0", None, ["particles.h_factor=-1.3"], ["h_factor", "-1.3"]),
        ("courant = 0", None, ["integrator.courant=0"], ["courant"]),
        ("courant < 0", None, ["integrator.courant=-0.3"], ["courant", "-0.3"]),
        ("zero density", None, ["regions.0.density=0"], ["density"]),
        ("negative density", None, ["regions.1.density=-1"], ["density", "-1"]),
        ("negative pressure", None, ["regions.1.pressure=-0.1"], ["pressure", "-0.1"]),
        ("region outside the domain", None, ["regions.1.max=[1.5]"], ["regions", "max", "1.5"]),
        ("overlapping regions", None, ["regions.0.max=[0.5]"], ["regions", "overlap"]),
        ("unknown integrator", None, ["integrator.method=rk4"], ["integrator.method", "rk4", "rk2", "arkode"]),
        ("unknown table", None, ["integrator.method=arkode", "integrator.table=RK45"], ["integrator.table", "RK45"]),
        ("unknown step mode", None, ["integrator.method=arkode", "integrator.mode=variable"], ["integrator.mode", "variable"]),
        ("zero particles", None, ["particles.count=0"], ["particles.count", "0"]),
        ("bad dimension", None, ["dimension=4"], ["dimension", "4"]),
        ("bad boundary kind", None, ["boundary.x=reflecting"], ["boundary", "reflecting"]),
        ("output times not increasing", None, ["output.times=[0.2, 0.1]"], ["output.times"]),
        ("negative output time", None, ["output.times=[-0.1]"], ["output.times"]),
        ("override of an unknown key", None, ["particles.cuont=200"], ["particles.cuont", "particles.count"]),
        ("override without =", None, ["particles.count"], ["particles.count"]),
        ("domain min >= max", None, ["domain.max=[-1.0]"], ["domain"]),
        ("missing required key", ("count = 1000", ""), [], ["particles.count"]),
        ("missing case file", "MISSING", [], ["no_such_case.toml"]),
        # Derived quantities (setup.hpp plan_setup): accepted keys whose set-up or run cannot
        # give an answer. ("CASE", name) runs cases/name instead of shock_tube_1d.toml.
        ("region without particles", None, ["regions.1.density=1e-6"],
         ["regions.1 (right)", "no particle", "regions.0 (left) 1000", "regions.1 (right) 0", "particles.count"]),
        ("2D region without particles", ("CASE", "shock_tube_2d.toml"), ["regions.1.density=1e-6", "particles.count=2000"],
         ["regions.1", "less than half a particle along axis", "particles.count"]),
        ("both pressures 0", None, ["regions.0.pressure=0", "regions.1.pressure=0"],
         ["regions.0.pressure, regions.1.pressure = 0", "unbounded"]),
        ("count 1e12", None, ["particles.count=1000000000000"], ["particles.count = 1e+12", "bytes", "MemAvailable"]),
        ("count 2^63-1", None, ["particles.count=9223372036854775807"], ["particles.count = 9.223e+18", "MemAvailable"]),
        ("count 2^62 in 2D", ("CASE", "shock_tube_2d.toml"), ["particles.count=4611686018427387904"],
         ["particles.count = 4.612e+18", "MemAvailable"]),
        ("disk count 1e12", ("CASE", "galactic_disk_2d.toml"), ["particles.count=1000000000000"],
         ["particles.count = 1e+12", "MemAvailable"]),
        ("domain width overflows", None, ["domain.min=[-1e308]", "domain.max=[1e308]"],
         ["domain.max, domain.min", "axis x", "overflows"]),
        ("disk edge density underflows", ("CASE", "galactic_disk_2d.toml"), ["disk.radius=1000.0"],
         ["disk.radius = 1000", "underflows"]),
        ("h_factor = 1e-320", None, ["particles.h_factor=1e-320"], ["particles.h_factor = 1e-320", "normal"]),
        ("support misses neighbours", None, ["particles.h_factor=0.4"], ["particles.h_factor = 0.4", "must be > 0.5"]),
        ("h_factor = 1e6", ("CASE", "channel_1d.toml"), ["particles.h_factor=1e6"],
         ["particles.h_factor = 1e+06", "neighbours", "more than 1e+05"]),
        ("courant = 1e-320", None, ["integrator.courant=1e-320"], ["integrator.courant = 1e-320", "integrator.max_steps"]),
        ("alpha = 1e308", None, ["viscosity.alpha=1e308"], ["integrator.max_steps", "viscosity.alpha = 1e+308"]),
        ("external.uniform = 1e308", None, ["external.uniform=[1e308]"],
         ["integrator.max_steps", "|external.uniform| = 1e+308"]),
        ("end time 1e308", None, ["output.times=[0.01, 1e308]"], ["integrator.max_steps", "t = 1e+308", "output.times"]),
        ("max_steps below the estimate", None, ["integrator.max_steps=10"],
         ["integrator.max_steps = 10:", "raise integrator.max_steps"]),
        ("disk max_steps below the estimate", ("CASE", "galactic_disk_2d.toml"), ["integrator.max_steps=10"],
         ["integrator.max_steps = 10:"]),
        # A raw region step the paper scheme cannot start from (setup.hpp check_consistent_start).
        ("Toro 1 raw step", ("CASE", "toro_1.toml"), [],
         ["bad.toml:44: regions.1.density = 0.125:", "ratio 8", "particles.smooth_interfaces = true",
          'sph.scheme = "modern"']),
        ("Toro 3 raw step", ("CASE", "toro_3.toml"), [],
         ["bad.toml:46: regions.1.pressure = 0.01:", "ratio 1e+05", "particles.smooth_interfaces = true"]),
        ("Toro 4 raw step", ("CASE", "toro_4.toml"), [], ["bad.toml:46: regions.1.pressure = 100.0:", "ratio 1e+04"]),
        ("2D raw density step", ("CASE", "shock_tube_2d.toml"), ["regions.1.density=0.125"],
         ["bad.toml (override): regions.1.density = 0.125:", "ratio 8", "particles.smooth_interfaces = true"]),
    ]
    out = os.path.join(tmp, "out.h5")
    messages = []
    for label, edit, sets, needles in bad:
        for f in (out, os.path.join(tmp, "out.xmf")):  # a keep-going run: each row starts clean
            if os.path.exists(f):
                os.remove(f)
        path = os.path.join(tmp, "bad.toml")
        if edit == "MISSING":
            path = os.path.join(tmp, "no_such_case.toml")
        elif edit and edit[0] == "CASE":
            with open(path, "w") as f:
                f.write(open(os.path.join(SRC, "cases", edit[1])).read())
        else:
            with open(path, "w") as f:
                f.write(case_text(edit))
        args = [path, "-o", out]
        for s in sets:
            args += ["--set", s]
        try:
            # A refusal is immediate; a set-up that spins or a run without end is a failure.
            code, _, err = run(args, tmp, timeout=60)
        except subprocess.TimeoutExpired:
            fail("%s: no answer within 60 s (expected exit 2 at once)" % label)
            continue
        msg = err.strip()
        messages.append((label, code, msg))
        if code != 2:
            fail("%s: exit status %d, expected 2; stderr: %s" % (label, code, msg))
        if os.path.exists(out) or os.path.exists(os.path.join(tmp, "out.xmf")):
            fail("%s: an output file was created" % label)
        for n in needles:
            if n not in msg:
                fail("%s: message lacks %r: %s" % (label, n, msg))
    for label, code, msg in messages:
        print("%-28s exit %d  %s" % (label, code, msg))
    print("%d bad inputs: exit 2, no output, message names the key" % len(bad))


def test_overwrite(tmp):
    out = "st.h5"
    code, _, err = run([CASE, "-q", "-o", out] + SMALL + ["--set", "output.times=[0.01]"], tmp)
    if code != 0:
        fail("first run: exit %d: %s" % (code, err))
    before = os.stat(os.path.join(tmp, out)).st_mtime_ns
    code, _, err = run([CASE, "-q", "-o", out] + SMALL + ["--set", "output.times=[0.01]"], tmp)
    if code != 3 or "already exists" not in err or out not in err:
        fail("second run without --force: exit %d (expected 3), stderr: %s" % (code, err))
    if os.stat(os.path.join(tmp, out)).st_mtime_ns != before:
        fail("the existing output was modified")
    print("without --force: exit 3:", err.strip())
    code, _, err = run([CASE, "-q", "-o", out, "--force"] + SMALL + ["--set", "output.times=[0.02]"], tmp)
    if code != 0:
        fail("--force: exit %d: %s" % (code, err))
    snaps = snapshots(os.path.join(tmp, out))
    if [s[0] for s in snaps] != [0.0, 0.02]:
        fail("--force did not replace the file: times %s" % [s[0] for s in snaps])
    print("with --force: exit 0, file replaced")


def run_reading_stderr(args, cwd, stop):
    """Runs `sphark run ARGS` and reads its stderr line by line; at the first line for which
    stop(line) is true the run is killed (SIGKILL). Returns (exit status, or None if killed,
    stderr lines read). No clock: only what the run writes decides."""
    p = subprocess.Popen([SPHARK, "run"] + args, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         text=True)
    lines = []
    for line in p.stderr:
        lines.append(line)
        if stop(line):
            p.kill()
            p.wait()
            p.stderr.close()
            return None, lines
    p.wait()
    p.stderr.close()
    return p.returncode, lines


def is_step_line(line):
    return line.startswith("step ")  # --verbose: "step N t = ... dt = ..." after every step


def tree(top):
    """{relative path: (is a directory, size)} of everything below top."""
    out = {}
    for root, dirs, files in os.walk(top):
        for name in dirs + files:
            path = os.path.join(root, name)
            out[os.path.relpath(path, top)] = (os.path.isdir(path), os.path.getsize(path))
    return out


def test_unwritable_output(tmp):
    # A directory that does not exist, and a path below a regular file: both must fail before
    # the first step (a long run must not be lost at its end): exit 3, the message names the
    # path, nothing is created. "Before the first step" is observed, not timed: with --verbose
    # the run writes a line after every step, and the run is killed at the first such line
    # (which fails the test). The run goes to t = 10 (thousands of steps), so a run that did
    # not check its output first could not pass by finishing: any run that steps is caught at
    # its first step line, long before it could end.
    blocker = os.path.join(tmp, "file")
    open(blocker, "w").close()
    args = ["-v"] + SMALL + ["--set", "output.times=[10.0]"]
    # The same run with a writable output does log its steps (so the check below can fail).
    code, lines = run_reading_stderr([CASE, "-o", os.path.join(tmp, "ok.h5")] + args, tmp, is_step_line)
    if code is not None or not is_step_line(lines[-1]):
        fail("control run (writable output): no step line before it ended with exit %s: %s" % (code, "".join(lines)))
    print("control: with a writable output the run logs %r" % lines[-1].strip())
    before = tree(tmp)
    for out in [os.path.join(tmp, "no", "such", "dir", "x.h5"), os.path.join(blocker, "x.h5")]:
        code, lines = run_reading_stderr([CASE, "-o", out] + args, tmp, is_step_line)
        err = "".join(lines)
        if code is None:
            fail("%s: the run took a step instead of failing first: %s" % (out, err))
            continue
        if code != 3 or out not in err:
            fail("%s: exit %d (expected 3), stderr: %s" % (out, code, err))
        if any(is_step_line(l) for l in lines):
            fail("%s: steps logged before the failure: %s" % (out, err))
        if tree(tmp) != before:
            fail("%s: files created or changed: %s -> %s" % (out, before, tree(tmp)))
        print("%s: exit 3 before any step, nothing created: %s" % (out, err.strip().splitlines()[-1]))
def xmf_grids(path):
    """The Uniform grids of an .xmf: [(name, time, step, [(DataItem Dimensions, "file:/path")])]."""
    root = ET.parse(path).getroot()
    grids = []
    for g in root.iter("Grid"):
        if g.get("GridType") != "Uniform":
            continue
        step = [i.get("Value") for i in g.iter("Information") if i.get("Name") == "step"]
        items = [(d.get("Dimensions"), d.text.strip()) for d in g.iter("DataItem")]
        grids.append((g.get("Name"), float(g.find("Time").get("Value")), int(step[0]), items))
    return grids


def test_sigkill(tmp):
    out = os.path.join(tmp, "killed.h5")
    xmf = out[:-3] + ".xmf"
    # Why the run cannot end before the kill (no clock involved): the run's stderr is a pipe
    # of a known capacity, filled by --verbose with a line (>= MIN_LINE bytes) after every
    # step, and each snapshot follows a step. The test reads that pipe in CHUNK-byte reads and
    # looks at the .xmf after each read; once it lists >= 5 snapshots it reads no more and
    # kills. At the look before the last read fewer than 5 were listed, so at most 5 were
    # written (one may be flushed but not yet listed); after it the run can write at most
    # CHUNK + capacity bytes, i.e. that many / MIN_LINE more steps and snapshots (+ the one
    # whose line blocks), before a write to the full pipe blocks it. The schedule has more
    # output times than that bound, so the run is alive (running or blocked) when killed.
    MIN_LINE, CHUNK = len("step 1 t = 0 dt = 0\n"), 4096
    r, w = os.pipe()
    try:
        fcntl.fcntl(w, fcntl.F_SETPIPE_SZ, 4096)  # Linux: the smallest pipe (one page)
    except (AttributeError, OSError):
        pass  # the default capacity, read back below
    capacity = fcntl.fcntl(w, fcntl.F_GETPIPE_SZ) if hasattr(fcntl, "F_GETPIPE_SZ") else 1 << 16
    most_written = 5 + (CHUNK + capacity) // MIN_LINE + 1
    count = max(2000, most_written + 1)  # output times t = 0.002 k, k = 1 .. count
    times = "[" + ",".join("%.3f" % (0.002 * k) for k in range(1, count + 1)) + "]"
    p = subprocess.Popen([SPHARK, "run", CASE, "-v", "-o", out] + SMALL + ["--set", "output.times=" + times],
                         stdout=subprocess.DEVNULL, stderr=w)
    os.close(w)
    listed = 0
    while listed < 5:
        if not os.read(r, CHUNK):
            p.wait()
            fail("the run ended (exit %s) before it was killed, with %d snapshots listed" % (p.returncode, listed))
            break
        if os.path.exists(xmf):  # replaced atomically (rename) after each flushed snapshot
            listed = len(xmf_grids(xmf))
    p.send_signal(signal.SIGKILL)
    p.wait()
    os.close(r)
    if p.returncode != -signal.SIGKILL:
        fail("child not killed by SIGKILL: %s" % p.returncode)
    grids = xmf_grids(xmf)
    # Every snapshot in the file (the .xmf's and at most one flushed after its last rewrite)
    # reads back whole, without h5clear.
    snaps = snapshots(out)
    n = int(SMALL[1].split("=")[1])
    if not len(grids) <= len(snaps) <= min(len(grids) + 1, most_written):
        fail("the .xmf lists %d snapshots, the file has %d (at most %d can be written)" %
             (len(grids), len(snaps), most_written))
    for k, (t, step, d) in enumerate(snaps):
        if abs(t - 0.002 * k) > 1e-12 or len(d["density"]) != n or not np.all(np.isfinite(d["density"])):
            fail("snapshot %d: t = %g, %d particles" % (k, t, len(d["density"])))
    # Each snapshot the .xmf lists is in the file as the .xmf describes it: its group with
    # that time and step, and every dataset it names, with the dimensions it gives.
    base = os.path.basename(out)
    with h5py.File(out, "r") as f:
        for name, t, step, items in grids:
            g = f["snapshots"].get(name)
            if g is None or float(g.attrs["time"]) != t or int(g.attrs["step"]) != step:
                fail(".xmf grid %s (t = %r, step %d) is not in the file as such" % (name, t, step))
                continue
            for dims, ref in items:
                h5name, _, dset = ref.partition(":")
                shape = tuple(int(x) for x in dims.split())
                if h5name != base or dset not in f or f[dset].shape != shape:
                    fail(".xmf grid %s: %s (%s) is not in the file with that shape" % (name, ref, dims))
                else:
                    f[dset][()]  # and reads
        k = len(f["diagnostics/time"])
        last = snaps[-1][1]
        if k < last:
            fail("diagnostics: %d rows, last snapshot at step %d" % (k, last))
    print("killed with %d snapshots listed in the .xmf (%d in the file, at most %d writable; pipe %d bytes), "
          "last at t = %g step %d; %d diagnostics rows" %
          (len(grids), len(snaps), most_written, capacity, snaps[-1][0], snaps[-1][1], k))


def interrupted_run(tmp, out, sig, steps_first):
    """`sphark run CASE -v -o OUT` (to t = 10, far beyond where it is stopped) sent SIG once its
    stderr has shown steps_first step lines. No clock: after the signal the run ends its step
    and stops; it cannot run away meanwhile, for its stderr, read here line by line, is a pipe.
    Returns (exit status, the last step line's t before the message, stderr lines)."""
    p = subprocess.Popen([SPHARK, "run", CASE, "-v", "-o", out] + SMALL + ["--set", "output.times=[10.0]"], cwd=tmp,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    lines, steps, last_t = [], 0, None
    for line in p.stderr:
        lines.append(line)
        if is_step_line(line):
            steps += 1
            last_t = float(line.split()[4])
            if steps == steps_first:
                p.send_signal(sig)
    p.wait()
    p.stderr.close()
    return p.returncode, last_t, lines


def test_interrupt(tmp):
    """SIGTERM (a batch system's time limit) or SIGINT (Ctrl-C) stops a run after its current
    step with exit 128 + the signal: the state that step reached is the file's last snapshot,
    the message says so and how to go on, no lock or temporary is left, and the run continued
    from it with --restart ends bitwise where the uninterrupted run ends (rk2)."""
    for sig, name, steps_first in [(signal.SIGINT, "SIGINT", 5), (signal.SIGTERM, "SIGTERM", 40)]:
        out = os.path.join(tmp, "stopped_%s.h5" % name)
        code, last_t, lines = interrupted_run(tmp, out, sig, steps_first)
        err = "".join(lines)
        if code != 128 + sig:
            fail("%s: exit %s, expected %d: %s" % (name, code, 128 + sig, err[-2000:]))
        message = [l for l in lines if l.startswith("sphark: interrupted")]
        if len(message) != 1 or "(%s)" % name not in message[0] or "--restart " + out not in message[0]:
            fail("%s: expected one line 'sphark: interrupted (%s) ... --restart %s': %s" % (name, name, out, err[-2000:]))
        snaps = snapshots(out)
        times = [t for t, _, _ in snaps]
        # The last step line printed is that of the step after which the request was seen
        # (printed with 6 digits).
        if len(times) != 2 or times[0] != 0.0 or last_t is None or abs(times[1] - last_t) > 1e-5 * last_t:
            fail("%s: snapshot times %s, expected [0, the last step's t = %s]" % (name, times, last_t))
        if snaps[-1][1] < steps_first:
            fail("%s: the last snapshot is of step %d, the signal came after step %d" % (name, snaps[-1][1], steps_first))
        if len(xmf_grids(out[:-3] + ".xmf")) != 2:
            fail("%s: the .xmf does not list both snapshots" % name)
        left = sorted(f for f in os.listdir(tmp) if f.startswith(os.path.basename(out)[:-3]))
        if left != [os.path.basename(out), os.path.basename(out)[:-3] + ".xmf"]:
            fail("%s: files left beside the output: %s" % (name, left))
        print("%s after step %d: exit %d, %s" % (name, steps_first, code, message[0].strip() if message else "?"))
    # Continued from the SIGTERM one's last snapshot to t_end, against a run that never stopped.
    t_stop = times[-1]
    t_end = "output.times=[%.3f]" % (t_stop + 0.02)
    code, _, err = run([CASE, "-q", "-o", "full.h5"] + SMALL + ["--set", t_end], tmp)
    if code != 0:
        fail("uninterrupted run: exit %d: %s" % (code, err))
    code, _, err = run([CASE, "-q", "-o", "resumed.h5", "--restart", out] + SMALL + ["--set", t_end], tmp)
    if code != 0:
        fail("run resumed from the interrupted one: exit %d: %s" % (code, err))
    full, resumed = snapshots(os.path.join(tmp, "full.h5"))[-1], snapshots(os.path.join(tmp, "resumed.h5"))[-1]
    if full[0] != resumed[0] or full[1] != resumed[1]:
        fail("resumed run ends at t = %g step %d, the uninterrupted one at t = %g step %d" %
             (resumed[0], resumed[1], full[0], full[1]))
    for k in FIELDS:
        if full[2][k].tobytes() != resumed[2][k].tobytes():
            fail("resumed run: %s differs from the uninterrupted run at t = %g" % (k, full[0]))
    print("stopped at t = %.6g and resumed: t = %g, step %d, bitwise the uninterrupted run's" % (t_stop, full[0], full[1]))


def caught_signals(pid):
    """The signals process pid has handlers for (/proc/PID/status SigCgt), or None once it is gone."""
    try:
        with open("/proc/%d/status" % pid) as f:
            for line in f:
                if line.startswith("SigCgt:"):
                    mask = int(line.split()[1], 16)
                    return {s for s in range(1, 64) if mask >> (s - 1) & 1}
    except OSError:
        return None
    return set()


def test_interrupt_in_setup(tmp):
    """SIGTERM during the set-up (10^6 particles: ~0.4 s here) stops the run before its first
    snapshot: exit 143, one line saying nothing was written, the old output (-f) byte-identical,
    no lock or temporary left. The signal is sent as soon as the handler is in place (seen in
    /proc), long before the set-up ends; if the run got past it anyway, the test says so."""
    out = os.path.join(tmp, "old.h5")
    code, _, err = run([CASE, "-q", "-o", out] + SMALL + ["--set", "output.times=[0.01]"], tmp)
    if code != 0:
        fail("the first run: exit %d: %s" % (code, err))
    before = {f: open(os.path.join(tmp, f), "rb").read() for f in os.listdir(tmp)}
    big = os.path.join(SRC, "cases", "shock_tube_2d.toml")
    p = subprocess.Popen([SPHARK, "run", big, "-f", "-o", out, "--threads", "1", "--set", "particles.count=1000000"],
                         cwd=tmp, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    while True:
        caught = caught_signals(p.pid)
        if caught is None or signal.SIGTERM in caught:
            break
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=240)
    if p.returncode != 128 + signal.SIGTERM:
        fail("SIGTERM in the set-up: exit %s, expected 143: %s" % (p.returncode, err))
    said = [l for l in err.splitlines() if l.startswith("sphark: interrupted (SIGTERM)")]
    if len(said) != 1:
        fail("SIGTERM in the set-up: expected one 'sphark: interrupted (SIGTERM)' line: %s" % err)
    elif "before the first step; nothing written" not in said[0]:
        fail("the set-up ended before the signal came (the machine too loaded for this test?): %s" % said[0])
    after = {f: open(os.path.join(tmp, f), "rb").read() for f in os.listdir(tmp)}
    if after != before:
        fail("SIGTERM in the set-up changed the directory: %s -> %s" % (sorted(before), sorted(after)))
    print("SIGTERM in the set-up: exit 143, %s; the old output byte-identical, nothing left beside it"
          % (said[0].strip() if said else "?"))


def restart_test(tmp, sets, bitwise):
    times = ["--set", "output.times=[0.05, 0.1, 0.15]"]
    code, _, err = run([CASE, "-q", "-o", "full.h5"] + SMALL + sets + times, tmp)
    if code != 0:
        fail("uninterrupted run: exit %d: %s" % (code, err))
    # The "interrupted" run: the same case stopped at t = 0.05 ...
    code, _, err = run([CASE, "-q", "-o", "first.h5"] + SMALL + sets + ["--set", "output.times=[0.05]"], tmp)
    if code != 0:
        fail("first part: exit %d: %s" % (code, err))
    # ... and continued from its last snapshot with the full schedule, and from snapshot 0.
    code, _, err = run([CASE, "-o", "second.h5", "--restart", "first.h5"] + SMALL + sets + times, tmp)
    if code != 0:
        fail("restart: exit %d: %s" % (code, err))
    print(err.strip())
    code, _, err = run([CASE, "-q", "-o", "from0.h5", "--restart", "first.h5", "--restart-snapshot", "0"] + SMALL +
                       sets + times, tmp)
    if code != 0:
        fail("restart from snapshot 0: exit %d: %s" % (code, err))
    full = {t: (s, d) for t, s, d in snapshots(os.path.join(tmp, "full.h5"))}
    worst = 0.0
    # From snapshot 0 (t = 0) even the adaptive integrator starts exactly as the uninterrupted
    # run did (a new ERKStep on the same state at the same time): bitwise in every mode.
    for name, expect_times, exact in [("second.h5", [0.05, 0.1, 0.15], bitwise),
                                      ("from0.h5", [0.0, 0.05, 0.1, 0.15], True)]:
        got = snapshots(os.path.join(tmp, name))
        if [g[0] for g in got] != expect_times:
            fail("%s: snapshot times %s, expected %s" % (name, [g[0] for g in got], expect_times))
        for t, step, d in got:
            fstep, fd = full[t]
            if step != fstep:
                fail("%s t = %g: step %d, uninterrupted %d" % (name, t, step, fstep))
            for k in FIELDS:
                if exact:
                    if d[k].tobytes() != fd[k].tobytes():
                        fail("%s t = %g: %s differs from the uninterrupted run (max %g)" %
                             (name, t, k, np.max(np.abs(d[k] - fd[k]))))
                else:
                    scale = max(np.max(np.abs(fd[k])), 1e-300)
                    worst = max(worst, float(np.max(np.abs(d[k] - fd[k])) / scale))
    with h5py.File(os.path.join(tmp, "second.h5"), "r") as a, h5py.File(os.path.join(tmp, "full.h5"), "r") as b:
        sa, sb = a["diagnostics/step"][()], b["diagnostics/step"][()]
        if bitwise and not np.array_equal(sa, sb[len(sb) - len(sa):]):
            fail("diagnostics steps differ")
        # Work, not state: a new ERKStep makes one set-up evaluation more than a continued one.
        ea, eb = a["diagnostics/rhs_evals"][()], b["diagnostics/rhs_evals"][()]
        extra = np.unique(ea - eb[len(eb) - len(ea):])
        if bitwise and not (len(extra) == 1 and extra[0] in (0, 1)):
            fail("diagnostics rhs_evals differ: %s vs %s" % (ea[:3], eb[len(eb) - len(ea):][:3]))
        print("Rhs evaluations of the restarted run minus the uninterrupted one: %s" % extra)
    # The physics must be that of the stored case: a different gamma is refused (exit 2).
    code, _, err = run([CASE, "-q", "-o", "bad.h5", "--restart", "first.h5", "--set", "gamma=1.4"] + SMALL + times, tmp)
    if code != 2 or "gamma" not in err or os.path.exists(os.path.join(tmp, "bad.h5")):
        fail("restart with another gamma: exit %d: %s" % (code, err))
    code, _, err = run([CASE, "-q", "-o", "bad.h5", "--restart", "first.h5", "--restart-snapshot", "7"] + SMALL + times, tmp)
    if code != 2 or "--restart-snapshot 7" not in err:
        fail("restart from a missing snapshot: exit %d: %s" % (code, err))
    code, _, err = run([CASE, "-q", "-o", "first.h5", "-f", "--restart", "first.h5"] + SMALL + times, tmp)
    if code != 2 or "another file" not in err:
        fail("restart into its own file: exit %d: %s" % (code, err))
    if bitwise:
        print("restart: every snapshot, step and diagnostics row bitwise identical to the uninterrupted run")
    else:
        # Continued at t = 0.05, the adaptive run is not bitwise: the new ERKStep estimates its
        # first step afresh, where the uninterrupted one continues its step-size history, so
        # the two take different steps until the next output time (the step counts still
        # agree). Measured (200 particles, BS 4-2-3, rtol 1e-4): 1.356e-5 (velocity at
        # t = 0.1; 4.7e-6 at t = 0.15), the same to 4 digits with the AVX2 and the baseline
        # Rhs (SPHARK_KERNEL=baseline) and with 1 and 2 threads: round-off does not set it,
        # the steps do. Bound: 3x the measured figure, room for another SUNDIALS release's
        # first-step estimate and controller (6.7.0 moved them to SUNAdaptController) to choose
        # different steps; it was 1e-2, 700x above what a correct restart gives.
        print("adaptive restart: largest relative difference to the uninterrupted run %.4g "
              "(bitwise from snapshot 0)" % worst)
        if worst > 3 * 1.356e-5:
            fail("adaptive restart differs by %g (measured 1.356e-5, bound 3x that)" % worst)


def test_restart_rk2(tmp):
    restart_test(tmp, ["--set", "integrator.method=rk2"], True)


def test_restart_arkode_fixed(tmp):
    restart_test(tmp, ["--set", "integrator.method=arkode", "--set", "integrator.mode=fixed"], True)


def test_restart_arkode_adaptive(tmp):
    restart_test(tmp, ["--set", "integrator.method=arkode", "--set", "integrator.mode=adaptive",
                       "--set", "integrator.table=ARKODE_BOGACKI_SHAMPINE_4_2_3"], False)


def blowup_test(tmp, sets, offending_state_written):
    out = os.path.join(tmp, "blow.h5")
    code, _, err = run([CASE, "-o", out] + SMALL + ["--set", "integrator.courant=1.99",
                                                    "--set", "output.times=[0.01, 0.02, 0.3]"] + sets, tmp)
    print(err.strip())
    if code != 1:
        fail("exit %d, expected 1: %s" % (code, err))
    m = re.search(r"integration stopped at t = (\S+), step (\d+): (.*) \(particle id (\d+): (.*)\)", err)
    if not m:
        fail("the message does not give time, step, particle id and reason: %s" % err)
    t_fail, step_fail, pid = float(m.group(1).rstrip(",")), int(m.group(2)), int(m.group(4))
    snaps = snapshots(out)
    t_last, s_last, d = snaps[-1]
    if abs(t_last - t_fail) > 1e-9 * t_fail or s_last != step_fail:
        fail("last snapshot at t = %.10g step %d, the failure at t = %.10g step %d" % (t_last, s_last, t_fail, step_fail))
    finite = all(np.all(np.isfinite(d[k])) for k in FIELDS)
    bad = d["density"][d["id"] == pid]
    if offending_state_written:
        # rk2: the state the Rhs refused is the last accepted one (the corrector of the step
        # before produced it): the snapshot shows the offending particle.
        if not (len(bad) == 1 and bad[0] <= 0):
            fail("the last snapshot is not the offending state: particle %d has density %s" % (pid, bad))
        what = "the offending (last accepted) state, particle %d at density %g" % (pid, bad[0])
    else:
        # ARKODE: the failing step is not accepted; the last accepted state is written.
        if not (finite and np.all(d["density"] > 0) and np.all(d["internal_energy"] >= 0)):
            fail("the last snapshot is not a physical state")
        what = "the last accepted (physical) state, before the refused step"
    print("exit 1; last snapshot at t = %.10g, step %d: %s (%d snapshots in all)" % (t_last, s_last, what, len(snaps)))


def test_blowup_rk2(tmp):
    blowup_test(tmp, ["--set", "integrator.method=rk2"], True)


def test_blowup_arkode(tmp):
    blowup_test(tmp, ["--set", "integrator.method=arkode"], False)


def test_logs(tmp):
    args = [CASE, "-o", "a.h5", "-f"] + SMALL + ["--set", "output.times=[0.05]"]
    code, out, err = run(args + ["--quiet"], tmp)
    if code != 0 or err.strip() or out.strip():
        fail("--quiet printed something (exit %d): %r %r" % (code, out, err))
    code, _, err = run(args, tmp)
    lines = err.strip().splitlines()
    if code != 0 or len(lines) != 2 or not lines[1].startswith("sphark: done:"):
        fail("normal: expected a header and a summary line: %r" % err)
    for needle in ["steps", "Rhs evaluations", "s wall", "mass error", "momentum change", "energy drift"]:
        if needle not in lines[1]:
            fail("summary lacks %r: %s" % (needle, lines[1]))
    if "\r" in err:
        fail("progress line written to a non-terminal")
    # Not a terminal (a batch job's log): a progress line of its own every --progress-every
    # seconds (60 by default: none above, in a run of well under a second), its t growing.
    long_run = [CASE, "-o", "c.h5", "-f", "--set", "particles.count=3000", "--set", "output.times=[0.3]"]
    code, _, err = run(long_run + ["--progress-every", "0.05"], tmp)
    prog_log = [l for l in err.splitlines() if l.startswith("sphark: t = ")]
    ts = [float(l.split()[3]) for l in prog_log]
    if code != 0 or len(prog_log) < 2 or ts != sorted(ts) or "\r" in err:
        fail("--progress-every 0.05: expected >= 2 progress lines, t increasing, no \\r: %r" % err[-1500:])
    for needle in ["/ 0.3", "step ", "dt = ", "n = 3000", "elapsed ", "left ~"]:
        if prog_log and needle not in prog_log[-1]:
            fail("progress line lacks %r: %r" % (needle, prog_log[-1]))
    code, _, err = run(long_run + ["--progress-every", "0.05", "-q"], tmp)
    if code != 0 or err.strip():
        fail("--quiet --progress-every printed something: %r" % err)
    code, _, err = run(long_run + ["--progress-every", "0"], tmp)
    if code != 0 or [l for l in err.splitlines() if l.startswith("sphark: t = ")]:
        fail("--progress-every 0 printed progress lines: %r" % err[-1500:])
    code, _, err = run(args + ["--verbose"], tmp)
    steps = [l for l in err.splitlines() if l.startswith("step ")]
    n = int(re.search(r"done: (\d+) steps", err).group(1))
    if code != 0 or len(steps) != n:
        fail("--verbose: %d step lines for %d steps" % (len(steps), n))
    # On a terminal: the live progress line with time, step, dt, particles and time left.
    # `script` gives the child a pseudo-terminal.
    cmd = " ".join([SPHARK, "run", CASE, "-o", "b.h5", "-f", "--set", "particles.count=3000",
                    "--set", "output.times=[0.3]"])
    p = subprocess.run(["script", "-qec", cmd, "/dev/null"], cwd=tmp, capture_output=True, text=True, timeout=240)
    if p.returncode != 0:
        fail("run under a pseudo-terminal: exit %d: %s" % (p.returncode, p.stdout))
    prog = [s for s in p.stdout.split("\r") if "left ~" in s]
    if not prog:
        fail("no progress line on a terminal: %r" % p.stdout[-500:])
    for needle in ["t = ", "step ", "dt = ", "n = 3000", "left ~"]:
        if needle not in prog[-1]:
            fail("progress line lacks %r: %r" % (needle, prog[-1]))
    print("quiet: silent; normal: header + summary: %s" % lines[1])
    print("verbose: %d step lines; terminal progress: %r" % (len(steps), prog[-1].strip()))
    print("log file, --progress-every 0.05: %d lines, the last %r" % (len(ts), prog_log[-1] if prog_log else None))


def test_plot_profiles(tmp):
    """tools/plot_profiles.py on a shock-tube output: its exact solver gives the case's p*, u*."""
    code, _, err = run([CASE, "-q", "-o", "st.h5"] + SMALL, tmp)
    if code != 0:
        fail("run: exit %d: %s" % (code, err))
    p = subprocess.run([sys.executable, os.path.join(SRC, "tools", "plot_profiles.py"), "st.h5", "-o", "st.png"],
                       cwd=tmp, capture_output=True, text=True, timeout=120)
    print(p.stdout.strip(), p.stderr.strip())
    m = re.search(r"exact p\* = (\S+), u\* = (\S+) ->", p.stdout)
    if p.returncode != 0 or not m:
        fail("plot_profiles.py: exit %d" % p.returncode)
    # SPEC §3 / cases/shock_tube_1d.toml: p* = 0.51123, u* = 0.48634.
    if abs(float(m.group(1)) - 0.51123) > 1e-5 or abs(float(m.group(2)) - 0.48634) > 1e-5:
        fail("exact star state %s, %s" % m.groups())
    if os.path.getsize(os.path.join(tmp, "st.png")) < 10000:
        fail("no PNG written")


def main(tests, prefix):
    """Runs test_NAME of `tests` (a CLI script's globals()) in a fresh temporary directory named
    PREFIX...; exits 1 after any failure (each listed), else prints PASS NAME."""
    with tempfile.TemporaryDirectory(prefix=prefix) as tmp:
        try:
            tests["test_" + NAME](tmp)
        except Exception:
            # Keep going: a failure often makes the code after it raise (an empty list, a
            # missing file); that is reported as one more failure, not as a pass.
            if not KEEP_GOING:
                raise
            traceback.print_exc()
            FAILURES.append("exception: %s" % traceback.format_exc().strip().splitlines()[-1])
    if FAILURES:
        print("%s: %d failure(s):" % (NAME, len(FAILURES)))
        for f in FAILURES:
            print("  " + f)
        sys.exit(1)
    print("PASS", NAME)


if __name__ == "__main__":
    main(globals(), "sphark-cli-")
