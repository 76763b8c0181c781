#!/usr/bin/python3
"""Every command-line value of every `sphark` subcommand (issue 15): a bad value is refused
before anything runs, with one line naming the option, the value and what is allowed.

    cli_args_tests.py SPHARK_EXE SOURCE_DIR TEST_NAME

Tests:
  bad_args       the table below: exit status, strings the message must hold, one short line,
                 nothing created or changed in the working directory (and an existing --csv
                 file keeps its bytes and mtime).
  out_of_memory  an exception no check anticipates ends with one line and exit 4, not an abort.
  accepted_args  the values a user does give still work, with the benches' output unchanged in
                 form: 1e3 as a count, --csv/--json written, an existing one refused without -f
                 and replaced with it, run --threads 0, compare --window.

Each test works in a fresh temporary directory, reports every failure and exits 1 if any.
Needs Debian's /usr/bin/python3.
"""
import json
import os
import subprocess
import sys
import tempfile

SPHARK, SRC, NAME = sys.argv[1], sys.argv[2], sys.argv[3]
CASE = os.path.join(SRC, "cases", "shock_tube_1d.toml")
CASES = os.path.join(SRC, "cases")
FAILURES = []

# Small enough that a binary which does not refuse the bad value still ends within seconds (so
# the test fails on it rather than hanging).
RUN = ["run", CASE, "-q", "-o", "out.h5", "--set", "particles.count=200", "--set", "output.times=[0.01]"]
RHS = ["bench", "rhs", "--dims", "1", "--counts", "100", "--threads", "1", "--repeats", "1"]
ACC = ["bench", "accuracy", CASE, "--counts", "200", "--settings", "method=rk2,courant=0.3", "--no-reference-check",
       "--end-time", "0.01"]
STAB = ["bench", "stability", "--cases", CASES, "--parts", "long", "--long-steps", "5",
        "--survey", "method=rk2,courant=0.3"]


def with_option(base, option, *values):
    """base with `option` set to values (replacing it if base has it)."""
    out = list(base)
    if option in out:
        i = out.index(option)
        j = i + 1
        while j < len(out) and not out[j].startswith("--"):
            j += 1
        del out[i:j]
    return out + [option] + list(values)


def fail(msg):
    print("FAIL: " + msg, flush=True)
    FAILURES.append(msg)


def sphark(args, cwd, timeout=60):
    try:
        p = subprocess.run([SPHARK] + args, cwd=cwd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None, "", "(timed out after %d s)" % timeout
    return p.returncode, p.stdout, p.stderr


def tree(top):
    """{relative path: (size, mtime_ns)} of everything below top."""
    out = {}
    for root, dirs, files in os.walk(top):
        for name in dirs + files:
            path = os.path.join(root, name)
            st = os.lstat(path)
            out[os.path.relpath(path, top)] = (st.st_size, st.st_mtime_ns)
    return out


def make_fixtures(tmp):
    """A small shock-tube output for compare, an existing results file, a regular file used as
    a directory, a text file that is not HDF5."""
    code, _, err = sphark(["run", CASE, "-q", "-o", "st.h5", "--set", "particles.count=200",
                           "--set", "output.times=[0.01]"], tmp)
    if code != 0:
        fail("fixture run: exit %s: %s" % (code, err))
    with open(os.path.join(tmp, "existing.csv"), "w") as f:
        f.write("old results\n")
    os.utime(os.path.join(tmp, "existing.csv"), ns=(1_000_000_000, 1_000_000_000))
    with open(os.path.join(tmp, "plain"), "w") as f:
        f.write("a regular file\n")
    with open(os.path.join(tmp, "notes.txt"), "w") as f:
        f.write("not an HDF5 file\n")
    os.mkdir(os.path.join(tmp, "adir"))


# ----------------------------------------------------------------------------------------
# (label, argv, expected exit, strings the message must hold)
BAD = [
    # --- the command itself
    ("unknown command", ["fly"], 2, ["'fly'", "not a command", "run, compare, bench"]),
    ("no command", [], 2, ["command is required", "run", "compare", "bench"]),
    ("unknown bench", ["bench", "fly"], 2, ["sphark bench", "'fly'", "rhs", "kernels", "accuracy", "stability"]),
    ("no bench", ["bench"], 2, ["sphark bench", "rhs", "kernels", "accuracy", "stability"]),
    # --- run (its output path: cli_output_tests.py; its case values: cli_tests.py)
    ("run --threads -1", RUN + ["--threads", "-1"], 2, ["sphark run: --threads", "'-1'", "0 to 1024"]),
    ("run --threads nan", RUN + ["--threads", "nan"], 2, ["--threads", "'nan'", "0 to 1024"]),
    ("run --threads 1e308", RUN + ["--threads", "1e308"], 2, ["--threads", "'1e308'", "0 to 1024"]),
    ("run --threads huge integer", RUN + ["--threads", "99999999999999999999"], 2, ["--threads", "0 to 1024"]),
    ("run --threads 2.5", RUN + ["--threads", "2.5"], 2, ["--threads", "'2.5'", "whole number"]),
    ("run --threads empty", RUN + ["--threads", ""], 2, ["--threads", "0 to 1024"]),
    ("run --threads twice", RUN + ["--threads", "1", "--threads", "2"], 2, ["--threads", "given 2 times", "one value"]),
    ("run -o empty", with_option(RUN, "-o", ""), 2, ["--output", "empty"]),
    ("run --restart empty", RUN + ["--restart", ""], 2, ["--restart", "empty"]),
    ("run --restart-snapshot 1.5", RUN + ["--restart", "st.h5", "--restart-snapshot", "1.5"], 2,
     ["--restart-snapshot", "'1.5'", "whole number"]),
    ("run --restart-snapshot abc", RUN + ["--restart", "st.h5", "--restart-snapshot", "abc"], 2,
     ["--restart-snapshot", "'abc'"]),
    ("run --progress-every -1", RUN + ["--progress-every", "-1"], 2, ["--progress-every", "'-1'", "from 0 to 1e9"]),
    ("run --progress-every nan", RUN + ["--progress-every", "nan"], 2, ["--progress-every", "'nan'", "from 0 to 1e9"]),
    ("run --progress-every abc", RUN + ["--progress-every", "abc"], 2, ["--progress-every", "'abc'"]),
    # --- bench rhs
    ("rhs --dims 4", with_option(RHS, "--dims", "4"), 2, ["sphark bench rhs: --dims", "'4'", "1, 2, 3"]),
    ("rhs --dims 0", with_option(RHS, "--dims", "0"), 2, ["--dims", "'0'", "1, 2, 3"]),
    ("rhs --counts nan", with_option(RHS, "--counts", "nan"), 2, ["--counts", "'nan'", "1 to 1e8"]),
    ("rhs --counts 0", with_option(RHS, "--counts", "0"), 2, ["--counts", "'0'", "1 to 1e8"]),
    ("rhs --counts -5", with_option(RHS, "--counts", "-5"), 2, ["--counts", "'-5'", "1 to 1e8"]),
    ("rhs --counts inf", with_option(RHS, "--counts", "inf"), 2, ["--counts", "'inf'", "1 to 1e8"]),
    ("rhs --counts 1e308", with_option(RHS, "--counts", "1e308"), 2, ["--counts", "'1e308'", "1 to 1e8"]),
    ("rhs --counts huge integer", with_option(RHS, "--counts", "99999999999999999999"), 2, ["--counts", "1 to 1e8"]),
    ("rhs --counts 150.5", with_option(RHS, "--counts", "150.5"), 2, ["--counts", "'150.5'", "whole number"]),
    ("rhs --counts 100 nan", with_option(RHS, "--counts", "100", "nan"), 2, ["--counts", "'nan'"]),
    ("rhs --counts empty", with_option(RHS, "--counts", ""), 2, ["--counts", "1 to 1e8"]),
    ("rhs --threads 0", with_option(RHS, "--threads", "0"), 2, ["--threads", "'0'", "1 to 1024"]),
    ("rhs --threads -2", with_option(RHS, "--threads", "-2"), 2, ["--threads", "'-2'", "1 to 1024"]),
    ("rhs --kernels gauss", RHS + ["--kernels", "gauss"], 2, ["--kernels", "'gauss'", "cubic_spline", "wendland_c6"]),
    ("rhs --h-factor 0", RHS + ["--h-factor", "0"], 2, ["--h-factor", "'0'", "0.5 to 10"]),
    ("rhs --h-factor -1.3", RHS + ["--h-factor", "-1.3"], 2, ["--h-factor", "'-1.3'", "0.5 to 10"]),
    ("rhs --h-factor nan", RHS + ["--h-factor", "nan"], 2, ["--h-factor", "'nan'", "0.5 to 10"]),
    ("rhs --h-factor 1e308", RHS + ["--h-factor", "1e308"], 2, ["--h-factor", "'1e308'", "0.5 to 10"]),
    ("rhs --repeats 0", with_option(RHS, "--repeats", "0"), 2, ["--repeats", "'0'", "1 to 100000"]),
    ("rhs --repeats -3", with_option(RHS, "--repeats", "-3"), 2, ["--repeats", "'-3'", "1 to 100000"]),
    ("rhs --csv in a missing directory", RHS + ["--csv", "no_such_dir/x.csv"], 3,
     ["--csv", "no_such_dir/x.csv", "No such file or directory"]),
    ("rhs --csv below a regular file", RHS + ["--csv", "plain/x.csv"], 3, ["--csv", "plain/x.csv", "Not a directory"]),
    ("rhs --csv a directory", RHS + ["--csv", "adir"], 3, ["--csv", "adir", "is a directory"]),
    ("rhs --csv existing file", RHS + ["--csv", "existing.csv"], 3, ["--csv", "existing.csv", "already exists", "-f"]),
    ("rhs --csv empty", RHS + ["--csv", ""], 2, ["--csv", "empty"]),
    ("rhs --json in a missing directory", RHS + ["--json", "no_such_dir/x.json"], 3,
     ["--json", "no_such_dir/x.json", "No such file or directory"]),
    ("rhs --csv and --json one file", RHS + ["--csv", "r.out", "--json", "r.out"], 2, ["--json", "r.out", "--csv"]),
    ("rhs --csv twice", RHS + ["--csv", "a.csv", "--csv", "b.csv"], 2, ["--csv", "given 2 times", "one value"]),
    # --- bench kernels
    ("kernels --reference 0", ["bench", "kernels", "--reference", "0"], 2, ["--reference", "'0'", "0.5 to 10"]),
    ("kernels --reference nan", ["bench", "kernels", "--reference", "nan"], 2, ["--reference", "'nan'", "0.5 to 10"]),
    ("kernels --reference 1e308", ["bench", "kernels", "--reference", "1e308"], 2, ["--reference", "'1e308'"]),
    ("kernels --reference abc", ["bench", "kernels", "--reference", "abc"], 2, ["--reference", "'abc'", "0.5 to 10"]),
    # --- bench accuracy
    ("accuracy --counts 0", with_option(ACC, "--counts", "0"), 2, ["sphark bench accuracy: --counts", "'0'", "1 to 1e8"]),
    ("accuracy --counts -5", with_option(ACC, "--counts", "-5"), 2, ["--counts", "'-5'", "1 to 1e8"]),
    ("accuracy --counts 1.5", with_option(ACC, "--counts", "1.5"), 2, ["--counts", "'1.5'"]),
    ("accuracy --end-time -1", with_option(ACC, "--end-time", "-1"), 2, ["--end-time", "'-1'", "above 0"]),
    ("accuracy --end-time nan", with_option(ACC, "--end-time", "nan"), 2, ["--end-time", "'nan'", "above 0"]),
    ("accuracy --threads -2", ACC + ["--threads", "-2"], 2, ["--threads", "'-2'", "0 to 1024"]),
    ("accuracy --settings empty", with_option(ACC, "--settings", ""), 2, ["''", "empty"]),
    ("accuracy --settings bad value", with_option(ACC, "--settings", "method=rk2,courant=-1"), 2, ["courant", "-1"]),
    ("accuracy --reference bad method", ACC + ["--reference", "method=rk4"], 2, ["integrator.method", "rk4", "rk2"]),
    ("accuracy --strip and CASE", ACC + ["--strip"], 2, ["--strip", "case"]),
    ("accuracy CASE a directory", ["bench", "accuracy", "adir", "--counts", "200"], 2, ["adir"]),
    ("accuracy --json in a missing directory", ACC + ["--json", "no_such_dir/a.json"], 3,
     ["--json", "no_such_dir/a.json"]),
    # --- bench stability
    ("stability --parts bogus", with_option(STAB, "--parts", "bogus"), 2,
     ["sphark bench stability: --parts", "'bogus'", "courant", "strong", "sedov", "noh", "long"]),
    ("stability --count 0", STAB + ["--count", "0"], 2, ["--count", "'0'", "1 to 1e8"]),
    ("stability --count 1.5", STAB + ["--count", "1.5"], 2, ["--count", "'1.5'"]),
    ("stability --count 1e9", STAB + ["--count", "1e9"], 2, ["--count", "'1e9'", "1 to 1e8"]),
    ("stability --courants 0", STAB + ["--courants", "0"], 2, ["--courants", "'0'", "above 0"]),
    ("stability --courants nan", STAB + ["--courants", "nan"], 2, ["--courants", "'nan'", "above 0"]),
    ("stability --methods RK45", STAB + ["--methods", "RK45"], 2, ["--methods", "'RK45'", "rk2", "midpoint"]),
    ("stability --long-steps 0", with_option(STAB, "--long-steps", "0"), 2, ["--long-steps", "'0'", "1 to 1e9"]),
    ("stability --long-steps -5", with_option(STAB, "--long-steps", "-5"), 2, ["--long-steps", "'-5'"]),
    ("stability --threads -1", STAB + ["--threads", "-1"], 2, ["--threads", "'-1'", "0 to 1024"]),
    ("stability --cases missing", with_option(STAB, "--cases", "no_such_dir"), 2, ["--cases", "no_such_dir"]),
    ("stability --survey bad method", with_option(STAB, "--survey", "method=rk4"), 2, ["integrator.method", "rk4"]),
    ("stability --noh-set bad count", with_option(STAB, "--parts", "noh") + ["--noh-set", "particles.count=0"], 2,
     ["particles.count"]),
    ("stability --csv a directory", STAB + ["--csv", "adir"], 3, ["--csv", "adir", "is a directory"]),
    # --- compare
    ("compare --window reversed", ["compare", "st.h5", "--window", "0.5", "-0.5"], 2,
     ["sphark compare: --window", "0.5 -0.5", "XMIN must be below XMAX"]),
    ("compare --window nan", ["compare", "st.h5", "--window", "nan", "0.5"], 2, ["--window", "'nan'", "finite"]),
    ("compare --window outside", ["compare", "st.h5", "--window", "5", "6"], 2, ["--window", "5 6", "outside", "[-1, 1]"]),
    ("compare --window holding no particle", ["compare", "st.h5", "--window", "0.0001", "0.0002"], 2,
     ["--window", "0.0001 0.0002", "no particle"]),
    ("compare --window one value", ["compare", "st.h5", "--window", "0.1"], 2, ["--window"]),
    ("compare missing file", ["compare", "missing.h5"], 2, ["missing.h5"]),
    ("compare a directory", ["compare", "adir"], 2, ["adir"]),
    ("compare not HDF5", ["compare", "notes.txt"], 2, ["notes.txt"]),
]


def test_bad_args(tmp):
    make_fixtures(tmp)
    rows = []
    for label, argv, expected, needles in BAD:
        before = tree(tmp)
        code, _, err = sphark(argv, tmp)
        msg = err.strip()
        rows.append((label, code, msg))
        if code != expected:
            fail("%s: exit status %s, expected %d; stderr: %s" % (label, code, expected, msg))
        for n in needles:
            if n not in msg:
                fail("%s: message lacks %r: %s" % (label, n, msg))
        # One line, readable numbers (no 309-digit limit); the longest, --methods, lists 17 names.
        if "\n" in msg or len(msg) > 600 or "179769" in msg:
            fail("%s: message is not one short line: %r" % (label, msg))
        if tree(tmp) != before:
            fail("%s: files created or changed: %s" % (label, sorted(set(tree(tmp).items()) ^ set(before.items()))))
            # Put the directory back so that the next cases are judged on their own.
            for path in set(tree(tmp)) - set(before):
                full = os.path.join(tmp, path)
                if os.path.isfile(full):
                    os.remove(full)
    for label, code, msg in rows:
        print("%-36s exit %s  %s" % (label, code, msg))
    print("%d bad command-line inputs: refused with the documented exit status, one line naming the option "
          "and what is allowed, nothing created or changed" % len(BAD))


def test_accepted_args(tmp):
    make_fixtures(tmp)
    rhs = ["bench", "rhs", "--dims", "1", "--counts", "1e3", "--threads", "1", "--repeats", "2"]
    code, out, err = sphark(rhs + ["--csv", "r.csv", "--json", "r.json"], tmp)
    if code != 0:
        fail("bench rhs with --counts 1e3: exit %s: %s" % (code, err))
    else:
        lines = open(os.path.join(tmp, "r.csv")).read().splitlines()
        if out.splitlines() != lines:
            fail("bench rhs: --csv differs from stdout: %r vs %r" % (lines, out))
        if len(lines) != 2 or not lines[0].startswith("label,dimension,kernel,particles"):
            fail("bench rhs --csv: expected the header and one row: %r" % lines)
        rows = json.load(open(os.path.join(tmp, "r.json")))
        if len(rows) != 1 or rows[0]["particles"] != 1000 or rows[0]["dimension"] != 1:
            fail("bench rhs --json: %r" % rows)
        # Again: the results exist, refused without -f (exit 3, untouched), replaced with it.
        before = tree(tmp)
        code, _, err = sphark(rhs + ["--csv", "r.csv", "--json", "r.json"], tmp)
        if code != 3 or "r.csv" not in err or "already exists" not in err:
            fail("bench rhs onto existing results without -f: exit %s (expected 3): %s" % (code, err))
        if tree(tmp) != before:
            fail("bench rhs without -f changed files")
        os.utime(os.path.join(tmp, "r.csv"), ns=(1_000_000_000, 1_000_000_000))
        code, _, err = sphark(rhs + ["--csv", "r.csv", "--json", "r.json", "-f"], tmp)
        if code != 0 or os.stat(os.path.join(tmp, "r.csv")).st_mtime_ns == 1_000_000_000:
            fail("bench rhs -f: exit %s, r.csv rewritten: %s" % (code, err))
    code, out, err = sphark(["bench", "kernels", "--reference", "1.3"], tmp)
    lines = out.splitlines()
    if code != 0 or not lines or not lines[0].startswith("kernel,dimension,integral") or len(lines) != 1 + 3 * 5:
        fail("bench kernels: exit %s, %d lines: %s" % (code, len(lines), err))
    code, _, err = sphark(RUN + ["--threads", "0"], tmp)
    if code != 0 or not os.path.exists(os.path.join(tmp, "out.h5")):
        fail("run --threads 0: exit %s: %s" % (code, err))
    code, out, err = sphark(["compare", "st.h5", "--window", "-0.25", "0.25"], tmp)
    rows = [l for l in out.splitlines() if not l.startswith("#")]
    if code != 0 or len(rows) != 2 or "-0.25 <= x <= 0.25" not in out:
        fail("compare --window -0.25 0.25: exit %s, rows %r: %s" % (code, rows, err))
    code, out, err = sphark(STAB + ["--csv", "s.csv"], tmp)
    if code != 0 or open(os.path.join(tmp, "s.csv")).read() != out:
        fail("bench stability --parts long --csv: exit %s: %s" % (code, err))
    print("accepted: bench rhs --counts 1e3 (CSV, JSON, refused then replaced with -f), bench kernels, "
          "run --threads 0, compare --window, bench stability --csv")


def test_out_of_memory(tmp):
    """An exception no check anticipates (here std::bad_alloc: 1e7 particles, a valid count,
    under a 400 MB address-space limit) ends with the documented last resort: one line, exit 4,
    not std::terminate's abort (exit 134 / SIGABRT)."""
    import resource

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (400 << 20, 400 << 20))

    p = subprocess.run([SPHARK, "bench", "rhs", "--dims", "1", "--counts", "1e7", "--threads", "1", "--repeats", "1"],
                       cwd=tmp, capture_output=True, text=True, timeout=120, preexec_fn=limit)
    msg = p.stderr.strip()
    if p.returncode != 4 or msg != "sphark: out of memory":
        fail("bench rhs beyond the memory limit: exit %d (expected 4), stderr %r" % (p.returncode, msg))
    print("out of memory: exit %d, %r" % (p.returncode, msg))


if __name__ == "__main__":
    with tempfile.TemporaryDirectory(prefix="sphark-cli-args-") as tmp:
        globals()["test_" + NAME](tmp)
    if FAILURES:
        print("%s: %d failure(s)" % (NAME, len(FAILURES)))
        sys.exit(1)
    print("PASS", NAME)
