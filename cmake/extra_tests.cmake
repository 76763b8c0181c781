# Tests that drive the built `sphark` command, the installed package and ParaView (issue 7).
# Labels: "cli" (command line: bad inputs, overwrite, unwritable output, SIGKILL, SIGTERM/SIGINT, restart,
# blow-ups, logs), "mpi" (the command under mpirun), "install" (cmake --install + the C++ and C consumers), "paraview"
# (pvpython offscreen). All run by default; `ctest -L unit` runs the unit tests only.
if(NOT SPHARK_BUILD_TESTS)
  return()
endif()

# Debian's python with h5py (the python3 first on PATH may be another one: DESIGN.md).
set(SPHARK_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with h5py and numpy for the CLI tests")
# One CTest test per test function of a CLI script (tests/cli/SCRIPT.py SPHARK_EXE SOURCE_DIR NAME),
# named PREFIX_NAME, label "cli".
function(sphark_cli_tests script prefix timeout)
  foreach(t ${ARGN})
    add_test(NAME ${prefix}_${t} COMMAND ${SPHARK_PYTHON} ${PROJECT_SOURCE_DIR}/tests/cli/${script}
                                         $<TARGET_FILE:sphark_cli> ${PROJECT_SOURCE_DIR} ${t})
    set_tests_properties(${prefix}_${t} PROPERTIES LABELS "cli" TIMEOUT ${timeout})
  endforeach()
endfunction()

sphark_cli_tests(cli_tests.py cli 300 bad_inputs overwrite unwritable_output sigkill interrupt interrupt_in_setup restart_rk2 restart_arkode_fixed
                 restart_arkode_adaptive blowup_rk2 blowup_arkode logs plot_profiles)

# How the output files are created (issue 15): full disk, -f, concurrent runs, exclusive
# creation, paths checked before set-up, errors under -q, odd paths.
sphark_cli_tests(cli_output_tests.py cli_output 300 full_disk replace_keeps_old_until_first_snapshot concurrent_runs
                 exclusive_creation paths_checked_before_setup quiet_errors path_messages)

# Every command-line value of every subcommand (issue 15).
sphark_cli_tests(cli_args_tests.py cli_args 300 bad_args accepted_args out_of_memory)

# The fuzzer's findings on restart files and the restart of an older output (issue 15,
# tests/fuzz/findings/README.md).
sphark_cli_tests(cli_fuzz_tests.py cli_fuzz 300 huge_allocation vlen_heap_hang attribute_overflow attribute_release_crash dataset_read_overflow huge_element close_crash chunk_index_overflow free_list_leak old_output_restarts)

# Restart of every scene (issue 15): bitwise against an uninterrupted run, and bad restart points.
set(_cli_restart_tests bad_point_gas bad_point_boundary)
foreach(c wall_morris_2d wall_monaghan_2d channel_subsonic_2d reentry_2d reentry_oblique_2d wall_morris_1d wall_monaghan_1d
          channel_subsonic_1d reentry_1d sound_wave_advected_1d)
  list(APPEND _cli_restart_tests bitwise_${c}_rk2 bitwise_${c}_arkode)
endforeach()
sphark_cli_tests(cli_restart_tests.py cli_restart 300 ${_cli_restart_tests})

# The case files of cases/: every one runs a few steps; the 3D shock tube against the 1D one, the
# Sedov tools on a planted similarity profile. 600 s: the machine is shared, and the 3D runs are
# the slow part.
sphark_cli_tests(cli_cases_tests.py cli_cases 600 every_case_runs shock_tube_3d sedov_3d)

# User initial conditions (issue 15, part 6): [initial] file and region fields as expressions.
sphark_cli_tests(cli_ics_tests.py cli_ics 300 file_roundtrip_rk2 file_roundtrip_arkode_fixed file_minimal_layout
                 file_bad expressions_constant expressions_fields expressions_bad gresho_setup)

# Toro's tests (issue 14): tools/toro_study.py's measurements on small runs (finished flag, window,
# its exact solver against `sphark compare`, the overtaking detector on altered outputs, failures).
sphark_cli_tests(cli_toro_tests.py cli_toro 120 study overtaking failures)
# The modern scheme (issue 14) through the command: restart bitwise, refusals, the raw step.
sphark_cli_tests(cli_modern_tests.py cli_modern 300 restart_rk2 restart_arkode_fixed restart_refusals raw_step unsupported)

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

# The AVX2 and AVX-512 objects (pair loops, state-vector operations) export no AVX copy of shared code (tests/build/isa_symbols.sh): a
# CPU without AVX2 must be able to run the baseline Rhs whatever copies the linker kept.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang" AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  add_test(NAME build_isa_symbols
           COMMAND ${PROJECT_SOURCE_DIR}/tests/build/isa_symbols.sh ${PROJECT_BINARY_DIR}/CMakeFiles/sphark.dir/src/hydro
                   ${PROJECT_BINARY_DIR}/CMakeFiles/sphark.dir/src/integrate)
  set_tests_properties(build_isa_symbols PROPERTIES LABELS "build" TIMEOUT 60)
  # Every compiled pair loop vectorises its neighbour loop (tests/build/vectorised.sh).
  add_test(NAME build_pair_loops_vectorised
           COMMAND ${PROJECT_SOURCE_DIR}/tests/build/vectorised.sh ${PROJECT_BINARY_DIR}/CMakeFiles/sphark.dir/src/hydro)
  set_tests_properties(build_pair_loops_vectorised PROPERTIES LABELS "build" TIMEOUT 60)
endif()

# The command under mpirun (issue 13): `mpirun -np 1` bitwise the plain run for every integrator
# (and through inflow/outflow's changes of the particle set); decomposed on 2, 3 and 4 ranks
# bitwise the plain run (rk2, ARKODE fixed) or within the tolerance (adaptive, CVODE); a failure
# on one rank stops all, and so does a SIGTERM to one rank; what is not decomposed is refused cleanly. Label "mpi"; only when built
# with MPI. Each test starts its own mpirun (as root, oversubscribed).
if(SPHARK_HAVE_MPI)
  set(_cli_mpi_tests refused_np2 output_np3 failure_np3 decomposed_shock_tube_2d_adaptive restart_across_rank_counts
      rank_killed rank_interrupted)
  foreach(m rk2 arkode_fixed arkode_adaptive cvode)
    list(APPEND _cli_mpi_tests bitwise_shock_tube_2d_${m} bitwise_channel_subsonic_2d_${m})
  endforeach()
  foreach(m rk2 arkode_fixed)
    list(APPEND _cli_mpi_tests decomposed_shock_tube_2d_${m} decomposed_galactic_disk_2d_${m}
         decomposed_sound_wave_1d_${m} decomposed_wall_monaghan_2d_${m} decomposed_wall_morris_2d_${m}
         decomposed_channel_subsonic_2d_${m} decomposed_reentry_2d_${m})
  endforeach()
  list(APPEND _cli_mpi_tests decomposed_shock_tube_3d_rk2)
  sphark_cli_tests(cli_mpi_tests.py cli_mpi 300 ${_cli_mpi_tests})
  foreach(t ${_cli_mpi_tests})
    set_tests_properties(cli_mpi_${t} PROPERTIES LABELS "mpi")
  endforeach()
endif()
