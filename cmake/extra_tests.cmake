# Tests that drive the built `sphark` command, the installed package and ParaView (issue 7).
# Labels: "cli" (command line: bad inputs, overwrite, unwritable output, SIGKILL, restart,
# blow-ups, logs), "install" (cmake --install + the C++ and C consumers), "paraview"
# (pvpython offscreen). All run by default; `ctest -L unit` runs the unit tests only.
if(NOT SPHARK_BUILD_TESTS)
  return()
endif()

# Debian's python with h5py (the python3 first on PATH may be another one: DESIGN.md).
set(SPHARK_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with h5py and numpy for the CLI tests")
set(_cli ${PROJECT_SOURCE_DIR}/tests/cli/cli_tests.py)
foreach(t bad_inputs overwrite unwritable_output sigkill restart_rk2 restart_arkode_fixed restart_arkode_adaptive
          restart_refused_with_boundary_particles blowup_rk2 blowup_arkode logs plot_profiles)
  add_test(NAME cli_${t} COMMAND ${SPHARK_PYTHON} ${_cli} $<TARGET_FILE:sphark_cli> ${PROJECT_SOURCE_DIR} ${t})
  set_tests_properties(cli_${t} PROPERTIES LABELS "cli" TIMEOUT 300)
endforeach()

add_test(NAME install_consumers
         COMMAND ${PROJECT_SOURCE_DIR}/tests/install/install_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}
                 ${SPHARK_PYTHON})
set_tests_properties(install_consumers PROPERTIES LABELS "install" TIMEOUT 600 RUN_SERIAL ON)

# ParaView: the fixture installs Debian's python3-paraview if pvpython is missing.
add_test(NAME paraview_setup COMMAND ${PROJECT_SOURCE_DIR}/tests/paraview/setup.sh)
set_tests_properties(paraview_setup PROPERTIES FIXTURES_SETUP paraview LABELS "paraview" TIMEOUT 900)
add_test(NAME paraview_open_output
         COMMAND ${PROJECT_SOURCE_DIR}/tests/paraview/paraview_test.sh $<TARGET_FILE:sphark_cli> ${PROJECT_SOURCE_DIR}
                 ${PROJECT_BINARY_DIR}/paraview)
set_tests_properties(paraview_open_output PROPERTIES FIXTURES_REQUIRED paraview LABELS "paraview" TIMEOUT 300)

# The AVX2 pair-loop objects export no AVX2 copy of shared code (tests/build/isa_symbols.sh): a
# CPU without AVX2 must be able to run the baseline Rhs whatever copies the linker kept.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang" AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  add_test(NAME build_isa_symbols
           COMMAND ${PROJECT_SOURCE_DIR}/tests/build/isa_symbols.sh ${PROJECT_BINARY_DIR}/CMakeFiles/sphark.dir/src/hydro)
  set_tests_properties(build_isa_symbols PROPERTIES LABELS "build" TIMEOUT 60)
  # Every compiled pair loop vectorises its neighbour loop (tests/build/vectorised.sh).
  add_test(NAME build_pair_loops_vectorised
           COMMAND ${PROJECT_SOURCE_DIR}/tests/build/vectorised.sh ${PROJECT_BINARY_DIR}/CMakeFiles/sphark.dir/src/hydro)
  set_tests_properties(build_pair_loops_vectorised PROPERTIES LABELS "build" TIMEOUT 60)
endif()

# User initial conditions (issue 15, part 6): [initial] file and region fields as expressions.
set(_cli_ics ${PROJECT_SOURCE_DIR}/tests/cli/cli_ics_tests.py)
foreach(t file_roundtrip_rk2 file_roundtrip_arkode_fixed file_minimal_layout file_bad expressions_constant
          expressions_fields expressions_bad gresho_setup)
  add_test(NAME cli_ics_${t} COMMAND ${SPHARK_PYTHON} ${_cli_ics} $<TARGET_FILE:sphark_cli> ${PROJECT_SOURCE_DIR} ${t})
  set_tests_properties(cli_ics_${t} PROPERTIES LABELS "cli" TIMEOUT 300)
endforeach()
