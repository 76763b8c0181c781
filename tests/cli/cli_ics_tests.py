#!/usr/bin/python3
"""User initial conditions (issue 15, part 6): [initial] file = an HDF5 file (a sphark-1 output
or the minimal layout) and [[regions]] fields given as muparser expressions.

    cli_ics_tests.py SPHARK_EXE SOURCE_DIR TEST_NAME

Each test works in a fresh temporary directory and fails with a message (exit 1).
Needs Debian's /usr/bin/python3 with h5py and numpy.
"""
import os
import subprocess
import sys
import tempfile

import h5py
import numpy as np

SPHARK, SRC, NAME = sys.argv[1], sys.argv[2], sys.argv[3]
FIELDS = ["position", "velocity", "density", "internal_energy", "pressure", "mass", "id"]

# A small 2D periodic box with two regions (a pressure jump, a velocity): short runs.
HEAD_2D = """dimension = 2
gamma = 1.4
[domain]
min = [-0.5, -0.5]
max = [0.5, 0.5]
[boundary]
x = "periodic"
y = "periodic"
[integrator]
method = "{method}"
[output]
times = [0.01, 0.02]
"""
REGIONS_2D = """[particles]
count = 400
[[regions]]
min = [-0.5, -0.5]
max = [0.0, 0.5]
density = 1.0
pressure = 1.0
velocity = [0.1, -0.05]
[[regions]]
min = [0.0, -0.5]
max = [0.5, 0.5]
density = 1.0
pressure = 0.5
"""
# 1D, free ends: the paper's Riemann problem, 200 particles.
HEAD_1D = """dimension = 1
gamma = 1.6666666666666667
[domain]
min = [-1.0]
max = [1.0]
[integrator]
method = "{method}"
[output]
times = [0.02, 0.04]
"""
REGIONS_1D = """[particles]
count = 200
[[regions]]
min = [-1.0]
max = [0.0]
density = 1.0
pressure = 1.0
[[regions]]
min = [0.0]
max = [1.0]
density = 1.0
pressure = 0.1
"""


# fail() and run() ("sphark run ARGS") are cli_tests.py's: SPHARK_CLI_KEEP_GOING works here too.
import cli_tests as base  # noqa: E402
from cli_tests import fail, run  # noqa: E402


def write(path, text):
    with open(path, "w") as f:
        f.write(text)
    return path


def snapshots(path):
    with h5py.File(path, "r") as f:
        names = sorted(f["snapshots"], key=lambda s: (len(s), s))
        return [(f["snapshots"][n].attrs["time"], {k: f["snapshots"][n][k][()] for k in FIELDS}) for n in names]


def run_ok(tmp, case, out, extra=(), quiet=True):
    code, _, err = run([case, "-o", out] + (["-q"] if quiet else []) + list(extra), tmp)
    if code != 0:
        fail(f"{case}: exit {code}, expected 0: {err.strip()}")
    return err


def same_bits(a, b):
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def compare_runs(a, b, what):
    sa, sb = snapshots(a), snapshots(b)
    if len(sa) != len(sb):
        fail(f"{what}: {len(sa)} snapshots against {len(sb)}")
    for k, ((ta, fa), (tb, fb)) in enumerate(zip(sa, sb)):
        if ta != tb:
            fail(f"{what}: snapshot {k} at t = {tb}, expected {ta}")
        for name in FIELDS:
            if not same_bits(fa[name], fb[name]):
                diff = np.max(np.abs(fa[name].astype(float) - fb[name].astype(float))) if fa[name].shape == fb[name].shape else "shape"
                fail(f"{what}: snapshot {k} dataset {name} differs (max |diff| {diff})")


# ------------------------------------------------------------------------------------------ (a)

def roundtrip(tmp, method):
    """A run from snapshot 0 of a run is, bitwise, that run (1D free ends and 2D periodic)."""
    for label, head, regions in (("1d", HEAD_1D, REGIONS_1D), ("2d", HEAD_2D, REGIONS_2D)):
        head = head.format(method=method)
        first = write(os.path.join(tmp, f"first_{label}.toml"), head + regions)
        run_ok(tmp, first, f"first_{label}.h5")
        again = write(os.path.join(tmp, f"again_{label}.toml"), head + f'[initial]\nfile = "first_{label}.h5"\n')
        run_ok(tmp, again, f"again_{label}.h5")
        compare_runs(os.path.join(tmp, f"first_{label}.h5"), os.path.join(tmp, f"again_{label}.h5"),
                     f"{method} {label}: run from snapshot 0 against the run that wrote it")
        if label == "1d":
            continue  # free ends: by the last snapshot the gas has expanded beyond the domain
        # initial.snapshot = -1: the last snapshot is the start (at t = 0): its state is snapshot 0.
        last = write(os.path.join(tmp, f"last_{label}.toml"),
                     head + f'[initial]\nfile = "first_{label}.h5"\nsnapshot = -1\n')
        run_ok(tmp, last, f"last_{label}.h5")
        s_first, s_last = snapshots(os.path.join(tmp, f"first_{label}.h5")), snapshots(os.path.join(tmp, f"last_{label}.h5"))
        if s_last[0][0] != 0.0:
            fail(f"{label}: a run from the last snapshot starts at t = {s_last[0][0]}, expected 0")
        for name in ("velocity", "density", "internal_energy", "mass", "id"):
            if not same_bits(s_last[0][1][name], s_first[-1][1][name]):
                fail(f"{label}: initial.snapshot = -1: snapshot 0 {name} is not the file's last snapshot's")


def test_file_roundtrip_rk2(tmp):
    roundtrip(tmp, "rk2")


def test_file_roundtrip_arkode_fixed(tmp):
    roundtrip(tmp, "arkode")


def cubic_spline_2d(q):
    s = 10.0 / (7.0 * np.pi)
    return s * np.where(q < 1, 1 - 1.5 * q**2 + 0.75 * q**3, np.where(q < 2, 0.25 * (2 - q) ** 3, 0.0))


def test_file_minimal_layout(tmp):
    """Root datasets written by h5py: no density (SPH summation), pressure; h = h_factor (V/n)^(1/D)."""
    n1 = 20
    dx = 1.0 / n1
    c = -0.5 + (np.arange(n1) + 0.5) * dx
    X, Y = np.meshgrid(c, c, indexing="ij")
    rng = np.random.default_rng(3)
    pos = np.column_stack([X.ravel(), Y.ravel()]) + rng.uniform(-0.1, 0.1, (n1 * n1, 2)) * dx
    n = len(pos)
    mass = np.full(n, dx * dx) * (1 + 0.1 * rng.uniform(size=n))
    pressure = 1.0 + 0.5 * pos[:, 0]
    vel = np.column_stack([0.1 * pos[:, 1], -0.1 * pos[:, 0]])
    with h5py.File(os.path.join(tmp, "ics.h5"), "w") as f:
        f["position"], f["velocity"], f["mass"], f["pressure"] = pos, vel, mass, pressure
    case = write(os.path.join(tmp, "min.toml"), HEAD_2D.format(method="rk2") + '[initial]\nfile = "ics.h5"\n')
    err = run_ok(tmp, case, "min.h5", ["--set", "output.times=[0.001]"], quiet=False)
    h = 1.3 * dx
    with h5py.File(os.path.join(tmp, "min.h5"), "r") as f:
        s = f["snapshots/000000"]
        if not np.array_equal(s["position"][()], pos) or not np.array_equal(s["mass"][()], mass):
            fail("minimal layout: positions or masses of snapshot 0 are not the file's")
        if not np.array_equal(s["id"][()], np.arange(n)):
            fail("minimal layout without id: ids are not 0 .. n-1")
        if not np.array_equal(s["velocity"][()], vel):
            fail("minimal layout: velocities of snapshot 0 are not the file's")
        # The summation density with the periodic seam, computed here independently.
        d = pos[:, None, :] - pos[None, :, :]
        d -= np.round(d)  # minimum image in the unit box
        rho = (mass[None, :] * cubic_spline_2d(np.sqrt((d**2).sum(-1)) / h) / h**2).sum(1)
        if not np.allclose(s["density"][()], rho, rtol=1e-12, atol=0):
            fail(f"minimal layout: density is not the SPH summation (max rel diff "
                 f"{np.max(np.abs(s['density'][()] / rho - 1))})")
        if not np.allclose(s["pressure"][()], pressure, rtol=1e-12, atol=0):
            fail("minimal layout: pressure of snapshot 0 is not the file's")
    if f"h {h:g}," not in err:
        fail(f"minimal layout: the log does not report h = 1.3 (V/n)^(1/2) = {h}: {err.strip()}")
    # particles.h overrides it.
    err = run_ok(tmp, case, "min_h.h5", ["--set", "output.times=[0.001]", "--set", "particles.h=0.08"], quiet=False)
    if "h 0.08" not in err:
        fail(f"particles.h = 0.08 is not the run's h: {err.strip()}")


def write_minimal(path, n=16, dim=2, **datasets):
    """A valid minimal-layout file in the unit box [-0.5, 0.5]^dim, with `datasets` replaced
    (None: left out)."""
    rng = np.random.default_rng(1)
    base = {
        "position": rng.uniform(-0.45, 0.45, (n, dim)),
        "velocity": np.zeros((n, dim)),
        "mass": np.full(n, 1.0 / n),
        "density": np.ones(n),
        "pressure": np.ones(n),
        "id": np.arange(n, dtype=np.int64),
    }
    base.update(datasets)
    with h5py.File(path, "w") as f:
        for k, v in base.items():
            if v is not None:
                f[k] = v


def test_file_bad(tmp):
    """Bad initial-condition files: exit 2, the message names the file and the dataset (and the
    particle), nothing is created."""
    n = 16
    bad_pos = np.random.default_rng(1).uniform(-0.45, 0.45, (n, 2))
    bad_pos[5, 0] = 0.7
    nan_vel = np.zeros((n, 2))
    nan_vel[3, 1] = np.nan
    neg_mass = np.full(n, 1.0 / n)
    neg_mass[7] = -1.0
    dup = np.arange(n, dtype=np.int64)
    dup[9] = 2
    zero_rho = np.ones(n)
    zero_rho[4] = 0.0
    neg_p = np.ones(n)
    neg_p[11] = -0.5
    cases = [
        ("missing_dataset", dict(velocity=None), ["/velocity", "missing"]),
        ("wrong_shape", dict(mass=np.ones(n + 1)), ["/mass", "shape (17)", "expected (16)"]),
        ("nan", dict(velocity=nan_vel), ["/velocity", "particle 3", "nan", "finite"]),
        ("negative_mass", dict(mass=neg_mass), ["/mass", "particle 7", "-1", "> 0"]),
        ("outside", dict(position=bad_pos), ["/position", "particle 5", "0.7", "outside the domain"]),
        ("duplicate_ids", dict(id=dup), ["/id", "particle 9", "= 2", "unique"]),
        ("dimension", dict(position=np.zeros((n, 3)), velocity=np.zeros((n, 3))), ["/position", "3D", "dimension = 2"]),
        ("integer_mass", dict(mass=np.ones(n, dtype=np.int64)), ["/mass", "floating-point"]),
        ("zero_density", dict(density=zero_rho), ["/density", "particle 4", "> 0"]),
        ("negative_pressure", dict(pressure=neg_p), ["/pressure", "particle 11", "-0.5", ">= 0"]),
        ("no_thermo", dict(pressure=None), ["/pressure", "internal_energy"]),
    ]
    head = HEAD_2D.format(method="rk2").replace('x = "periodic"\ny = "periodic"\n', "")  # free: "outside" is an error
    # A shape stated beyond what sphark indexes (2^40 particles, never written: no storage):
    # refused by name before a buffer is sized from it (before: a 16 TiB allocation).
    huge = ("huge_shape", None, ["/position", "2^32"])
    for label, datasets, expected in cases + [("not_hdf5", None, ["not an HDF5 file"]), ("missing_file", None, ["no such file"]), huge]:
        ics = os.path.join(tmp, f"{label}.h5")
        if label == "huge_shape":
            write_minimal(ics, n=n, position=None)
            with h5py.File(ics, "r+") as f:
                f.create_dataset("position", shape=(2**40, 2), dtype="f8")
        elif label == "not_hdf5":
            write(ics, "position,velocity\n1,2\n")
        elif datasets is not None:
            write_minimal(ics, n=n, **datasets)
        case = write(os.path.join(tmp, f"{label}.toml"), head + f'[initial]\nfile = "{label}.h5"\n')
        before = sorted(os.listdir(tmp))
        code, _, err = run([case, "-o", f"out_{label}.h5"], tmp)
        if code != 2:
            fail(f"{label}: exit {code}, expected 2: {err.strip()}")
        line = err.strip()
        for word in [f"{label}.h5"] + expected:
            if word not in line:
                fail(f"{label}: the message does not say {word!r}: {line}")
        if len(line.splitlines()) != 1:
            fail(f"{label}: the message is not one line: {line}")
        if sorted(os.listdir(tmp)) != before:
            fail(f"{label}: files were created: {sorted(set(os.listdir(tmp)) - set(before))}")

    # A sphark-1 file: a snapshot it does not have; and a file of another dimension.
    first = write(os.path.join(tmp, "first.toml"), HEAD_1D.format(method="rk2") + REGIONS_1D)
    run_ok(tmp, first, "first.h5")
    for label, text, expected in (
        ("snapshot", HEAD_1D.format(method="rk2") + '[initial]\nfile = "first.h5"\nsnapshot = 7\n',
         ["first.h5", "initial.snapshot = 7", "3 snapshots"]),
        ("sphark_dimension", HEAD_2D.format(method="rk2") + '[initial]\nfile = "first.h5"\n',
         ["first.h5", "1D", "dimension = 2"]),
        ("with_regions", HEAD_1D.format(method="rk2") + '[initial]\nfile = "first.h5"\n' + REGIONS_1D.replace("[particles]\ncount = 200\n", ""),
         ["regions", "not with initial.file"]),
        ("with_count", HEAD_1D.format(method="rk2") + '[initial]\nfile = "first.h5"\n[particles]\ncount = 200\n',
         ["particles.count", "not with initial.file"]),
        ("with_walls", HEAD_1D.format(method="rk2") + '[boundary]\nx = "monaghan"\n[initial]\nfile = "first.h5"\n',
         ["initial.file", "monaghan", "not supported"]),
    ):
        case = write(os.path.join(tmp, f"{label}.toml"), text)
        before = sorted(os.listdir(tmp))
        code, _, err = run([case, "-o", f"out_{label}.h5"], tmp)
        if code != 2:
            fail(f"{label}: exit {code}, expected 2: {err.strip()}")
        for word in expected:
            if word not in err:
                fail(f"{label}: the message does not say {word!r}: {err.strip()}")
        if sorted(os.listdir(tmp)) != before:
            fail(f"{label}: files were created")


# ------------------------------------------------------------------------------------------ (b)

def test_expressions_constant(tmp):
    """density = "1.0" (and the other fields as constant strings) give bitwise the particles and
    the run of the numbers."""
    numbers = HEAD_2D.format(method="rk2") + REGIONS_2D
    strings = (numbers.replace("density = 1.0", 'density = "1.0"')
               .replace("pressure = 1.0", 'pressure = "1.0"')
               .replace("pressure = 0.5", 'pressure = "0.5"')
               .replace("velocity = [0.1, -0.05]", 'velocity = ["0.1", -0.05]'))
    if strings.count('"') < 8:
        fail("test set-up: the string case has no expressions")
    run_ok(tmp, write(os.path.join(tmp, "numbers.toml"), numbers), "numbers.h5")
    run_ok(tmp, write(os.path.join(tmp, "strings.toml"), strings), "strings.h5")
    compare_runs(os.path.join(tmp, "numbers.h5"), os.path.join(tmp, "strings.h5"), "constant expressions against numbers")


def test_expressions_fields(tmp):
    """p_i = f(x_i), u_i = g(x_i) at set-up; a non-constant density: rho_i = f(x_i), m_i / rho_i
    one value per region (its cell volume)."""
    text = HEAD_2D.format(method="rk2") + """[particles]
count = 400
[[regions]]
min = [-0.5, -0.5]
max = [0.5, 0.5]
centre = [0.1, -0.2]
density = "1 + 0.5*x"
pressure = "5 + 12.5*r^2"
velocity = ["-y", "r < 0.2 ? x : 0"]
"""
    run_ok(tmp, write(os.path.join(tmp, "expr.toml"), text), "expr.h5", ["--set", "output.times=[0.001]"])
    s = snapshots(os.path.join(tmp, "expr.h5"))[0][1]
    x, y = s["position"][:, 0], s["position"][:, 1]
    r = np.hypot(x - 0.1, y + 0.2)
    if len(x) != 400:
        fail(f"expected 400 particles, got {len(x)}")
    for name, got, want in (("pressure", s["pressure"], 5 + 12.5 * r**2), ("density", s["density"], 1 + 0.5 * x),
                            ("velocity x", s["velocity"][:, 0], -y),
                            ("velocity y", s["velocity"][:, 1], np.where(r < 0.2, x, 0.0))):
        if not np.allclose(got, want, rtol=1e-13, atol=0):
            fail(f"{name} at set-up is not the expression at the particles (max |diff| {np.max(np.abs(got - want))})")
    cell = s["mass"] / s["density"]
    if not np.allclose(cell, 1.0 / 400, rtol=1e-13, atol=0):
        fail(f"m_i / rho_i is not the cell volume 1/400: {cell.min()} .. {cell.max()}")


def test_expressions_bad(tmp):
    """Expression errors: exit 2, the message names the key, the expression and the position."""
    base = HEAD_2D.format(method="rk2") + REGIONS_2D
    for label, old, new, expected in (
        ("syntax", "pressure = 1.0", 'pressure = "5 + * r"', ["regions.0.pressure", "5 + * r"]),
        ("unknown_variable", "pressure = 1.0", 'pressure = "1 + z"', ["regions.0.pressure", '"z"', "variables: x, y, r, t"]),
        ("nan", "pressure = 1.0", 'pressure = "sqrt(x)"', ["regions.0.pressure", "sqrt(x)", "x = (", "finite"]),
        ("density", "density = 1.0", 'density = "x + 0.25"', ["regions.0.density", "x + 0.25", "x = (", "> 0"]),
        ("negative_pressure", "pressure = 0.5", 'pressure = "x - 0.25"', ["regions.1.pressure", "x - 0.25", "x = (", ">= 0"]),
        ("velocity", "velocity = [0.1, -0.05]", 'velocity = ["sqrt(x)", 0]', ["regions.0.velocity.0", "x = (", "finite"]),
        # Fine at the sample points of the mean, not at the particle at the centre: the set-up's check.
        ("particle", "pressure = 1.0", 'pressure = "r < 0.001 ? -1 : 1"\ncentre = [-0.475, -0.475]',
         ["regions.0.pressure", "at particle 0, x = (-0.475, -0.475), r = ", "gives -1", ">= 0"]),
        ("centre_alone", "velocity = [0.1, -0.05]", "centre = [0.0, 0.0]", ["regions.0.centre", "only for fields given as expressions"]),
    ):
        if old not in base:
            fail(f"test set-up: {old!r} not in the case")
        case = write(os.path.join(tmp, f"{label}.toml"), base.replace(old, new, 1))
        before = sorted(os.listdir(tmp))
        code, _, err = run([case, "-o", f"out_{label}.h5"], tmp)
        if code != 2:
            fail(f"{label}: exit {code}, expected 2: {err.strip()}")
        for word in [f"{label}.toml"] + expected:
            if word not in err:
                fail(f"{label}: the message does not say {word!r}: {err.strip()}")
        if len(err.strip().splitlines()) != 1:
            fail(f"{label}: the message is not one line: {err.strip()}")
        if sorted(os.listdir(tmp)) != before:
            fail(f"{label}: files were created")


def test_gresho_setup(tmp):
    """cases/gresho_2d.toml sets up the Gresho-Chan vortex: v_phi(r) and p(r) at every particle."""
    case = os.path.join(SRC, "cases", "gresho_2d.toml")
    run_ok(tmp, case, "g.h5", ["--set", "output.times=[1e-4]"])
    s = snapshots(os.path.join(tmp, "g.h5"))[0][1]
    x, y = s["position"][:, 0], s["position"][:, 1]
    r = np.hypot(x, y)
    vphi = np.where(r < 0.2, 5 * r, np.where(r < 0.4, 2 - 5 * r, 0.0))
    p = np.where(r < 0.2, 5 + 12.5 * r**2,
                 np.where(r < 0.4, 9 + 12.5 * r**2 - 20 * r + 4 * np.log(5 * r), 3 + 4 * np.log(2)))
    if len(r) != 10000:
        fail(f"gresho: {len(r)} particles, expected 100 x 100")
    u = s["velocity"]
    for name, got, want in (("u", u[:, 0], -vphi * y / r), ("v", u[:, 1], vphi * x / r), ("p", s["pressure"], p),
                            ("rho", s["density"], np.ones_like(r))):
        if not np.allclose(got, want, rtol=1e-12, atol=1e-15):
            fail(f"gresho: {name} at set-up differs from the profile by {np.max(np.abs(got - want))}")


if __name__ == "__main__":
    with tempfile.TemporaryDirectory(prefix="sphark_ics_") as tmp:
        globals()["test_" + NAME](tmp)
    if base.FAILURES:  # only with SPHARK_CLI_KEEP_GOING: else fail() has exited
        print("%s: %d failure(s)" % (NAME, len(base.FAILURES)))
        sys.exit(1)
    print("PASS")
