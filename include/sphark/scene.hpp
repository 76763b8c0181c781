// Scene: the validated, immutable description of one run (DESIGN.md "Scene").
// Built by config.hpp from a TOML case file; everything downstream reads it, nothing edits it.
// No TOML, HDF5 or SUNDIALS type appears here.
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "sphark/eos.hpp"
#include "sphark/external_force.hpp"
#include "sphark/kernels/kernels.hpp"
#include "sphark/user_initial.hpp"

namespace sphark {

// What happens at one side of the domain along one axis (SPEC §2); the kinds, their names and
// properties: boundary/registry.hpp.
enum class BoundaryKind { free, periodic, monaghan, morris, inflow, outflow, reentry };

// The repulsive force (25) of Monaghan walls. 0 = the default: D = the largest c² + |u|² of
// the initial regions (SPEC: "of the order of the square of the largest expected speed");
// r0 = half the lattice spacing, the distance of the first gas layer from the wall line, so
// the force vanishes at the start.
struct MonaghanWall {
  double D = 0.0;
  double r0 = 0.0;
};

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
  // [[regions]] velocity_radial = v: adds v r̂ to the velocity, r̂ the unit vector from the
  // domain centre (0 at the centre); v < 0 is a radial inflow (Noh's implosion: v = −1).
  double velocity_radial = 0.0;
  // Fields given as expressions (user_initial.hpp); `state` then holds their mean over the box.
  RegionExpressions expressions;
  // Where the case gives the density and the pressure, as the reader's messages write it
  // ("FILE:LINE: regions.1.density = 0.125"; empty for a Region made in code): the start check
  // (setup.hpp, check_consistent_start) names the key it refuses.
  std::string density_source, pressure_source;
};

// [blast]: energy deposited at a point (Sedov–Taylor): `energy` (total, not per mass) is added
// to the internal energy of the gas particles within `radius` of `centre` (default the domain
// centre), the specific energy of each in proportion to the cubic spline (6) W(|r − centre|)
// of support `radius`: ΔE_i = E W_i / Σ_j m_j W_j (smooth; a top hat blows up, setup.cpp).
struct Blast {
  double energy = 0.0;
  double radius = 0.0;
  std::array<double, 3> centre{0.0, 0.0, 0.0};
};

// [perturbation]: a sinusoidal velocity along x, u_x += velocity · sin(2π k (x − x_min)/L_x),
// L_x the domain length and k = wavelengths (a whole number: periodic in a periodic box).
struct Perturbation {
  double velocity = 0.0;
  long wavelengths = 1;
};

// [disk]: a 2D gas disk of density ρ(r) = ρ0 / cosh(r/L) (28) out to radius R, in rotational
// equilibrium v_φ² = r dΦ/dr + (r/ρ) dp/dr (SPEC §2.5); the alternative to [[regions]].
// Placement and velocities: setup.hpp (make_disk). The initial pressure profile is that of an
// isothermal or a polytropic gas; the gas then evolves with the scene's equation of state ([eos]).
enum class DiskPressure { isothermal, polytropic };
struct Disk {
  std::array<double, 3> centre{0.0, 0.0, 0.0};
  double rho0 = 1.0;    // central density ρ0
  double scale = 1.0;   // L
  double radius = 1.0;  // R
  DiskPressure initial_pressure = DiskPressure::isothermal;
  double sound_speed = 0.0;  // isothermal profile: p = c_s² ρ
  double K = 0.0;            // polytropic profile: p = K ρ^γ (γ = the scene's gamma)
};

// Monaghan artificial viscosity (11)–(12).
struct Viscosity {
  bool enabled = true;
  double alpha = 1.0;
  double beta = 2.0;
  double epsilon = 0.01;
};

// [sph]: the parts of the "modern" scheme (docs/cases.md "Schemes"), each settable alone. All
// off is the paper's scheme (constant h, constant α, no conductivity), the default, whose
// results do not depend on anything here.
struct SchemeOptions {
  // h_i = η (m_i/ρ_i)^{1/D} with η = particles.h_factor, and the grad-h terms Ω_i
  // (Springel & Hernquist 2002; Price 2012); false: the paper's constant h.
  bool adaptive_h = false;
  // Artificial conductivity in the energy equation (Price 2008), its coefficient α_u (0: none),
  // with the signal speed v_u = sqrt(|p_i − p_j| / ρ̄_ij) ...
  double conductivity = 0.0;
  // ... everywhere (price), or gated: only for the pairs whose pressure and energy differ in the
  // same sign, (p_i − p_j)(E_i − E_j) > 0, where smoothing E evens p out; 0 for the others,
  // where it would raise the pressure difference — a contact whose E is already as smooth as
  // its ρ (docs/cases.md "Schemes").
  enum class ConductivitySignal { price, gated };
  ConductivitySignal conductivity_signal = ConductivitySignal::price;
  // ... and, either way, 0 for the pairs whose pressures differ by at most this fraction θ of
  // their mean, |p_i − p_j| ≤ θ (p_i + p_j)/2: a contact then stops widening once its residual
  // pressure differences are that small (Price's v_u, ∝ √ of the blip, never stops).
  double conductivity_threshold = 0.0;
  // Morris & Monaghan (1997) viscosity switch: α_i in the ODE state, dα_i/dt =
  // −(α_i − α_min) σ c_i / h_i + max(−∇·u_i, 0)(α_max − α_i), α_max = viscosity.alpha.
  bool viscosity_switch = false;
  double alpha_min = 0.1;  // the switch's floor
  double decay = 0.1;      // σ: α decays over h/(σ c), ~10 smoothing lengths of sound travel
  // Balsara (1995) factor f_i = |∇·u| / (|∇·u| + |∇×u| + 1e-4 c_i/h_i) on α (shear flows).
  bool balsara = false;
  // Anything beyond the paper's scheme: the modern pair loop (src/hydro/modern_traversal.hpp).
  bool modern() const { return adaptive_h || conductivity > 0.0 || viscosity_switch || balsara; }
};

enum class IntegratorMethod { rk2, arkode, cvode };  // cvode: CVODE Adams, fixed-point iteration
enum class StepMode { fixed, adaptive };

struct IntegratorSettings {
  IntegratorMethod method = IntegratorMethod::rk2;
  // ARKODE only.
  StepMode mode = StepMode::fixed;
  std::string table;         // SUNDIALS name ("ARKODE_HEUN_EULER_2_1_2") or "midpoint";
                             // empty: midpoint for fixed, Heun–Euler for adaptive
  double rtol = 1e-4;        // ARKODE adaptive and CVODE
  double atol = 1e-8;        // ARKODE adaptive and CVODE
  // All methods: the Courant number K of (22) (integrator.courant).
  double courant_number = 0.3;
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
  // [eos]: the equation of state of the run (eos.hpp): the ideal gas (10) by default, or
  // isothermal with sound speed eos_sound_speed.
  EquationOfState::Kind eos_kind = EquationOfState::Kind::ideal_gas;
  double eos_sound_speed = 0.0;
  // [sph] kernel: the smoothing kernel (kernels/kernels.hpp); the cubic spline (6) by default.
  KernelKind kernel = KernelKind::cubic_spline;
  // [sph] scheme and its parts: the paper's scheme by default.
  SchemeOptions scheme;

  std::array<double, 3> domain_min{0.0, 0.0, 0.0};
  std::array<double, 3> domain_max{0.0, 0.0, 0.0};
  // boundary[axis][0] at domain_min[axis], boundary[axis][1] at domain_max[axis].
  std::array<std::array<BoundaryKind, 2>, 3> boundary{};

  std::vector<Region> regions;
  std::optional<Disk> disk;  // exactly one of regions and disk is given
  std::optional<InitialFile> initial;  // [initial] file: instead of regions and disk

  GasState inflow;              // [boundary.inflow]: state of inflow sides
  bool outflow_buffer = false;  // [boundary.outflow] buffer = true: buffered outflow
  MonaghanWall monaghan;        // [boundary.monaghan]
  // [boundary.morris] mirror: the sums see each Morris particle with the velocity and mass
  // of the gas at its mirror point (true, default), or as SPEC §2.2 states it literally —
  // u = 0 and its set-up mass (false: leaks once the reflected shock compresses the gas).
  bool morris_mirror = true;

  std::size_t particle_count = 0;  // requested total of gas particles
  double h_factor = 1.3;           // h = h_factor × lattice spacing
  // Replace the step of ρ and p between regions by its SPH interpolant (setup.hpp).
  bool smooth_interfaces = false;
  bool smooth_interfaces_given = false;  // the case (or an override) sets the key, true or false
  std::optional<Blast> blast;  // [blast], applied after the lattice and smooth_interfaces
  Perturbation perturbation;   // [perturbation] (none: velocity 0)

  Viscosity viscosity;
  ExternalForce external;  // [external]: none unless the case asks (external_force.hpp)
  IntegratorSettings integrator;
  OutputSettings output;

  std::string case_text;  // the case as TOML, overrides applied (stored in the output)

  double end_time() const { return output.times.empty() ? 0.0 : output.times.back(); }
  EquationOfState eos() const {
    return eos_kind == EquationOfState::Kind::ideal_gas ? EquationOfState::ideal_gas(gamma)
                                                        : EquationOfState::isothermal(gamma, eos_sound_speed);
  }
  // Both sides are periodic (the reader rejects periodic on one side only).
  bool periodic(int axis) const { return boundary[axis][0] == BoundaryKind::periodic; }
  bool has(BoundaryKind k) const {
    for (int a = 0; a < dimension; ++a)
      if (boundary[a][0] == k || boundary[a][1] == k) return true;
    return false;
  }
};

// A case file that cannot be run: the message names the key, the value and what is allowed.
struct CaseError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace sphark
