# The C API's failures tested from C (tests/capi/capi_errors.c): a C11 program on
# include/sphark/sphark.h, linked to the library, run as CTest test capi_errors (label "unit").
if(NOT SPHARK_BUILD_TESTS)
  return()
endif()

add_executable(capi_errors ${PROJECT_SOURCE_DIR}/tests/capi/capi_errors.c)
set_target_properties(capi_errors PROPERTIES
  C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
  LINKER_LANGUAGE CXX)  # the static library's C++ runtime (and OpenMP) are linked as C++
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(capi_errors PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
endif()
target_link_libraries(capi_errors PRIVATE sphark)
# tools/test_sanitizers builds only the target sphark_tests before `ctest -L unit`: building
# sphark_tests builds this one too, so the label's every test exists there.
add_dependencies(sphark_tests capi_errors)

add_test(NAME capi_errors COMMAND capi_errors ${PROJECT_SOURCE_DIR})
set_tests_properties(capi_errors PROPERTIES LABELS "unit" TIMEOUT 120)
