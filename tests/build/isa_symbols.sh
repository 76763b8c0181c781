#!/usr/bin/env bash
# The AVX2 and AVX-512 pair loops (src/hydro/pair_loop_*_avx2.cpp, *_avx512.cpp, and the modern
# scheme's modern_loop_*_avx2.cpp, *_avx512.cpp) must not give
# the linker AVX copies of shared code: every function of their objects that other objects could
# link to (global or weak symbols) must be free of VEX- and EVEX-encoded instructions (mnemonics
# starting with v), except the entry points sphark::hydro::avx2::make<Kernel> and
# sphark::hydro::avx512::make<Kernel> (and make_modern<Kernel>), which pair_loop.cpp calls only on a CPU that has the
# instruction set. A shared inline function (say CellList::build, or a pair term not inlined)
# compiled for AVX there could be the copy the linker keeps, and a CPU without it would then
# fault in the baseline Rhs.
# The same for the AVX2 and AVX-512 builds of the state vector's operations
# (src/integrate/state_vector_ops_avx2.cpp, _avx512.cpp), whose entry points
# sphark::state_vector::avx2::attach / weights (and avx512's) state_vector.cpp calls only on a
# CPU that has the instruction set.
# Usage: isa_symbols.sh DIRECTORY_OF_THE_OBJECTS ... (or OBJECT ...)
set -euo pipefail
command -v objdump >/dev/null && command -v nm >/dev/null || { echo "objdump/nm missing"; exit 1; }
objects=()
for a in "$@"; do
  if [ -d "$a" ]; then
    found=0
    for f in "$a"/pair_loop_*_avx2.cpp.o "$a"/pair_loop_*_avx512.cpp.o "$a"/modern_loop_*_avx2.cpp.o \
             "$a"/modern_loop_*_avx512.cpp.o "$a"/state_vector_ops_avx2.cpp.o "$a"/state_vector_ops_avx512.cpp.o; do
      [ -e "$f" ] && { objects+=("$f"); found=1; }
    done
    [ $found = 1 ] || { echo "no AVX object in $a"; exit 1; }
  else objects+=("$a"); fi
done
for obj in "${objects[@]}"; do [ -e "$obj" ] || { echo "pair-loop object not found: $obj"; exit 1; }; done
status=0
for obj in "${objects[@]}"; do
  globals="${TMPDIR:-/tmp}/isa_globals.$$"
  nm -C --defined-only "$obj" | awk '$2 ~ /^[TWV]$/ { $1 = ""; $2 = ""; sub(/^  /, ""); print }' | sort -u > "$globals"
  bad="$(objdump -d -C --no-show-raw-insn "$obj" | awk -v globals="$globals" '
    BEGIN { while ((getline g < globals) > 0) glob[g] = 1 }
    /^[0-9a-f]+ <.*>:$/ { name = $0; sub(/^[0-9a-f]+ </, "", name); sub(/>:$/, "", name); cur = (name in glob) ? name : ""; next }
    cur != "" && cur !~ /sphark::hydro::avx2::make</ && cur !~ /^sphark::state_vector::avx(2|512)::(attach|weights)\(/ {
      n = split($0, f, "\t"); if (n < 2) next
      split(f[n], w, " "); if (w[1] ~ /^v/) vex[cur]++
    }
    END { for (s in vex) print vex[s] " " s }')"
  rm -f "$globals"
  if [ -n "$bad" ]; then
    echo "global or weak functions of $obj with AVX instructions (would be linked for every CPU):"
    echo "$bad"
    status=1
  else
    echo "ok: no global or weak function of $(basename "$obj") but its make<Kernel> has AVX code"
  fi
done
exit $status
