#!/usr/bin/env bash
# The AVX2 Rhs (src/rhs_avx2.cpp) must not give the linker AVX2 copies of shared code: every
# function of its object that other objects could link to (global or weak symbols) must be
# free of VEX-encoded instructions, except the AVX2 entry point sphark::avx2::make_system_for,
# which rhs.cpp calls only on a CPU with AVX2. A shared inline function (say CellList::build)
# compiled for AVX2 there could be the copy the linker keeps, and a CPU without AVX2 would
# then fault in the baseline Rhs. Usage: isa_symbols.sh OBJECT
set -euo pipefail
obj="$1"
command -v objdump >/dev/null && command -v nm >/dev/null || { echo "objdump/nm missing"; exit 1; }
nm -C --defined-only "$obj" | awk '$2 ~ /^[TWV]$/ { $1 = ""; $2 = ""; sub(/^  /, ""); print }' | sort -u > "${TMPDIR:-/tmp}/isa_globals.$$"
bad="$(objdump -d -C --no-show-raw-insn "$obj" | awk -v globals="${TMPDIR:-/tmp}/isa_globals.$$" '
  BEGIN { while ((getline g < globals) > 0) glob[g] = 1 }
  /^[0-9a-f]+ <.*>:$/ { name = $0; sub(/^[0-9a-f]+ </, "", name); sub(/>:$/, "", name); cur = (name in glob) ? name : ""; next }
  cur != "" && cur !~ /^sphark::avx2::make_system_for\(/ {
    n = split($0, f, "\t"); if (n < 2) next
    split(f[n], w, " "); if (w[1] ~ /^v/) vex[cur]++
  }
  END { for (s in vex) print vex[s] " " s }')"
rm -f "${TMPDIR:-/tmp}/isa_globals.$$"
if [ -n "$bad" ]; then
  echo "global or weak functions of $obj with AVX instructions (would be linked for every CPU):"
  echo "$bad"
  exit 1
fi
echo "ok: no global or weak function of $obj but sphark::avx2::make_system_for has VEX code"
