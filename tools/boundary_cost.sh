#!/usr/bin/env bash
# Cost per Rhs evaluation of each boundary kind against the free case of the same gas size:
# runs each 2D case of cases/ for a short time on one thread and prints the wall time per
# Rhs evaluation (whole run / evaluations, so integrator overhead included) and the ratio.
#   REPEAT=5 tools/boundary_cost.sh   (runs per case; the fastest counts)
#   tools/boundary_cost.sh            (needs a built build/sphark)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
sphark="${SPHARK_BUILD_DIR:-$here/build}/sphark"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
base=""
echo "| case | gas | boundary particles | evaluations | ms / evaluation | vs free |"
echo "|---|---|---|---|---|---|"
# Each case runs REPEAT times (default 3, env REPEAT); the fastest counts (the machine is shared:
# the minimum is the least disturbed run).
repeat="${REPEAT:-3}"
for c in free_boundary_2d wall_monaghan_2d wall_morris_2d channel_2d channel_subsonic_2d reentry_2d; do
  best=""
  for ((k = 0; k < repeat; ++k)); do
    log="$("$sphark" run "$here/cases/$c.toml" -o "$work/$c.h5" --force --threads 1 \
           --set particles.count=8000 --set particles.h_factor=1.3 --set output.times=[0.1] 2>&1)"
    gas="$(sed -n 's/.*: \([0-9]*\) particles.*/\1/p' <<<"$log" | head -1)"
    extra="$(sed -n 's/.*(+\([0-9]*\) boundary).*/\1/p' <<<"$log" | head -1)"
    evals="$(sed -n 's/.* \([0-9]*\) Rhs evaluations.*/\1/p' <<<"$log")"
    wall="$(sed -n 's/.* \([0-9.e+-]*\) s wall.*/\1/p' <<<"$log")"
    ms="$(awk -v w="$wall" -v e="$evals" 'BEGIN{printf "%.3f", 1000*w/e}')"
    if [ -z "$best" ] || awk -v a="$ms" -v b="$best" 'BEGIN{exit !(a < b)}'; then best="$ms"; fi
  done
  [ -n "$base" ] || base="$best"
  ratio="$(awk -v a="$best" -v b="$base" 'BEGIN{printf "%.2f", a/b}')"
  echo "| $c | $gas | ${extra:-0} | $evals | $best | $ratio |"
done
