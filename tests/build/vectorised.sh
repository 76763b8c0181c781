#!/usr/bin/env bash
# Every compiled pair loop must vectorise its loop over a particle's neighbours: the one sqrt
# per pair (pair_terms) shows up as a packed square root (sqrtpd in the baseline build, vsqrtpd
# in the AVX2 and AVX-512 ones) in each Traversal<…>::pair_loop. A change to the pair terms or the traversal
# that stops the compiler from vectorising (an array passed by address into the OpenMP simd
# loop did: 1.7x slower, and other results in the last bit) fails here, not only in a benchmark.
# Usage: vectorised.sh DIRECTORY_OF_THE_PAIR_LOOP_OBJECTS
set -euo pipefail
command -v objdump >/dev/null || { echo "objdump missing"; exit 1; }
dir="$1"
status=0
count=0
for obj in "$dir"/pair_loop_*.cpp.o; do
  case "$obj" in *pair_loop.cpp.o) continue ;; esac
  want=sqrtpd
  case "$obj" in *_avx2.cpp.o | *_avx512.cpp.o) want=vsqrtpd ;; esac
  report="$(objdump -d -C --no-show-raw-insn "$obj" | awk -v want="$want" '
    /^[0-9a-f]+ <.*>:$/ { if (name != "") print (seen ? "ok " : "SCALAR ") name; name = ""; seen = 0
                          if ($0 ~ /Traversal<.*>::pair_loop\(int\)/) name = $0; next }
    name != "" { n = split($0, f, "\t"); if (n >= 2) { split(f[n], w, " "); if (w[1] == want) seen = 1 } }
    END { if (name != "") print (seen ? "ok " : "SCALAR ") name }')"
  loops=$(grep -c . <<< "$report" || true)
  [ "$loops" -gt 0 ] || { echo "$obj: no Traversal::pair_loop found"; status=1; continue; }
  count=$((count + loops))
  if grep -q "^SCALAR" <<< "$report"; then
    echo "$(basename "$obj"): pair loops without a packed $want (not vectorised):"
    grep "^SCALAR" <<< "$report" | sed 's/^SCALAR [0-9a-f]* </  /; s/>:$//'
    status=1
  fi
done
[ $status -eq 0 ] && echo "ok: all $count pair loops in $dir vectorise their neighbour loop"
exit $status
