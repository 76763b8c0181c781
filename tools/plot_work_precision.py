#!/usr/bin/python3
"""Work-precision plots of `sphark bench accuracy --json FILE` (or --csv FILE).

  /usr/bin/python3 tools/plot_work_precision.py accuracy.json [more.json ...] [-o docs/img/work_precision] [--n 1000]

Writes PREFIX_wall.png (error against wall time) and PREFIX_rhs.png (error against Rhs
evaluations): one line per integrator family (rk2, ARKODE fixed tables, ARKODE adaptive tables,
CVODE), the points of a family being its Courant numbers or rtol values. Top row: the
time-stepping error (against the small-step reference); bottom row: the total L1(rho) error
against the exact Riemann solution. One column per particle count.
"""
import argparse
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load(path):
    if path.endswith(".json"):
        with open(path) as f:
            return json.load(f)
    rows = []
    with open(path) as f:
        for r in csv.DictReader(f):
            for k in ("n", "steps", "rejected", "rhs_calls", "rhs_evaluations", "stability_limited", "accuracy_limited"):
                r[k] = int(r[k])
            for k in ("wall_s", "l1_density", "dt_error_density", "courant", "reference_error"):
                r[k] = float(r[k]) if r[k] not in ("", "nan") else None
            r["failed"] = r["failed"] == "1"
            rows.append(r)
    return rows


def family(r):
    short = (r.get("table") or "").replace("ARKODE_", "")
    if r["method"] == "rk2":
        return "rk2 (K)"
    if r["method"] == "cvode":
        return "CVODE Adams (rtol)" if r["courant"] == 0.3 else f"CVODE Adams (rtol, cap K={r['courant']:g})"
    if r["mode"] == "fixed":
        return f"ARKODE fixed {short} (K)"
    cap = f", cap K={r['courant']:g}" if r["courant"] != 0.3 else ""
    return f"ARKODE adaptive {short} (rtol{cap})"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results", nargs="+", help="JSON or CSV files of sphark bench accuracy (merged)")
    ap.add_argument("-o", "--output", default="docs/img/work_precision")
    ap.add_argument("--n", type=int, nargs="*", help="particle counts to plot (default all)")
    a = ap.parse_args()
    rows = [r for f in a.results for r in load(f) if not r["failed"]]
    counts = sorted({r["n"] for r in rows})
    if a.n:
        counts = [n for n in counts if n in a.n]
    if not counts:
        sys.exit("no successful runs to plot")
    fams = sorted({family(r) for r in rows})
    markers = "os^vD<>ph*x+"
    os.makedirs(os.path.dirname(a.output) or ".", exist_ok=True)
    for xkey, xlabel, suffix in (("wall_s", "wall time [s]", "wall"), ("rhs_evaluations", "Rhs evaluations", "rhs")):
        # At least 9 inches wide: the legend's three columns.
        fig, axes = plt.subplots(2, len(counts), figsize=(max(5.2 * len(counts), 9.0), 8.5), squeeze=False)
        for col, n in enumerate(counts):
            for row, (ykey, ylabel) in enumerate(
                (("dt_error_density", "time-stepping error, mean |rho - rho_ref|"),
                 ("l1_density", "total error, L1(rho) vs exact Riemann"))):
                ax = axes[row][col]
                for k, fam in enumerate(fams):
                    pts = sorted((r[xkey], r[ykey]) for r in rows
                                 if r["n"] == n and family(r) == fam and r[ykey] is not None and r[ykey] > 0)
                    if pts:
                        ax.loglog(*zip(*pts), marker=markers[k % len(markers)], color=plt.cm.tab20(k % 20), label=fam)
                if row == 0:
                    refs = [r["reference_error"] for r in rows if r["n"] == n and r.get("reference_error")]
                    if refs:
                        ax.axhline(refs[0], color="grey", ls=":", label="reference's own error")
                ax.set_title(f"N = {n}")
                ax.set_xlabel(xlabel)
                ax.set_ylabel(ylabel)
                ax.grid(True, which="both", alpha=0.3)
        handles, labels = {}, {}
        for ax in axes.flat:
            for h, l in zip(*ax.get_legend_handles_labels()):
                handles.setdefault(l, h)
        fig.legend(list(handles.values()), list(handles.keys()), loc="lower center", ncol=3, fontsize=8)
        cases = sorted({r.get("case", "shock_tube_1d") for r in rows})
        names = {"shock_tube_1d": "paper's shock tube", "shock_tube_2d": "the 2D strip (shock_tube_2d)"}
        fig.suptitle("sphark: work-precision, %s (t = 0.3, |x| < 0.5)" % ", ".join(names.get(c, c) for c in cases))
        fig.tight_layout(rect=(0, 0.12, 1, 1))
        out = f"{a.output}_{suffix}.png"
        fig.savefig(out, dpi=110)
        print(out)


if __name__ == "__main__":
    main()
