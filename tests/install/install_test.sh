#!/usr/bin/env bash
# Installs the built sphark into a temporary prefix, configures and builds the C++ consumer
# (tests/consumer: its own ARKStep) and the C consumer (tests/consumer_c: the C API, its own
# RK2) against that prefix only, runs both on cases/shock_tube_1d.toml with 200 particles
# and checks that they reproduce `sphark run` (the installed command) snapshot by snapshot.
# Built with MPI, also the MPI consumer (tests/consumer_mpi: sphark_mpi.h) on 2 ranks, with
# its own RK2 on MPIPlusX vectors (bitwise the C consumer's) and with sphark_advance (bitwise
# the command's). And the installed benches find their default cases (PREFIX/share/sphark/cases).
#   install_test.sh BUILD_DIR SOURCE_DIR [PYTHON]
set -euo pipefail
build="$1" src="$2" py="${3:-/usr/bin/python3}"
work="$(mktemp -d "${TMPDIR:-/tmp}/sphark-install-XXXXXX")"
trap 'rm -rf "$work"' EXIT
prefix="$work/prefix"

cmake --install "$build" --prefix "$prefix" > "$work/install.log"
for f in include/sphark/rhs.hpp include/sphark/sphark.h lib/cmake/sphark/spharkConfig.cmake \
         lib/cmake/sphark/spharkConfigVersion.cmake lib/cmake/sphark/spharkTargets.cmake bin/sphark; do
  [ -e "$prefix/$f" ] || { echo "FAIL: $f not installed"; exit 1; }
done
ls "$prefix"/lib/libsphark.* > /dev/null

mpi=0
grep -q "set(SPHARK_HAVE_MPI ON)" "$prefix/lib/cmake/sphark/spharkConfig.cmake" && mpi=1
if [ $mpi = 1 ]; then
  [ -e "$prefix/include/sphark/sphark_mpi.h" ] || { echo "FAIL: include/sphark/sphark_mpi.h not installed"; exit 1; }
  consumers="consumer consumer_c consumer_mpi"
else
  [ ! -e "$prefix/include/sphark/sphark_mpi.h" ] || { echo "FAIL: sphark_mpi.h installed by a build without MPI"; exit 1; }
  consumers="consumer consumer_c"
fi

# Only the prefix (and the system's packages) is visible: not the source or build tree.
for c in $consumers; do
  cmake -S "$src/tests/$c" -B "$work/build-$c" -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$prefix" \
        > "$work/$c.configure.log" || { cat "$work/$c.configure.log"; exit 1; }
  cmake --build "$work/build-$c" -j2 > "$work/$c.build.log" 2>&1 || { cat "$work/$c.build.log"; exit 1; }
done

case="$src/cases/shock_tube_1d.toml"
sets=(particles.count=200 integrator.method=rk2)
"$prefix/bin/sphark" run "$case" -q -o "$work/cli.h5" "${sets[@]/#/--set=}"
"$work/build-consumer/consumer" "$case" "$work/cpp.h5" "${sets[@]}"
"$work/build-consumer_c/consumer_c" "$case" "$work/c.h5" "${sets[@]}"

"$py" "$src/tests/install/compare_outputs.py" "$work/cli.h5" "$work/cpp.h5" "$work/c.h5"
# The benches' default cases are installed, and the installed command finds them from anywhere.
[ -e "$prefix/share/sphark/cases/shock_tube_2d.toml" ] || { echo "FAIL: share/sphark/cases not installed"; exit 1; }
bench="$(cd "$work" && "$prefix/bin/sphark" bench accuracy --counts 50 --settings method=rk2 --end-time 0.005 \
         --no-reference-check 2>&1)" || { echo "$bench"; exit 1; }
grep -q "the case $prefix/share/sphark/cases/shock_tube_1d.toml" <<< "$bench" ||
  { echo "FAIL: the installed bench did not take the installed default case: $bench"; exit 1; }
if [ $mpi = 1 ]; then
  # As root (CI) Open MPI needs the two variables; --oversubscribe for a 1-core machine, where
  # a waiting rank must yield its core (cli_mpi_tests.py).
  run_mpi() { OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_mpi_yield_when_idle=1 \
              mpirun --oversubscribe --bind-to none -np 2 "$@"; }
  run_mpi "$work/build-consumer_mpi/consumer_mpi" own "$case" "$work/mpi_own.h5" "${sets[@]}"
  run_mpi "$work/build-consumer_mpi/consumer_mpi" advance "$case" "$work/mpi_advance.h5" "${sets[@]}"
  for pair in "c.h5 mpi_own.h5" "cli.h5 mpi_advance.h5"; do
    set -- $pair
    out="$("$py" "$src/tests/install/compare_outputs.py" "$work/$1" "$work/$2")" || { echo "$out"; exit 1; }
    echo "$out"
    grep -q "bitwise identical" <<< "$out" || { echo "FAIL: $2 is not bitwise $1"; exit 1; }
  done
fi
