#!/usr/bin/python3
"""Where the paper scheme's raw region step stops working (issue 14, item 4, "a consistent start").

    tools/start_study.py [--sphark PATH] [--case cases/shock_tube_1d.toml] [--counts 1000 4000]
                         [--h-factors 1.3 2.0] [--methods rk2 cvode] [--density R ...]
                         [--pressure R ...] [--until T] [--set KEY=VALUE]...

Runs the two-region case with `particles.smooth_interfaces = false` (the raw step) and the right
region's density and pressure set to the given values (the left region keeps its own: 1 and 1 in
the paper's tube), and prints one row per run: the run finished, or where sphark stopped it
(step, reason). --until shortens output.times to [T] (the failures of a raw step come within the
first steps). The paper scheme (sph.scheme = "paper") unless --set says otherwise.
"""
import argparse
import itertools
import os
import re
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.dirname(HERE)


def run(sphark, case, sets, out):
    cmd = [sphark, "run", case, "-o", out, "-f", "--threads", "1"]
    for s in sets:
        cmd += ["--set", s]
    p = subprocess.run(cmd, capture_output=True, text=True)
    text = p.stderr + p.stdout
    m = re.search(r"FAILED: integration stopped at t = (\S+), step (\d+): (.*)", text)
    if p.returncode == 0:
        steps = re.search(r"done: (\d+) steps", text)
        return "ran (%s steps)" % (steps.group(1) if steps else "?")
    if m:
        reason = re.sub(r"\(particle id (\d+): (\w+) .*", r"(id \1: \2)", m.group(3))
        return "stops at step %s: %s" % (m.group(2), reason)
    last = [l for l in text.strip().splitlines() if l.strip()]
    return "exit %d: %s" % (p.returncode, last[-1][:160] if last else "")


def main():
    a = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    a.add_argument("--sphark", default=os.path.join(SOURCE, "build", "sphark"))
    a.add_argument("--case", default=os.path.join(SOURCE, "cases", "shock_tube_1d.toml"))
    a.add_argument("--counts", nargs="+", type=int, default=[1000])
    a.add_argument("--h-factors", nargs="+", type=float, default=[1.3])
    a.add_argument("--methods", nargs="+", default=["rk2"])
    a.add_argument("--density", nargs="+", type=float, default=[1.0], help="the right region's density")
    a.add_argument("--pressure", nargs="+", type=float, default=[0.1], help="the right region's pressure")
    a.add_argument("--until", type=float, default=None)
    a.add_argument("--set", action="append", default=[])
    o = a.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "o.h5")
        print("| N | h_factor | method | rho_R | p_R | outcome |")
        print("|---|---|---|---|---|---|")
        for n, hf, meth, rho, prs in itertools.product(o.counts, o.h_factors, o.methods, o.density, o.pressure):
            sets = ["particles.smooth_interfaces=false", "particles.count=%d" % n, "particles.h_factor=%r" % hf,
                    'integrator.method="%s"' % meth, "regions.1.density=%r" % rho, "regions.1.pressure=%r" % prs]
            if o.until is not None:
                sets.append("output.times=[%r]" % o.until)
            print("| %d | %g | %s | %g | %g | %s |" % (n, hf, meth, rho, prs,
                                                      run(o.sphark, o.case, sets + o.set, out)), flush=True)


if __name__ == "__main__":
    main()
