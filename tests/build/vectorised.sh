#!/usr/bin/env bash
# Every compiled pair loop must vectorise its loop over a particle's neighbours: the one sqrt
# per pair (pair_terms) shows up as a packed square root (sqrtpd in the baseline build, vsqrtpd
# in the AVX2 and AVX-512 ones) in each Traversal<…>::pair_loop. A change to the pair terms or the traversal
# that stops the compiler from vectorising (an array passed by address into the OpenMP simd
# loop did: 1.7x slower, and other results in the last bit) fails here, not only in a benchmark.
# The modern scheme's loops (modern_loop_*.cpp, 2D and 3D: 1D pads no lanes) likewise, each of
# its two passes per instantiation, whether the compiler kept the pass's pair loop in its own
# function (pair1, pair2) or inlined it into the cell's (cell<1>, cell<2>): with trapping math
# their AVX2 and baseline builds were scalar and nothing noticed (CMakeLists.txt).
# Usage: vectorised.sh DIRECTORY_OF_THE_PAIR_LOOP_OBJECTS
set -euo pipefail
command -v objdump >/dev/null || { echo "objdump missing"; exit 1; }
dir="$1"
status=0
count=0
# Per object: each pair loop's key and whether one of its functions holds a packed sqrt. The
# paper's key is its function (Traversal<...>::pair_loop(int)); the modern scheme's is the pass of
# an instantiation, found in pair1/pair2 or in cell<1>/cell<2> where those were inlined.
# (Prints "ok KEY" or "SCALAR KEY".)
pair_loops() {
  objdump -d -C --no-show-raw-insn "$1" | awk -v want="$2" '
    /^[0-9a-f]+ <.*>:$/ {
      key = ""
      if ($0 ~ /[^n]Traversal<.*>::pair_loop\(int\)/) {
        key = $0; sub(/^[0-9a-f]+ </, "", key); sub(/>:$/, "", key)
      } else if (match($0, /ModernTraversal<[23], .*>::(pair1|pair2|cell<1>|cell<2>)\(/)) {
        s = substr($0, RSTART, RLENGTH - 1)
        pass = (s ~ /(pair1|cell<1>)$/) ? "pass 1" : "pass 2"
        sub(/::(pair1|pair2|cell<1>|cell<2>)$/, "", s)
        key = pass " of " s
      }
      if (key != "" && !(key in seen)) seen[key] = 0
      next
    }
    key != "" { n = split($0, f, "\t"); if (n >= 2) { split(f[n], w, " "); if (w[1] == want) seen[key] = 1 } }
    END { for (k in seen) print (seen[k] ? "ok " : "SCALAR ") k }'
}
for obj in "$dir"/pair_loop_*.cpp.o "$dir"/modern_loop_*.cpp.o; do
  want=sqrtpd
  case "$obj" in *_avx2.cpp.o | *_avx512.cpp.o) want=vsqrtpd ;; esac
  report="$(pair_loops "$obj" "$want")"
  loops=$(grep -c . <<< "$report" || true)
  case "$obj" in
    */modern_loop_*)  # 2 passes of 4 instantiations (2D, 3D; periodic or not)
      [ "$loops" -eq 8 ] || { echo "$obj: expected the 2 passes of 4 ModernTraversal instantiations, found $loops"; status=1; continue; } ;;
    *) [ "$loops" -gt 0 ] || { echo "$obj: no Traversal::pair_loop found"; status=1; continue; } ;;
  esac
  count=$((count + loops))
  if grep -q "^SCALAR" <<< "$report"; then
    echo "$(basename "$obj"): pair loops without a packed $want (not vectorised):"
    grep "^SCALAR" <<< "$report" | sed 's/^SCALAR /  /'
    status=1
  fi
done
[ $status -eq 0 ] && echo "ok: all $count pair loops in $dir vectorise their neighbour loop"
exit $status
