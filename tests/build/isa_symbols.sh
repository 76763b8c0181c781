#!/usr/bin/env bash
# The AVX2 pair loops (src/hydro/pair_loop_*_avx2.cpp) must not give the linker AVX2 copies of
# shared code: every function of their objects that other objects could link to (global or
# weak symbols) must be free of VEX-encoded instructions, except the AVX2 entry points
# sphark::hydro::avx2::make<Kernel>, which pair_loop.cpp calls only on a CPU with AVX2. A shared inline
# function (say CellList::build, or a pair term not inlined) compiled for AVX2 there could be the
# copy the linker keeps, and a CPU without AVX2 would then fault in the baseline Rhs.
# Usage: isa_symbols.sh DIRECTORY_OF_THE_OBJECTS (or OBJECT ...)
set -euo pipefail
command -v objdump >/dev/null && command -v nm >/dev/null || { echo "objdump/nm missing"; exit 1; }
objects=()
for a in "$@"; do
  if [ -d "$a" ]; then objects+=("$a"/pair_loop_*_avx2.cpp.o); else objects+=("$a"); fi
done
[ -e "${objects[0]}" ] || { echo "no AVX2 pair-loop object found in $*"; exit 1; }
status=0
for obj in "${objects[@]}"; do
  globals="${TMPDIR:-/tmp}/isa_globals.$$"
  nm -C --defined-only "$obj" | awk '$2 ~ /^[TWV]$/ { $1 = ""; $2 = ""; sub(/^  /, ""); print }' | sort -u > "$globals"
  bad="$(objdump -d -C --no-show-raw-insn "$obj" | awk -v globals="$globals" '
    BEGIN { while ((getline g < globals) > 0) glob[g] = 1 }
    /^[0-9a-f]+ <.*>:$/ { name = $0; sub(/^[0-9a-f]+ </, "", name); sub(/>:$/, "", name); cur = (name in glob) ? name : ""; next }
    cur != "" && cur !~ /sphark::hydro::avx2::make</ {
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
    echo "ok: no global or weak function of $(basename "$obj") but sphark::hydro::avx2::make<Kernel> has VEX code"
  fi
done
exit $status
