#!/usr/bin/env bash
# L1 errors of the paper's 1D shock tube at t = 0.3 (|x| < 0.5) against the exact Riemann
# solution, for N = 200, 1000, 10000 and several h factors. Prints a Markdown table.
#   tools/shock_tube_convergence.sh [N...]        (needs a built build/sphark)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
sphark="${SPHARK_BUILD_DIR:-$here/build}/sphark"
counts=("${@:-200 1000 10000}")
factors=(1.3 2.0 3.0)
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
echo "| N | h/Δx | L1(ρ) | L1(p) | L1(u) | steps | wall s |"
echo "|---|---|---|---|---|---|---|"
for n in ${counts[*]}; do
  for hf in "${factors[@]}"; do
    out="$work/st_${n}_${hf}.h5"
    log="$("$sphark" run "$here/cases/shock_tube_1d.toml" -o "$out" --set particles.count="$n" \
           --set particles.h_factor="$hf" --set output.times=[0.3] 2>&1 | tail -1)"
    steps="$(sed -n 's/.*done: \([0-9]*\) steps.*/\1/p' <<<"$log")"
    wall="$(sed -n 's/.* \([0-9.e+-]*\) s wall.*/\1/p' <<<"$log")"
    read -r _ _ _ rho p u < <("$sphark" compare "$out" | tail -1)
    printf "| %s | %s | %.4f | %.4f | %.4f | %s | %s |\n" "$n" "$hf" "$rho" "$p" "$u" "$steps" "$wall"
  done
done
