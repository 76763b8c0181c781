// Shared by the libFuzzer targets fuzz_case.cpp and fuzz_set.cpp: a case text (and overrides)
// through the case reader and the set-up. Returns libFuzzer's code: 0, or -1 for an input not
// worth keeping (a count above the fuzzer's cap, not the library's: its own limit is the
// machine's memory, which a fuzzer would hit). A CaseError is the contract's answer; anything
// else escapes and is a finding.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "sphark/config.hpp"
#include "sphark/setup.hpp"

namespace sphark_fuzz {

constexpr std::size_t max_particles = 20'000;

inline int parse_and_set_up(std::string_view text, const std::vector<std::string>& overrides = {}) {
  sphark::Scene scene;
  try {
    scene = sphark::parse_scene(text, "fuzz.toml", overrides);
  } catch (const sphark::CaseError&) {
    return 0;
  }
  if (scene.particle_count > max_particles) return -1;  // -1: do not add to the corpus
  try {
    (void)sphark::make_initial_conditions(scene);
  } catch (const sphark::CaseError&) {
  }
  return 0;
}

}  // namespace sphark_fuzz
