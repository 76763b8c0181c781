// libFuzzer target: arbitrary bytes as an HDF5 file given to sphark as a restart file
// (`--restart`, run.hpp load_restart, then the Simulation that restores it) and as an initial-
// condition file (`[initial] file`, initial_file.hpp, through make_initial_conditions).
//
// The bytes are written to a file of this process; the scenes are small copies of cases of the
// source tree (200 particles, 1D): shock_tube_1d (gas only) and wall_morris_1d (a boundary
// group), for the restart; the shock tube's domain with [initial] file, for the initial
// conditions. Seeds: outputs of those cases and a minimal-layout file (tools/fuzz makes them),
// which the fuzzer mutates.
//
// Contract under test: a file either restarts / sets up, or is refused with sphark::CaseError.
// Anything else — another exception, a crash or a sanitizer report in sphark's code, a hang —
// is a finding. (A defect inside libhdf5 on a corrupt file is reported as such: sphark cannot
// validate a file before HDF5 has parsed it.)
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <optional>
#include <string>

#include "sphark/config.hpp"
#include "sphark/run.hpp"
#include "sphark/setup.hpp"
#include "sphark/simulation.hpp"

namespace {
std::string file_name;
std::optional<sphark::Scene> gas, walls, initial;

sphark::Scene small(const std::string& name, std::vector<std::string> extra = {}) {
  extra.push_back("particles.count=200");
  return sphark::load_scene(SPHARK_SOURCE_DIR "/cases/" + name + ".toml", extra);
}
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  file_name = "/tmp/sphark_fuzz_h5_" + std::to_string(getpid()) + ".h5";
  std::ofstream(file_name, std::ios::binary | std::ios::trunc).flush();  // exists before the case names it
  gas = small("shock_tube_1d");
  walls = small("wall_morris_1d");
  // The shock tube's domain and physics, the particles from the file.
  initial = sphark::parse_scene(
      "dimension = 1\ngamma = 1.6666666666666667\n[domain]\nmin = [-1.0]\nmax = [1.0]\n"
      "[initial]\nfile = \"" + file_name + "\"\n[output]\ntimes = [0.1]\n",
      "fuzz_initial.toml");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  {
    std::ofstream out(file_name, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  for (const sphark::Scene* scene : {&*gas, &*walls}) {
    try {
      sphark::StartPoint start = sphark::load_restart(*scene, file_name, -1);
      sphark::Simulation sim(*scene, 1, std::move(start));  // restores the boundary group
    } catch (const sphark::CaseError&) {
    }
  }
  try {
    (void)sphark::make_initial_conditions(*initial);
  } catch (const sphark::CaseError&) {
  }
  return 0;
}
