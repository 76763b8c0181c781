#!/usr/bin/env python3
"""Alternated timing of whole commands: on a shared machine whose load changes from one minute to
the next, a speed comparison is only fair between runs interleaved in time. Runs each labelled
command once per round, in turn, for a number of rounds, and reports per command the median wall
time, the spread, and the ratio of medians to the first command.

    tools/alternate.py --rounds 5 \\
        rk2='build/sphark run cases/shock_tube_2d.toml -q -f -o /tmp/a.h5 --threads 2' \\
        arkode='build/sphark run cases/shock_tube_2d.toml -q -f -o /tmp/b.h5 --threads 2 --set integrator.method=\\"arkode\\"'

A command that fails stops the measurement (its output is shown). --json FILE keeps every time.
"""
import argparse
import json
import shlex
import statistics
import subprocess
import sys
import time


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("commands", nargs="+", help="LABEL=COMMAND (run by the shell)")
    ap.add_argument("--rounds", type=int, default=5, help="rounds (default 5)")
    ap.add_argument("--json", help="write every time to this file")
    a = ap.parse_args()
    if a.rounds < 1:
        ap.error("--rounds must be at least 1")
    cmds = []
    for c in a.commands:
        label, sep, cmd = c.partition("=")
        if not sep or not label or not cmd.strip():
            ap.error(f"expected LABEL=COMMAND, got {shlex.quote(c)}")
        cmds.append((label, cmd))
    times = {label: [] for label, _ in cmds}
    for r in range(a.rounds):
        for label, cmd in cmds:
            t0 = time.perf_counter()
            p = subprocess.run(cmd, shell=True, capture_output=True, text=True)
            dt = time.perf_counter() - t0
            if p.returncode != 0:
                sys.stderr.write(f"{label} failed (exit {p.returncode}):\n{p.stdout}{p.stderr}")
                return 1
            times[label].append(dt)
            print(f"round {r + 1}: {label} {dt:.3f} s", flush=True)
    first = statistics.median(times[cmds[0][0]])
    print(f"\n{'command':<24} {'median':>9} {'min':>8} {'max':>8}  ratio to {cmds[0][0]}")
    for label, _ in cmds:
        t = times[label]
        m = statistics.median(t)
        print(f"{label:<24} {m:8.3f}s {min(t):7.3f}s {max(t):7.3f}s  {m / first:.3f}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"commands": dict(cmds), "seconds": times}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
