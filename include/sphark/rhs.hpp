// The SPH right-hand side (DESIGN.md "Rhs"): the one function every integrator calls.
//
//   int sphark::rhs(sunrealtype t, N_Vector y, N_Vector ydot, void* user_data)
//
// with user_data a sphark::OdeSystem* (a sphark::System for SPH). It follows SUNDIALS' return-code contract: 0 success,
// 1 (> 0, recoverable) for a non-physical state (ρ ≤ 0, E < 0, a non-finite value: the
// integrator may retry with a smaller step), −1 (< 0, fatal) for an internal error.
// Each evaluation also records the time-step limits (23)–(24) of the state it saw, so a
// CFL step never needs an extra evaluation.
#pragma once

#include <sundials/sundials_nvector.h>
#include <sundials/sundials_types.h>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "sphark/external_force.hpp"
#include "sphark/scene.hpp"
#include "sphark/state.hpp"

namespace sphark {

// Δt_1 = min_i sqrt(h/|a_i|) (23) and Δt_2 = min_i h/(c_i + 1.2(α c_i + β max_j|μ_ij|)) (24),
// before the Courant number: Δt = K · min(Δt_1, Δt_2) (22).
struct StepLimits {
  double force = std::numeric_limits<double>::infinity();
  double courant = std::numeric_limits<double>::infinity();
  double min() const { return force < courant ? force : courant; }
};

// Why the last evaluation refused a state (for the error message of a failed run).
struct RhsFailure {
  double time = 0.0;
  std::int64_t particle_id = -1;
  std::string reason;
};

// Physics constants of the scene, as the pair loop sees them.
struct PhysicsParameters {
  int dimension = 1;
  double gamma = 5.0 / 3.0;
  double h = 0.0;
  Viscosity viscosity;
  std::array<bool, 3> periodic{false, false, false};
  std::array<double, 3> domain_min{}, domain_max{};
  ExternalForce external;  // none unless the case asks
};

// Per-particle constants (not part of the ODE state).
struct ParticleConstants {
  std::vector<double> mass;
  std::vector<std::int64_t> id;
};

// What every integrator needs of a system: ẏ = f(t, y) with SUNDIALS' return codes, and the
// step limits (23)–(24) of the state the last evaluation saw. Tests implement it for plain
// ODEs; System implements it for SPH.
class OdeSystem {
 public:
  virtual ~OdeSystem() = default;
  // ẏ = f(t, y) over raw arrays of state_size() doubles; the return code as rhs().
  virtual int evaluate(double t, const double* y, double* ydot) = 0;
  virtual std::size_t state_size() const = 0;
  // Limits (23)–(24) of the most recent successful evaluation.
  const StepLimits& last_limits() const { return limits_; }
  // Evaluations so far (each call of evaluate() that computed a derivative).
  long evaluations() const { return evaluations_; }
  // Threads the system's own loops run on (0: OpenMP's default); an integrator's vector
  // arithmetic on the state uses as many.
  virtual int threads() const { return 1; }

 protected:
  StepLimits limits_;
  long evaluations_ = 0;
};

// What a particle of the state is. Everything but gas is boundary machinery (SPEC §2): it
// takes part in the sums (7)–(9) as a neighbour; its own derivatives are those of its kind.
enum class ParticleKind : std::uint8_t {
  gas,       // evolves by (7)–(10)
  inflow,    // inflow zone: moves with the prescribed velocity, state fixed (§2.3)
  buffer,    // outflow buffer zone: moves on with the state it had at the outlet (§2.3)
  monaghan,  // Monaghan wall particle: fixed position and state, repulsive force (25) (§2.1)
  morris,    // Morris wall particle: fixed position, zero velocity, ρ and E evolve (§2.2)
};

// The SPH system of one scene, dimension-erased: the runtime Scene picks a compiled
// specialisation once, at construction (DESIGN.md principle 2).
class System : public OdeSystem {
 public:
  std::size_t state_size() const override { return layout_.size(); }

  // The kind of each particle of the state; null: all are gas (a scene without walls or
  // flow boundaries).
  virtual const std::vector<ParticleKind>* kinds() const { return nullptr; }
  bool is_gas(std::size_t i) const {
    const auto* k = kinds();
    return !k || (*k)[i] == ParticleKind::gas;
  }
  // Between steps (DESIGN "BoundaryActions"): inflow, outflow and re-entry on the state y.
  // Returns the new state when particles were created, removed or reset — the integrator
  // must then be re-initialised with it — or nothing.
  virtual bool has_particle_actions() const { return false; }
  virtual std::optional<std::vector<double>> update_particle_set(double /*t*/, std::span<const double> /*y*/) {
    return std::nullopt;
  }

  // Number of threads the pair loop uses (0: OpenMP's default).
  virtual void set_threads(int threads) = 0;
  int threads() const override = 0;

  // A new particle set (count, masses, ids) for the same physics: what inflow, outflow and
  // re-entry do between steps. The scratch is kept and grows as needed (no new system).
  virtual void set_particles(ParticleConstants c) {
    if (c.mass.size() != c.id.size()) throw std::invalid_argument("set_particles: mass and id arrays differ in length");
    particles_ = std::move(c);
    layout_.n = particles_.mass.size();
  }

  // New masses for the particles (same count): for a boundary whose particles' masses follow
  // the state (mirrored Morris walls); the next evaluation uses them.
  void set_masses(std::span<const double> m) {
    if (m.size() != particles_.mass.size()) throw std::invalid_argument("set_masses: wrong number of masses");
    std::copy(m.begin(), m.end(), particles_.mass.begin());
  }

  const StateLayout& layout() const { return layout_; }
  const PhysicsParameters& parameters() const { return params_; }
  const ParticleConstants& particles() const { return particles_; }
  std::size_t particle_count() const { return layout_.n; }
  double h() const { return params_.h; }

  // Wall time spent in evaluate(), split into neighbour build (cell list and gather) and
  // the pair loop, accumulated over all evaluations (for `sphark bench rhs`).
  struct Profile {
    double build_seconds = 0.0, pair_seconds = 0.0, total_seconds = 0.0;
  };
  virtual Profile profile() const { return profile_; }
  virtual void reset_profile() { profile_ = {}; }

  // The reason of the most recent refused state, cleared by a successful evaluation.
  const std::optional<RhsFailure>& failure() const { return failure_; }

  // p = (γ − 1) ρ E (10), for output.
  double pressure(double density, double energy) const { return (params_.gamma - 1.0) * density * energy; }

 protected:
  System(PhysicsParameters p, ParticleConstants c, StateLayout l)
      : params_(std::move(p)), particles_(std::move(c)), layout_(l) {}

  PhysicsParameters params_;
  ParticleConstants particles_;
  StateLayout layout_;
  Profile profile_;
  std::optional<RhsFailure> failure_;
};

std::unique_ptr<System> make_system(PhysicsParameters params, ParticleConstants constants);

// SUNDIALS-signature entry point (ARKRhsFn / CVRhsFn): user_data is an OdeSystem*
// (a sphark::System for SPH). A state vector of the wrong length is a fatal error (−1).
int rhs(sunrealtype t, N_Vector y, N_Vector ydot, void* user_data);

}  // namespace sphark
