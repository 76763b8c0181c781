// libFuzzer target: arbitrary bytes as a case file, through the case reader and the set-up
// (config.hpp parse_scene, setup.hpp make_initial_conditions).
//
// Contract under test: any input either yields a Scene whose set-up succeeds, or throws
// sphark::CaseError. Anything else (another exception, a crash, a sanitizer report, a hang)
// is a finding. Particle counts are capped before set-up to keep each input fast; the cap is
// the fuzzer's, not the library's.
//
// Build (clang only):  cmake -S . -B build-fuzz -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++
//                        -DSPHARK_FUZZ=ON -DSPHARK_BUILD_TESTS=OFF
//                        "-DCMAKE_CXX_FLAGS=-fsanitize=fuzzer-no-link,address,undefined -g -O1"
//                      cmake --build build-fuzz --target fuzz_case
// Run:                 build-fuzz/fuzz_case -max_total_time=600 CORPUS_DIR cases/
// Replay a file:       build-fuzz/fuzz_case FILE
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return sphark_fuzz::parse_and_set_up(std::string_view(reinterpret_cast<const char*>(data), size));
}
