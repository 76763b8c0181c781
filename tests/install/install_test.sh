#!/usr/bin/env bash
# Installs the built sphark into a temporary prefix, configures and builds the C++ consumer
# (tests/consumer: its own ARKStep) and the C consumer (tests/consumer_c: the C API, its own
# RK2) against that prefix only, runs both on cases/shock_tube_1d.toml with 200 particles
# and checks that they reproduce `sphark run` (the installed command) snapshot by snapshot.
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

# Only the prefix (and the system's packages) is visible: not the source or build tree.
for c in consumer consumer_c; do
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
