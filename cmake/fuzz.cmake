# libFuzzer target for the case reader and set-up (tests/fuzz/fuzz_case.cpp). Clang only;
# configure the whole build with -fsanitize=fuzzer-no-link,address,undefined in
# CMAKE_CXX_FLAGS so that the library is instrumented too (see the comment in the source).
option(SPHARK_FUZZ "Build the libFuzzer target fuzz_case (clang only)" OFF)
if(SPHARK_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "SPHARK_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
  add_executable(fuzz_case ${PROJECT_SOURCE_DIR}/tests/fuzz/fuzz_case.cpp)
  target_link_libraries(fuzz_case PRIVATE sphark)
  target_compile_options(fuzz_case PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_case PRIVATE -fsanitize=fuzzer,address,undefined)
endif()
