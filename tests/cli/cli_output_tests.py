#!/usr/bin/python3
"""Tests of how `sphark run` creates its output files (issue 15): nothing lost, nothing crashes.
One test per class of defect: a full disk or size limit, replacing an output (-f), two runs on
one output, exclusive creation of both files, both paths checked before set-up, errors under
-q, messages for odd paths.

    cli_output_tests.py SPHARK_EXE SOURCE_DIR TEST_NAME

Same conventions and helpers as cli_tests.py (a fresh temporary directory per test, fail()
with a message, SPHARK_CLI_KEEP_GOING). Needs Debian's /usr/bin/python3 with h5py and numpy.
"""
import os
import resource
import signal
import stat
import subprocess
import sys
import tempfile
import traceback

import h5py

import cli_tests as base
from cli_tests import CASE, SMALL, fail, is_step_line, run, run_reading_stderr, snapshots, tree, xmf_grids

SPHARK, NAME = base.SPHARK, base.NAME


def contents(top):
    """{relative path: bytes of a file, or None for a directory} of everything below top."""
    out = {}
    for root, dirs, files in os.walk(top):
        for name in dirs:
            out[os.path.relpath(os.path.join(root, name), top)] = None
        for name in files:
            with open(os.path.join(root, name), "rb") as f:
                out[os.path.relpath(os.path.join(root, name), top)] = f.read()
    return out


def one_line(label, err):
    """An error message is one line (HDF5's own error stack or a crash report is not)."""
    lines = err.strip().splitlines()
    if len(lines) != 1:
        fail("%s: the message is %d lines, expected 1: %s" % (label, len(lines), err))


def run_limited(args, cwd, file_size=None, address_space=None):
    """`sphark run ARGS` with RLIMIT_FSIZE (writes past it fail with EFBIG: a full disk without
    root or a small file system; SIGXFSZ ignored so the write fails instead of killing) and/or
    RLIMIT_AS. Returns (exit status, negative for a signal, stderr)."""
    def limits():
        if file_size is not None:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (file_size, file_size))
        if address_space is not None:
            resource.setrlimit(resource.RLIMIT_AS, (address_space, address_space))
    p = subprocess.run([SPHARK, "run"] + args, cwd=cwd, capture_output=True, text=True, timeout=240,
                       preexec_fn=limits)
    return p.returncode, p.stderr


def write_case(tmp, name):
    path = os.path.join(tmp, name)
    with open(path, "w") as f:
        f.write(open(CASE).read())
    return path


# ----------------------------------------------------------------------------------------
def test_full_disk(tmp):
    """A write that fails for lack of space: exit 3 with a one-line message, no signal death,
    the snapshots completed before it readable, an old output (-f) untouched when the first
    snapshot could not be written; `-o /dev/full -f` refused, the device left alone."""
    # Snapshots of ~1.6 MB (20000 particles), so the limits below fall well inside one.
    big = ["--set", "particles.count=20000"]
    sizes = {}
    for k, times in [(2, "[0.001]"), (3, "[0.001, 0.002]")]:
        d = os.path.join(tmp, "control%d" % k)
        os.mkdir(d)
        code, _, err = run([CASE, "-q", "-o", "c.h5", "--set", "output.times=" + times] + big, d)
        if code != 0:
            fail("control run with %d snapshots: exit %d: %s" % (k, code, err))
        sizes[k] = os.path.getsize(os.path.join(d, "c.h5"))
    per_snapshot = sizes[3] - sizes[2]
    print("control: %d bytes with 2 snapshots, %d with 3" % (sizes[2], sizes[3]))

    # The third snapshot (index 2) does not fit: the first two stay readable.
    d = os.path.join(tmp, "third")
    os.mkdir(d)
    out = os.path.join(d, "f.h5")
    code, err = run_limited([CASE, "-q", "-o", out, "--set", "output.times=[0.001, 0.002]"] + big, d,
                            file_size=sizes[2] + per_snapshot // 2)
    if code != 3 or out not in err or "File too large" not in err:
        fail("failure at the 3rd snapshot: exit %d (expected 3, the message naming %s and 'File too large'): %s"
             % (code, out, err))
    one_line("failure at the 3rd snapshot", err)
    times = [s[0] for s in snapshots(out)]
    if times != [0.0, 0.001]:
        fail("failure at the 3rd snapshot: the file holds snapshots at %s, expected [0, 0.001]" % times)
    if [g[1] for g in xmf_grids(out[:-3] + ".xmf")] != times:
        fail("failure at the 3rd snapshot: the .xmf does not list the snapshots of the file")
    with h5py.File(out, "r") as f:
        rows = len(f["diagnostics/time"])
    if rows < snapshots(out)[-1][1]:
        fail("failure at the 3rd snapshot: %d diagnostics rows, the last snapshot is at step %d"
             % (rows, snapshots(out)[-1][1]))
    print("3rd snapshot refused: exit 3, snapshots %s readable, %d diagnostics rows: %s" % (times, rows, err.strip()))

    # The first snapshot does not fit, over an old output with -f: it stays as it was.
    d = os.path.join(tmp, "first")
    os.mkdir(d)
    code, _, err = run([CASE, "-q", "-o", "old.h5"] + SMALL + ["--set", "output.times=[0.01]"], d)
    if code != 0:
        fail("old output: exit %d: %s" % (code, err))
    before = contents(d)
    code, err = run_limited([CASE, "-q", "-f", "-o", "old.h5", "--set", "output.times=[0.001]"] + big, d,
                            file_size=per_snapshot // 2)
    if code != 3 or "old.h5" not in err or "File too large" not in err:
        fail("failure at the 1st snapshot: exit %d (expected 3, naming old.h5 and 'File too large'): %s"
             % (code, err))
    one_line("failure at the 1st snapshot", err)
    if contents(d) != before:
        fail("failure at the 1st snapshot: files changed: %s -> %s" % (sorted(before), sorted(contents(d))))
    print("1st snapshot refused: exit 3, old.h5 and old.xmf byte-identical, nothing left: %s" % err.strip())

    # A limit below what creating the file takes (this crashed in HDF5's clean-up at exit).
    d = os.path.join(tmp, "tiny")
    os.mkdir(d)
    code, err = run_limited([CASE, "-q", "-o", "t.h5"] + SMALL, d, file_size=1000)
    if code != 3 or "t.h5" not in err or "File too large" not in err:
        fail("a 1000-byte size limit: exit %d (expected 3, naming t.h5 and 'File too large'): %s" % (code, err))
    one_line("a 1000-byte size limit", err)
    if os.listdir(d):
        fail("a 1000-byte size limit: files left: %s" % os.listdir(d))
    print("1000-byte size limit: exit 3, nothing left: %s" % err.strip())

    # A device as the output, even with -f: refused before anything is written to it.
    if os.path.exists("/dev/full"):
        code, err = run_limited([CASE, "-q", "-f", "-o", "/dev/full"] + SMALL, tmp)
        if code != 3 or "/dev/full" not in err:
            fail("-o /dev/full -f: exit %d (expected 3, naming /dev/full): %s" % (code, err))
        one_line("-o /dev/full -f", err)
        if not stat.S_ISCHR(os.stat("/dev/full").st_mode):
            fail("-o /dev/full -f: /dev/full is no longer a character device")
        print("-o /dev/full -f: exit 3: %s" % err.strip())


def test_replace_keeps_old_until_first_snapshot(tmp):
    """-f replaces an output only with a file that has a snapshot: a reader holding the old
    one does not stop the run nor see its file emptied; a run stopped or refused before its
    first snapshot leaves the old files byte-identical, and a later run is not blocked."""
    out = os.path.join(tmp, "rd.h5")
    code, _, err = run([CASE, "-q", "-o", out] + SMALL + ["--set", "output.times=[0.01]"], tmp)
    if code != 0:
        fail("first run: exit %d: %s" % (code, err))
    old = contents(tmp)

    # A reader (h5py locks the file) has the old output open.
    with h5py.File(out, "r") as reader:
        code, _, err = run([CASE, "-q", "-f", "-o", out] + SMALL + ["--set", "output.times=[0.02]"], tmp)
        if code != 0:
            fail("-f with a reader on the old file: exit %d (expected 0): %s" % (code, err))
        seen = sorted(float(g.attrs["time"]) for g in reader["snapshots"].values())
        if seen != [0.0, 0.01]:
            fail("the reader's view of the old file changed: times %s" % seen)
    times = [s[0] for s in snapshots(out)]
    if times != [0.0, 0.02]:
        fail("-f with a reader on the old file: the new file has times %s, expected [0, 0.02]" % times)
    print("-f with a reader holding the old file: exit 0, new file in place, the reader read the old one")

    # Stopped (SIGKILL) before its first snapshot: the output it would replace is untouched.
    old = contents(tmp)
    args = [CASE, "-v", "-f", "-o", out] + SMALL + ["--set", "output.initial_snapshot=false",
                                                     "--set", "output.times=[10.0]"]
    code, lines = run_reading_stderr(args, tmp, is_step_line)
    if code is not None:
        fail("the run to kill ended by itself (exit %s): %s" % (code, "".join(lines)))
    now = contents(tmp)
    for name in old:
        if now.get(name) != old[name]:
            fail("killed before its first snapshot: %s changed" % name)
    print("killed at its first step, before its first snapshot: rd.h5 and rd.xmf byte-identical (left beside "
          "them: %s)" % sorted(set(now) - set(old)))

    # Refused after the output was opened (a bad restart file): nothing changes, nothing is left.
    code, _, err = run([CASE, "-q", "-f", "-o", out, "--restart", os.path.join(tmp, "missing.h5")] + SMALL, tmp)
    if code != 2 or "missing.h5" not in err:
        fail("bad --restart with -f: exit %d (expected 2): %s" % (code, err))
    # The one killed above left its temporary and lock file; a new run is not blocked by them.
    code, _, err = run([CASE, "-q", "-f", "-o", out] + SMALL + ["--set", "output.times=[0.03]"], tmp)
    if code != 0:
        fail("a run after one killed (its lock file left behind): exit %d: %s" % (code, err))
    if [s[0] for s in snapshots(out)] != [0.0, 0.03]:
        fail("the run after the killed one did not replace the file")
    if sorted(contents(tmp)) != sorted(old):
        fail("files left beside the output after a complete run: %s" % sorted(set(contents(tmp)) - set(old)))
    print("after the kill: a new -f run is not blocked, and leaves only rd.h5 and rd.xmf")


def test_concurrent_runs(tmp):
    """A second run on an output another run is writing is refused (exit 3, naming the path and
    the other run) and changes none of its files; the first run ends normally."""
    out = os.path.join(tmp, "same.h5")
    first = subprocess.Popen([SPHARK, "run", CASE, "-v", "-f", "-o", out] + SMALL + ["--set", "output.times=[0.5]"],
                             cwd=tmp, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    line = first.stderr.readline()
    while line and not is_step_line(line):
        line = first.stderr.readline()
    if not line:
        first.wait()
        fail("the first run ended (exit %s) before its first step" % first.returncode)
        return
    # Frozen past its first snapshot (written at t = 0, before the first step): its files
    # cannot change by themselves while the second run tries.
    first.send_signal(signal.SIGSTOP)
    try:
        before = contents(tmp)
        code, _, err = run([CASE, "-q", "-f", "-o", out] + SMALL + ["--set", "output.times=[0.01]"], tmp)
        after = contents(tmp)
    finally:
        first.send_signal(signal.SIGCONT)
    rest = first.stderr.read()
    first.wait()
    first.stderr.close()
    if code != 3 or out not in err or "another run" not in err:
        fail("second run on the same output: exit %d (expected 3, naming %s and 'another run'): %s"
             % (code, out, err))
    one_line("second run", err)
    if after != before:
        fail("the second run changed the first run's files: %s -> %s" % (sorted(before), sorted(after)))
    if first.returncode != 0:
        fail("the first run: exit %d: %s" % (first.returncode, rest[-2000:]))
    times = [s[0] for s in snapshots(out)]
    if times != [0.0, 0.5]:
        fail("the first run's file holds times %s, expected [0, 0.5]" % times)
    print("second run refused: %s; the first ended with exit 0 and a whole file (times %s)" % (err.strip(), times))


def test_exclusive_creation(tmp):
    """Without -f nothing that exists is replaced, for the .h5 and the .xmf alike; the case file
    is never an output, even with -f; a directory is never removed."""
    # An .xmf alone, without its .h5.
    xmf = os.path.join(tmp, "out.xmf")
    with open(xmf, "w") as f:
        f.write("not sphark's\n")
    code, _, err = run([CASE, "-q", "-o", os.path.join(tmp, "out.h5")] + SMALL, tmp)
    if code != 3 or xmf not in err or "exists" not in err:
        fail("existing out.xmf without -f: exit %d (expected 3, naming %s): %s" % (code, xmf, err))
    if open(xmf).read() != "not sphark's\n" or os.path.exists(os.path.join(tmp, "out.h5")):
        fail("existing out.xmf without -f: out.xmf replaced or out.h5 created")
    print("existing out.xmf, no -f: exit 3, untouched: %s" % err.strip())

    # The case file named like the .xmf companion of the output.
    d = os.path.join(tmp, "case")
    os.mkdir(d)
    case = write_case(d, "case.xmf")
    before = contents(d)
    for force in [[], ["-f"]]:
        code, _, err = run([case, "-q", "-o", os.path.join(d, "case.h5")] + force + SMALL, d)
        if code != 2 or "case.xmf" not in err or "case file" not in err:
            fail("output case.h5 beside the case file case.xmf %s: exit %d (expected 2, naming case.xmf as the "
                 "case file): %s" % (" ".join(force), code, err))
        one_line("case.xmf as the companion", err)
        if contents(d) != before:
            fail("output case.h5 beside the case file case.xmf %s: files changed" % " ".join(force))
    print("case file case.xmf as the output's companion: refused, with -f too: %s" % err.strip())

    # An empty directory named like the .xmf companion.
    e = os.path.join(tmp, "e.xmf")
    os.mkdir(e)
    for force in [[], ["-f"]]:
        code, _, err = run([CASE, "-q", "-o", os.path.join(tmp, "e.h5")] + force + SMALL, tmp)
        if code != 3 or e not in err or "is a directory" not in err:
            fail("e.xmf a directory %s: exit %d (expected 3, '%s: is a directory'): %s" % (" ".join(force), code, e, err))
        if not os.path.isdir(e) or os.path.exists(os.path.join(tmp, "e.h5")):
            fail("e.xmf a directory %s: the directory was removed or e.h5 created" % " ".join(force))
    print("e.xmf an empty directory: exit 3, kept: %s" % err.strip())


def test_paths_checked_before_setup(tmp):
    """Both output paths are checked before the particles are made: with 3e7 particles and too
    little memory to make them, a bad .h5 or .xmf path still gets its own message (exit 3); and
    a bad .xmf path fails before the first step, creating nothing."""
    huge = ["--set", "particles.count=30000000"]
    blocked = os.path.join(tmp, "x.xmf")
    os.mkdir(blocked)
    open(os.path.join(blocked, "keep"), "w").close()
    before = tree(tmp)
    # (the -o path, the path the message must name, what it must say)
    for out, named, needle in [(os.path.join(tmp, "nodir", "x.h5"), os.path.join(tmp, "nodir"), "does not exist"),
                               (os.path.join(tmp, "x.h5"), blocked, "is a directory")]:
        code, err = run_limited([CASE, "-q", "-o", out] + huge, tmp, address_space=1 << 30)
        if code != 3 or named not in err or needle not in err:
            fail("-o %s with 3e7 particles: exit %d (expected 3, '%s' and %r): %s" % (out, code, named, needle, err))
        if tree(tmp) != before:
            fail("-o %s: files created or changed" % out)
        print("-o %s, 3e7 particles, 1 GiB of memory: exit 3: %s" % (out, err.strip()))
    # The .xmf path before the first step (cf. test_unwritable_output for the .h5 path).
    args = [CASE, "-v", "-o", os.path.join(tmp, "x.h5")] + SMALL + ["--set", "output.times=[10.0]"]
    code, lines = run_reading_stderr(args, tmp, is_step_line)
    err = "".join(lines)
    if code != 3 or blocked not in err:
        fail("x.xmf a directory: %s (expected exit 3 before any step): %s" % (
            "a step was taken" if code is None else "exit %d" % code, err))
    if tree(tmp) != before:
        fail("x.xmf a directory: files created or changed: %s -> %s" % (before, tree(tmp)))
    print("x.xmf a directory: exit 3 before any step, nothing created")


def test_quiet_errors(tmp):
    """-q silences progress and the summary, not errors: the exit-1 message (time, step,
    reason), an exit-2 and an exit-3 message all reach stderr."""
    out = os.path.join(tmp, "blow.h5")
    code, _, err = run([CASE, "-q", "-o", out] + SMALL + ["--set", "integrator.courant=1.99",
                                                          "--set", "output.times=[0.01, 0.02, 0.3]"], tmp)
    if code != 1 or "integration stopped at t = " not in err or "step" not in err:
        fail("-q, a blow-up: exit %d (expected 1 and the time, step and reason on stderr): %r" % (code, err))
    one_line("-q, a blow-up", err)
    print("-q, blow-up: exit 1: %s" % err.strip())
    code, _, err = run([CASE, "-q", "-o", out] + SMALL, tmp)
    if code != 3 or out not in err:
        fail("-q, existing output: exit %d (expected 3 and a message): %r" % (code, err))
    code, _, err = run([CASE, "-q", "-o", os.path.join(tmp, "x.h5"), "--set", "particles.count=0"], tmp)
    if code != 2 or "particles.count" not in err:
        fail("-q, bad case: exit %d (expected 2 and a message): %r" % (code, err))
    print("-q: exit 3 and exit 2 messages shown")


def test_path_messages(tmp):
    """Odd paths get messages that say what is wrong: a case path that is a directory, -o a
    directory (with and without -f), -o '' (which must not write the default name)."""
    d = os.path.join(tmp, "d")
    os.mkdir(d)
    before = tree(tmp)
    code, _, err = run([d, "-q", "-o", os.path.join(tmp, "x.h5")] + SMALL, tmp)
    if code != 2 or d not in err or "is a directory" not in err:
        fail("case path a directory: exit %d (expected 2, '%s: is a directory'): %s" % (code, d, err))
    one_line("case path a directory", err)
    print("case path a directory: exit 2: %s" % err.strip())
    for force in [[], ["-f"]]:
        code, _, err = run([CASE, "-q", "-o", d] + force + SMALL, tmp)
        if code != 3 or d not in err or "is a directory" not in err:
            fail("-o a directory %s: exit %d (expected 3, '%s: is a directory'): %s" % (" ".join(force), code, d, err))
        one_line("-o a directory", err)
    print("-o a directory: exit 3: %s" % err.strip())
    code, _, err = run([CASE, "-q", "-o", ""] + SMALL, tmp)
    # A bad command-line value (exit 2, src/cli/options.cpp), not the default name.
    if code != 2 or "--output" not in err or "empty" not in err:
        fail("-o '': exit %d (expected 2, '--output: empty'): %s" % (code, err))
    one_line("-o ''", err)
    print("-o '': exit 2: %s" % err.strip())
    if tree(tmp) != before:
        fail("files created: %s -> %s" % (before, tree(tmp)))


if __name__ == "__main__":
    with tempfile.TemporaryDirectory(prefix="sphark-cli-output-") as tmp:
        try:
            globals()["test_" + NAME](tmp)
        except Exception:
            # As in cli_tests.py: with keep-going an exception after a failure is one more failure.
            if not base.KEEP_GOING:
                raise
            traceback.print_exc()
            base.FAILURES.append("exception: %s" % traceback.format_exc().strip().splitlines()[-1])
    if base.FAILURES:
        print("%s: %d failure(s):" % (NAME, len(base.FAILURES)))
        for f in base.FAILURES:
            print("  " + f)
        sys.exit(1)
    print("PASS", NAME)
