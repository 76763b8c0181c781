// Scene: the validated, immutable description of one run (DESIGN.md "Scene").
// Built by config.hpp from a TOML case file; everything downstream reads it, nothing edits it.
// No TOML, HDF5 or SUNDIALS type appears here.
#pragma once

#include <array>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace sphark {

// What happens at one side of the domain along one axis (SPEC §2).
enum class BoundaryKind { free, periodic };

// A primitive gas state: density ρ, pressure p, velocity u (components beyond the
// dimension are zero).
struct GasState {
  double density = 0.0;
  double pressure = 0.0;
  std::array<double, 3> velocity{0.0, 0.0, 0.0};
};

// An axis-aligned box of the domain filled with gas in one initial state.
struct Region {
  std::string name;
  std::array<double, 3> min{0.0, 0.0, 0.0};
  std::array<double, 3> max{0.0, 0.0, 0.0};
  GasState state;
};

// Monaghan artificial viscosity (11)–(12).
struct Viscosity {
  bool enabled = true;
  double alpha = 1.0;
  double beta = 2.0;
  double epsilon = 0.01;
};

enum class IntegratorMethod { rk2, arkode };
enum class StepMode { fixed, adaptive };

struct IntegratorSettings {
  IntegratorMethod method = IntegratorMethod::rk2;
  // ARKODE only.
  StepMode mode = StepMode::fixed;
  std::string table;         // SUNDIALS name ("ARKODE_HEUN_EULER_2_1_2") or "midpoint";
                             // empty: midpoint for fixed, Heun–Euler for adaptive
  double rtol = 1e-4;        // adaptive only
  double atol = 1e-8;        // adaptive only
  // All methods: Courant number K of (22).
  double courant = 0.3;
  long max_steps = 10'000'000;  // safety net against a run that never ends
};

struct OutputSettings {
  std::vector<double> times;  // snapshot times, increasing, the last one is the end time
  std::string file;           // default: <case name>.h5 in the working directory
  bool initial_snapshot = true;  // also write the state at t = 0
};

struct Scene {
  std::string name;       // case name (file stem)
  int dimension = 1;      // 1, 2 or 3
  double gamma = 5.0 / 3.0;

  std::array<double, 3> domain_min{0.0, 0.0, 0.0};
  std::array<double, 3> domain_max{0.0, 0.0, 0.0};
  // boundary[axis][0] at domain_min[axis], boundary[axis][1] at domain_max[axis].
  std::array<std::array<BoundaryKind, 2>, 3> boundary{};

  std::vector<Region> regions;

  std::size_t particle_count = 0;  // requested total of gas particles
  double h_factor = 1.3;           // h = h_factor × lattice spacing
  // Replace the step of ρ and p between regions by its SPH interpolant (setup.hpp).
  bool smooth_interfaces = false;

  Viscosity viscosity;
  IntegratorSettings integrator;
  OutputSettings output;

  std::string case_text;  // the case as TOML, overrides applied (stored in the output)

  double end_time() const { return output.times.empty() ? 0.0 : output.times.back(); }
  bool periodic(int axis) const { return boundary[axis][0] == BoundaryKind::periodic; }
};

// A case file that cannot be run: the message names the key, the value and what is allowed.
struct CaseError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace sphark
