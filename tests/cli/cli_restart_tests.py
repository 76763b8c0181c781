#!/usr/bin/python3
"""Restart of every scene (issue 15): `sphark run CASE --restart OUT.h5` continues walls (Monaghan,
Morris with their evolving density and energy), inflow/outflow buffers, re-entry and gas that
crossed a periodic seam bitwise as an uninterrupted run does, and refuses a restart point that
is not a state of the case.

    cli_restart_tests.py SPHARK_EXE SOURCE_DIR TEST_NAME

TEST_NAME is bitwise_CASE_METHOD (CASE one of cases/*.toml without .toml or of DERIVED, METHOD rk2 or arkode,
ARKODE in fixed-step mode), bad_point_gas or bad_point_boundary. Each test works in a fresh
temporary directory and exits 1 with a message on the first failure.
Needs Debian's /usr/bin/python3 with h5py and numpy.
"""
import os
import shutil
import subprocess
import sys
import tempfile

import h5py
import numpy as np

SPHARK, SRC, NAME = sys.argv[1], sys.argv[2], sys.argv[3]
METHODS = {
    "rk2": ["--set", "integrator.method=rk2"],
    "arkode": ["--set", "integrator.method=arkode", "--set", "integrator.mode=fixed"],
}
# Reduced particle counts and end times: a test runs in seconds, and each scene still does what
# a restart must carry over before and after the restart time (t = 0.05): the Morris walls' ρ
# and E change from the first step, and particles enter, leave and re-enter (checked below).
SMALL = {
    "wall_morris_2d": ["--set", "particles.count=2600"],
    "wall_monaghan_2d": ["--set", "particles.count=2600"],
    "channel_subsonic_2d": ["--set", "particles.count=2000"],
    "reentry_2d": ["--set", "particles.count=2000"],
    "wall_morris_1d": ["--set", "particles.count=200"],
    "wall_monaghan_1d": ["--set", "particles.count=200"],
    "channel_subsonic_1d": ["--set", "particles.count=100"],
    "reentry_1d": ["--set", "particles.count=100"],
}
# Derived scenes: (case file, edit of its text). An oblique flow through a re-entry channel
# carries gas across the periodic seam of y before the restart: positions that the snapshot
# wraps into the domain and the state does not (the boundary group's unwrapped_position).
# Gas only, the same: a periodic sound wave advected across its seam (the snapshot's boundary
# group then holds only those positions).
DERIVED = {"reentry_oblique_2d": ("reentry_2d", ("velocity = [0.5, 0.0]", "velocity = [0.5, 0.3]")),
           "sound_wave_advected_1d": ("sound_wave_1d", ("pressure = 0.6\n", "pressure = 0.6\nvelocity = [0.5]\n"))}
SMALL["reentry_oblique_2d"] = SMALL["reentry_2d"]
SMALL["sound_wave_advected_1d"] = []
T_RESTART, TIMES = 0.05, "[0.05, 0.1, 0.15]"


def case_path(tmp, case):
    if case not in DERIVED:
        return os.path.join(SRC, "cases", case + ".toml")
    base, (old, new) = DERIVED[case]
    text = open(os.path.join(SRC, "cases", base + ".toml")).read()
    if old not in text:
        fail("test bug: %r not in %s.toml" % (old, base))
    path = os.path.join(tmp, case + ".toml")
    with open(path, "w") as f:
        f.write(text.replace(old, new))
    return path


# fail() and run() ("sphark run ARGS") are cli_tests.py's: SPHARK_CLI_KEEP_GOING works here too.
import cli_tests as base  # noqa: E402
from cli_tests import fail, run  # noqa: E402


def names(f):
    return sorted(f["snapshots"], key=lambda s: (len(s), s))


def contents(group):
    """{path: array or attribute value} of every dataset and attribute under a snapshot group."""
    out = {"@" + k: v for k, v in group.attrs.items()}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            out[name] = obj[()]
        for k, v in obj.attrs.items():
            out[name + "@" + k] = v
    group.visititems(visit)
    return out


def same(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


# ----------------------------------------------------------------------------------------
def bitwise_test(tmp, case, method):
    path = case_path(tmp, case)
    sets = SMALL[case] + METHODS[method]
    times = ["--set", "output.times=" + TIMES]
    for out, t in [("full.h5", TIMES), ("first.h5", "[%g]" % T_RESTART)]:
        code, _, err = run([path, "-q", "-o", out] + sets + ["--set", "output.times=" + t], tmp)
        if code != 0:
            fail("%s: exit %d: %s" % (out, code, err))
    first = os.path.join(tmp, "first.h5")
    before = open(first, "rb").read()
    code, _, err = run([path, "-o", "second.h5", "--restart", "first.h5"] + sets + times, tmp)
    print(err.strip())
    if code != 0:
        fail("restart: exit %d: %s" % (code, err))
    code, _, err = run([path, "-q", "-o", "from0.h5", "--restart", "first.h5", "--restart-snapshot", "0"] + sets + times,
                       tmp)
    if code != 0:
        fail("restart from snapshot 0: exit %d: %s" % (code, err))
    if open(first, "rb").read() != before:
        fail("the restart changed its input file first.h5")
    compared = 0
    with h5py.File(os.path.join(tmp, "full.h5"), "r") as F:
        full = {float(F["snapshots"][n].attrs["time"]): F["snapshots"][n] for n in names(F)}
        for name, expect in [("from0.h5", [0.0, 0.05, 0.1, 0.15]), ("second.h5", [0.05, 0.1, 0.15])]:
            with h5py.File(os.path.join(tmp, name), "r") as S:
                got = [S["snapshots"][n] for n in names(S)]
                if [float(g.attrs["time"]) for g in got] != expect:
                    fail("%s: snapshot times %s, expected %s" % (name, [float(g.attrs["time"]) for g in got], expect))
                for g in got:
                    t = float(g.attrs["time"])
                    a, b = contents(g), contents(full[t])
                    if "boundary" not in g:
                        fail("%s t = %g: the restarted snapshot has no boundary group" % (name, t))
                    if sorted(a) != sorted(b):
                        fail("%s t = %g: the restarted snapshot has %s, the uninterrupted one %s" %
                             (name, t, sorted(a), sorted(b)))
                    for k in a:
                        if not same(a[k], b[k]):
                            diff = ""
                            if np.asarray(a[k]).shape == np.asarray(b[k]).shape and np.asarray(a[k]).dtype.kind == "f":
                                diff = " (max |difference| %g)" % np.max(np.abs(np.asarray(a[k]) - np.asarray(b[k])))
                            fail("%s t = %g: %s differs from the uninterrupted run%s" % (name, t, k, diff))
                        compared += 1
                for k in ["step", "dt", "time", "mass", "energy", "momentum"]:
                    sa, sb = S["diagnostics"][k][()], F["diagnostics"][k][()]
                    if not same(sa, sb[len(sb) - len(sa):]):
                        fail("%s: diagnostics %s differs from the uninterrupted run's last %d rows" % (name, k, len(sa)))
                last_ids = np.concatenate([got[-1]["id"][()], got[-1]["boundary/id"][()]])
        # The restart carried boundary state over that matters: Morris walls whose ρ changed
        # since the start, or particles created after the restart time (new ids from next_id).
        with h5py.File(first, "r") as R:
            r = R["snapshots"][names(R)[-1]]
            b0 = R["snapshots"][names(R)[0]]["boundary"]
            rb = r["boundary"]
            ids = last_ids
            moved_walls = int(np.count_nonzero(rb["wall_density"][()] != b0["wall_density"][()]))
            zone = len(rb["id"])
            new_ids = int(np.count_nonzero(ids >= int(rb.attrs["next_id"])))
            unwrapped = len(rb["unwrapped_index"])
        if case.startswith("wall_morris") and moved_walls == 0:
            fail("test bug: no Morris wall particle's density changed before the restart")
        if (case.startswith("channel") or case.startswith("reentry")) and new_ids == 0:
            fail("test bug: no particle was created after the restart")
        if case.startswith("channel") and zone == 0:
            fail("test bug: no inflow or buffer particle at the restart")
        if case in DERIVED and unwrapped == 0:
            fail("test bug: no gas particle had crossed the periodic seam at the restart")
    print("%s %s: %d datasets and attributes of 7 snapshots (from t = 0.05 and from t = 0) bitwise identical "
          "to the uninterrupted run "
          "(at the restart: %d Morris wall densities changed, %d zone particles, %d gas positions unwrapped; "
          "%d particles created after it)" % (case, method, compared, moved_walls, zone, unwrapped, new_ids))


# ----------------------------------------------------------------------------------------
def make_first(tmp, case, extra=()):
    path = os.path.join(SRC, "cases", case + ".toml")
    code, _, err = run([path, "-q", "-f", "-o", "first.h5", "--set", "output.times=[0.05]"] + SMALL.get(case, []) +
                       list(extra), tmp)
    if code != 0:
        fail("%s: exit %d: %s" % (case, code, err))
    return path


def refused(tmp, path, label, edit, must, sets=(), snapshot=None):
    """A copy of first.h5 edited by edit(h5py.File) is refused: exit 2, each of `must` in the
    message, no output created, the copy untouched."""
    bad = os.path.join(tmp, "bad.h5")
    shutil.copy(os.path.join(tmp, "first.h5"), bad)
    if edit:
        with h5py.File(bad, "r+") as f:
            edit(f)
    before = open(bad, "rb").read()
    args = [path, "-q", "-o", "out.h5", "--restart", "bad.h5"] + list(sets)
    if snapshot is not None:
        args += ["--restart-snapshot", str(snapshot)]
    code, _, err = run(args, tmp)
    print("%s: exit %d: %s" % (label, code, err.strip()))
    if code != 2:
        fail("%s: exit %d, expected 2: %s" % (label, code, err))
    for m in must:
        if m not in err:
            fail("%s: the message does not say %r: %s" % (label, m, err))
    if len(err.strip().splitlines()) != 1:
        fail("%s: the message is not one line: %s" % (label, err))
    if os.path.exists(os.path.join(tmp, "out.h5")) or os.path.exists(os.path.join(tmp, "out.xmf")):
        fail("%s: an output was created" % label)
    if open(bad, "rb").read() != before:
        fail("%s: the restart file was changed" % label)


def set_value(dataset, index, value):
    def edit(f):
        g = f["snapshots"][names(f)[-1]]
        d = g[dataset][()]
        d.flat[index] = value
        g[dataset][...] = d
    return edit


def set_time(value):
    def edit(f):
        f["snapshots"][names(f)[-1]].attrs["time"] = value
    return edit


def test_bad_point_gas(tmp):
    """Gas only: a NaN time gave exit 0 and snapshots at t = NaN; bad fields the first step."""
    path = make_first(tmp, "shock_tube_1d", ["--set", "particles.count=200"])
    small = ["--set", "particles.count=200", "--set", "output.times=[0.05, 0.1]"]
    last = "/snapshots/000001"
    refused(tmp, path, "NaN time", set_time(float("nan")), ["bad.h5", "snapshot 1", last, "time = nan", "finite"], small)
    refused(tmp, path, "infinite time", set_time(float("inf")), ["snapshot 1", "time = inf"], small)
    refused(tmp, path, "negative time", set_time(-0.5), ["snapshot 1", "time = -0.5", "0 .. 0.1"], small)
    refused(tmp, path, "time beyond the case's output times", None, ["snapshot 1", "time = 0.05", "0 .. 0.02"],
            ["--set", "particles.count=200", "--set", "output.times=[0.01, 0.02]"])
    with h5py.File(os.path.join(tmp, "first.h5"), "r") as f:
        pid = int(f["snapshots/000001/id"][3])
    for dset, index, value, words in [("density", 3, float("nan"), ["nan", "finite and > 0"]),
                                      ("density", 3, -1.0, ["-1", "> 0"]),
                                      ("internal_energy", 3, -2.0, ["-2", ">= 0"]),
                                      ("mass", 3, 0.0, ["has 0", "> 0"]),
                                      ("velocity", 3, float("inf"), ["inf", "finite"]),
                                      ("position", 3, float("nan"), ["nan"])]:
        refused(tmp, path, "%s = %g" % (dset, value), set_value(dset, index, value),
                ["bad.h5", "snapshot 1", last + "/" + dset, "particle id %d" % pid] + words, small)
    # The restart point is checked, not the others: snapshot 0 of a file whose last is bad.
    code, _, err = run([path, "-q", "-o", "from0.h5", "--restart", "bad.h5", "--restart-snapshot", "0"] + small, tmp)
    if code != 0:
        fail("restart from the good snapshot 0 of a file with a bad last one: exit %d: %s" % (code, err))


def test_bad_point_boundary(tmp):
    """Scenes with boundaries: the boundary group is needed and checked; the boundary
    parameters a side saved must be the case's."""
    small = ["--set", "output.times=[0.05, 0.1]"]
    path = make_first(tmp, "wall_morris_1d")
    sets = SMALL["wall_morris_1d"] + small
    group = "/snapshots/000001/boundary"
    refused(tmp, path, "NaN time (Morris walls)", set_time(float("nan")), ["snapshot 1", "time = nan"], sets)
    refused(tmp, path, "no boundary group", lambda f: f["snapshots"][names(f)[-1]].__delitem__("boundary"),
            ["bad.h5", "snapshot 1", group, "missing"], sets)
    with h5py.File(os.path.join(tmp, "first.h5"), "r") as f:
        wid = int(f["snapshots/000001/boundary/wall_id"][2])
    refused(tmp, path, "NaN wall density", set_value("boundary/wall_density", 2, float("nan")),
            ["snapshot 1", group + "/wall_density", "particle id %d" % wid, "nan"], sets)
    refused(tmp, path, "negative wall energy", set_value("boundary/wall_internal_energy", 2, -1.0),
            ["snapshot 1", group + "/wall_internal_energy", "-1", ">= 0"], sets)

    def drop_wall(f):
        b = f["snapshots"][names(f)[-1]]["boundary"]
        for k in ["wall_id", "wall_density", "wall_internal_energy"]:
            d = b[k][()]
            del b[k]
            b[k] = d[:-1]
    refused(tmp, path, "a Morris wall particle missing", drop_wall, [group + "/wall_id", "Morris wall"], sets)

    def drop_gas(f):
        g = f["snapshots"][names(f)[-1]]
        for k in ["position", "velocity", "density", "internal_energy", "pressure", "mass", "id"]:
            d = g[k][()]
            del g[k]
            g[k] = d[:-1]
    refused(tmp, path, "a gas particle missing (walls)", drop_gas, ["snapshot 1", "ids or masses"], sets)
    # The save hooks: [boundary.*] parameters the particles were made with.
    path = make_first(tmp, "wall_monaghan_1d")
    refused(tmp, path, "another Monaghan D", None, ["x_min (monaghan)", "D = ", "in the file", "in the case"],
            SMALL["wall_monaghan_1d"] + small + ["--set", "boundary.monaghan.D=3.0"])
    path = make_first(tmp, "channel_subsonic_1d")
    sets = SMALL["channel_subsonic_1d"] + small
    refused(tmp, path, "another inflow velocity", None, ["x_min (inflow)", "inflow_velocity_x = 0.5 in the file"],
            sets + ["--set", "boundary.inflow.velocity=[0.6]"])
    with h5py.File(os.path.join(tmp, "first.h5"), "r") as f:
        b = f["snapshots/000001/boundary"]
        zid, next_id = int(b["id"][0]), int(b.attrs["next_id"])
    refused(tmp, path, "NaN zone density", set_value("boundary/density", 0, float("nan")),
            [group + "/density", "particle id %d" % zid, "nan"], sets)
    refused(tmp, path, "bad kind", set_value("boundary/kind", 0, 7), [group + "/kind", "kind 7"], sets)
    refused(tmp, path, "bad owner", set_value("boundary/owner", 0, 5), [group + "/owner", "owner 5"], sets)

    def lower_next_id(f):
        f["snapshots"][names(f)[-1]]["boundary"].attrs["next_id"] = np.int64(1)
    refused(tmp, path, "next_id below the ids", lower_next_id, [group, "next_id = 1"], sets)
    print("a restart point of a scene with boundaries is checked (next id there %d)" % next_id)


if __name__ == "__main__":
    with tempfile.TemporaryDirectory(prefix="sphark-restart-") as tmp:
        if NAME.startswith("bitwise_"):
            case, _, method = NAME[len("bitwise_"):].rpartition("_")
            bitwise_test(tmp, case, method)
        else:
            globals()["test_" + NAME](tmp)
    if base.FAILURES:  # only with SPHARK_CLI_KEEP_GOING: else fail() has exited
        print("%s: %d failure(s)" % (NAME, len(base.FAILURES)))
        sys.exit(1)
    print("PASS", NAME)
