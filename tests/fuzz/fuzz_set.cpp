// libFuzzer target: arbitrary bytes as `--set` overrides of a case (docs/command.md), through
// the case reader and the set-up: each line of the input is one override KEY=VALUE applied, in
// order, to a base case (the text of SPHARK_FUZZ_CASE, default cases/shock_tube_1d.toml of the
// source tree), then parse_scene (config.hpp) and make_initial_conditions (setup.hpp, which
// plans every derived quantity first).
//
// Contract under test: any overrides either give a Scene whose set-up succeeds, or throw
// sphark::CaseError. Anything else (another exception, a crash, a sanitizer report, a hang) is
// a finding. As in fuzz_case.cpp the particle count is capped before set-up (the fuzzer's cap,
// not the library's: the library's own limit is the machine's memory, which a fuzzer would hit).
//
// Build and run: tools/fuzz (or the commands in fuzz_case.cpp with --target fuzz_set).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "fuzz_common.hpp"

namespace {
std::string base_case;

std::string read_file(const char* path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* path = std::getenv("SPHARK_FUZZ_CASE");
  base_case = read_file(path ? path : SPHARK_SOURCE_DIR "/cases/shock_tube_1d.toml");
  if (base_case.empty()) std::abort();  // a target without its base case would test nothing
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::string> overrides;
  std::string line;
  for (std::size_t i = 0; i <= size; ++i) {
    if (i == size || data[i] == '\n') {
      if (!line.empty()) overrides.push_back(line);
      line.clear();
    } else {
      line.push_back(static_cast<char>(data[i]));
    }
  }
  return sphark_fuzz::parse_and_set_up(base_case, overrides);
}
