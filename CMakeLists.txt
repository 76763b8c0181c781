cmake_minimum_required(VERSION 3.20)
project(sphark VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Smoothed Particle Hydrodynamics for compressible gas on SUNDIALS")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SPHARK_BUILD_TESTS "Build the Boost.Test suite" ON)
option(SPHARK_MPI "Build with MPI (Open MPI): the state becomes an MPI vector (issue 13)" ON)

# Dependencies: Debian packages only (README "Dependencies").
#   libsundials-dev libeigen3-dev libboost-test-dev libhdf5-dev libtomlplusplus-dev libcli11-dev
#   libmuparser-dev libopenmpi-dev openmpi-bin libhdf5-openmpi-dev (MPI: optional, -DSPHARK_MPI=OFF
#   builds without it)
# MPI (issue 13): the state is SUNDIALS' MPIPlusX vector over sphark's node-local vector, so MPI
# and SUNDIALS' nvecmpiplusx come together. Without MPI the library and the command still build
# and run in one process; the one macro SPHARK_HAVE_MPI (a public definition) guards the MPI code.
set(SPHARK_HAVE_MPI OFF)
set(SPHARK_SUNDIALS_COMPONENTS arkode cvode nvecserial)
if(SPHARK_MPI)
  find_package(MPI COMPONENTS C CXX)
  if(MPI_FOUND)
    set(SPHARK_HAVE_MPI ON)
    list(APPEND SPHARK_SUNDIALS_COMPONENTS nvecmpiplusx)
  else()
    message(WARNING "sphark: MPI not found, building without it (runs in one process only). "
                    "Install Open MPI (Debian: apt-get install libopenmpi-dev openmpi-bin) and configure again, "
                    "or pass -DSPHARK_MPI=OFF to build without MPI on purpose.")
  endif()
endif()
message(STATUS "sphark: MPI ${SPHARK_HAVE_MPI}")
find_package(SUNDIALS 6.4 REQUIRED COMPONENTS ${SPHARK_SUNDIALS_COMPONENTS})
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# With MPI, HDF5's parallel build (Debian: libhdf5-openmpi-dev, beside the serial libhdf5-dev):
# the ranks of a run write the one output file collectively (src/io/hdf5_output.cpp). It writes
# a one-process run's file as the serial library does, with the same format and tools.
if(SPHARK_HAVE_MPI)
  set(HDF5_PREFER_PARALLEL TRUE)
endif()
find_package(HDF5 REQUIRED COMPONENTS C)
if(SPHARK_HAVE_MPI AND NOT HDF5_IS_PARALLEL AND HDF5_C_COMPILER_EXECUTABLE MATCHES "h5cc$")
  # A build directory configured before sphark wanted the parallel build caches the serial one.
  get_cmake_property(_sphark_cached CACHE_VARIABLES)
  foreach(_v IN LISTS _sphark_cached)
    if(_v MATCHES "^HDF5_")
      unset(${_v} CACHE)
    endif()
  endforeach()
  unset(HDF5_IS_PARALLEL)
  find_package(HDF5 REQUIRED COMPONENTS C)
endif()
if(SPHARK_HAVE_MPI AND NOT HDF5_IS_PARALLEL)
  message(FATAL_ERROR "sphark: built with MPI, the output needs HDF5's parallel build, found ${HDF5_C_LIBRARIES}. "
                      "Install it (Debian: apt-get install libhdf5-openmpi-dev) and configure again in a new "
                      "build directory, or pass -DSPHARK_MPI=OFF.")
endif()
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
# muparser (region fields as expressions, src/expressions.cpp) ships no CMake package; found by
# path, so the exported link line of a static library names the library file itself.
find_path(MUPARSER_INCLUDE_DIR muParser.h REQUIRED)
find_library(MUPARSER_LIBRARY muparser REQUIRED)

set(SPHARK_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)

# ---- library ------------------------------------------------------------------
file(GLOB_RECURSE SPHARK_LIB_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/*.cpp)
list(FILTER SPHARK_LIB_SOURCES EXCLUDE REGEX "/src/cli/")
add_library(sphark ${SPHARK_LIB_SOURCES})
add_library(sphark::sphark ALIAS sphark)
target_include_directories(sphark PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_compile_features(sphark PUBLIC cxx_std_20)
target_compile_options(sphark PRIVATE ${SPHARK_WARNINGS})
target_compile_definitions(sphark PRIVATE SPHARK_VERSION="${PROJECT_VERSION}")
target_link_libraries(sphark
  PUBLIC SUNDIALS::arkode SUNDIALS::cvode SUNDIALS::nvecserial Eigen3::Eigen OpenMP::OpenMP_CXX
  PRIVATE tomlplusplus::tomlplusplus HDF5::HDF5 ${MUPARSER_LIBRARY})  # targets: exported by name (cmake/install.cmake)
target_include_directories(sphark PRIVATE ${HDF5_C_INCLUDE_DIRS} ${MUPARSER_INCLUDE_DIR})
set_target_properties(sphark PROPERTIES POSITION_INDEPENDENT_CODE ON)
if(SPHARK_HAVE_MPI)
  # Public: include/sphark/parallel/communicator.hpp takes an MPI_Comm; consumers see the macro.
  target_compile_definitions(sphark PUBLIC SPHARK_HAVE_MPI=1)
  target_link_libraries(sphark PUBLIC SUNDIALS::nvecmpiplusx MPI::MPI_CXX)
endif()
# The pair loops (src/hydro/pair_loop_*.cpp and modern_loop_*.cpp, one file per kernel and instruction set): std::sqrt
# without its errno path (it blocks vectorisation). The *_avx2.cpp files are the same code for
# AVX2 + FMA (a target pragma inside, not -mavx2: see src/hydro/pair_traversal.hpp), chosen at
# run time only on a CPU that has them (__builtin_cpu_supports): the build stays portable, no
# -march=native.
# The modern loops' AVX2 and baseline builds also without trapping math: the loops branch
# around arithmetic (kernel pieces, the clamp of q folded into them), which GCC 12 if-converts
# for AVX2 and SSE2 only when a floating-point operation may not trap; with trapping math those
# builds stayed scalar (tests/build/vectorised.sh). sphark never unmasks a floating-point
# exception. The AVX-512 builds mask such branches and vectorise as they are: their flags, and
# so their results, stay as they were (with the option their last bits move).
file(GLOB SPHARK_PAIR_LOOP_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/hydro/pair_loop_*.cpp
     ${PROJECT_SOURCE_DIR}/src/hydro/modern_loop_*_avx512.cpp)
file(GLOB SPHARK_MODERN_LOOP_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/hydro/modern_loop_*.cpp)
list(FILTER SPHARK_MODERN_LOOP_SOURCES EXCLUDE REGEX "_avx512\\.cpp$")
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(${SPHARK_PAIR_LOOP_SOURCES} PROPERTIES COMPILE_OPTIONS "-fno-math-errno")
  set_source_files_properties(${SPHARK_MODERN_LOOP_SOURCES} PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
endif()
# sphark's N_Vector operations (src/integrate/state_vector_ops*.cpp: baseline, AVX2 and AVX-512
# builds by a target pragma, chosen at run time like the pair loops): no contraction of a
# product and a sum into a fused multiply-add (AVX-512 implies FMA), so that the three builds
# give bitwise the same results, those of SUNDIALS' serial vector.
file(GLOB SPHARK_VECTOR_OPS_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/integrate/state_vector_ops*.cpp)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(${SPHARK_VECTOR_OPS_SOURCES} PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
endif()

# ---- benchmarks (linked by the command and the tests; not installed) -------------------
file(GLOB SPHARK_BENCH_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bench/*.cpp)
add_library(sphark_bench STATIC ${SPHARK_BENCH_SOURCES})
target_include_directories(sphark_bench PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(sphark_bench PRIVATE ${SPHARK_WARNINGS})
target_link_libraries(sphark_bench PUBLIC sphark)

# ---- command ------------------------------------------------------------------
file(GLOB SPHARK_CLI_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/cli/*.cpp)
add_executable(sphark_cli ${SPHARK_CLI_SOURCES})
set_target_properties(sphark_cli PROPERTIES OUTPUT_NAME sphark)
target_compile_options(sphark_cli PRIVATE ${SPHARK_WARNINGS})
include(GNUInstallDirs)
# Where the command finds the cases its benches default to (src/cli/options.cpp default_case):
# the installed copy relative to the executable, else this source tree's.
target_compile_definitions(sphark_cli PRIVATE SPHARK_VERSION="${PROJECT_VERSION}"
                           SPHARK_INSTALLED_CASES="${CMAKE_INSTALL_DATADIR}/sphark/cases"
                           SPHARK_SOURCE_CASES="${PROJECT_SOURCE_DIR}/cases")
target_link_libraries(sphark_cli PRIVATE sphark sphark_bench CLI11::CLI11)

# ---- tests ----------------------------------------------------------------------
if(SPHARK_BUILD_TESTS)
  enable_testing()
  find_package(Boost 1.74 REQUIRED COMPONENTS unit_test_framework)
  file(GLOB SPHARK_TEST_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/test_*.cpp)
  add_executable(sphark_tests ${PROJECT_SOURCE_DIR}/tests/main.cpp ${SPHARK_TEST_SOURCES})
  target_compile_options(sphark_tests PRIVATE ${SPHARK_WARNINGS})
  target_compile_definitions(sphark_tests PRIVATE
    SPHARK_SOURCE_DIR="${PROJECT_SOURCE_DIR}" BOOST_TEST_DYN_LINK)
  target_include_directories(sphark_tests PRIVATE ${HDF5_C_INCLUDE_DIRS})
  target_link_libraries(sphark_tests PRIVATE sphark sphark_bench Boost::unit_test_framework ${HDF5_C_LIBRARIES})
  # One CTest test per test file: tests/test_NAME.cpp holds BOOST_AUTO_TEST_SUITE(NAME).
  foreach(src IN LISTS SPHARK_TEST_SOURCES)
    get_filename_component(stem ${src} NAME_WE)
    string(REGEX REPLACE "^test_" "" suite ${stem})
    add_test(NAME ${suite} COMMAND sphark_tests --run_test=${suite} --log_level=test_suite)
    set_tests_properties(${suite} PROPERTIES LABELS "unit")
  endforeach()
endif()

include(cmake/install.cmake)       # cmake --install: headers, library, CLI, find_package(sphark)
include(cmake/fuzz.cmake)          # -DSPHARK_FUZZ=ON (clang): libFuzzer targets fuzz_case, fuzz_set, fuzz_h5 (tools/fuzz)
include(cmake/extra_tests.cmake)   # CLI, restart, failure, install, ParaView tests
include(cmake/capi_test.cmake)     # the C API's failures, from C (tests/capi/capi_errors.c)
