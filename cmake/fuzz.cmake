# libFuzzer targets (clang only; tools/fuzz builds and runs them): tests/fuzz/fuzz_case.cpp (bytes
# as a case file), fuzz_set.cpp (bytes as --set overrides of a case), fuzz_h5.cpp (bytes as a
# restart file and as an [initial] file). Configure the whole build with
# -fsanitize=fuzzer-no-link,address,undefined in CMAKE_CXX_FLAGS so that the library is
# instrumented too (see the comment in fuzz_case.cpp).
option(SPHARK_FUZZ "Build the libFuzzer targets fuzz_case, fuzz_set, fuzz_h5 (clang only)" OFF)
if(SPHARK_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "SPHARK_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
  foreach(t case set h5)
    add_executable(fuzz_${t} ${PROJECT_SOURCE_DIR}/tests/fuzz/fuzz_${t}.cpp)
    target_link_libraries(fuzz_${t} PRIVATE sphark)
    target_compile_definitions(fuzz_${t} PRIVATE SPHARK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer,address,undefined)
  endforeach()
endif()
