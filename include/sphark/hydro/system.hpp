// The SPH system of one scene: the right-hand side f(t, y) of SPEC (7)–(12) with every
// boundary kind of the scene inside it (DESIGN.md "Rhs"), as the OdeSystem every integrator
// calls (sphark::rhs is its SUNDIALS-signature entry point, rhs.hpp).
//
// One evaluation, top to bottom:
//   1. check the state (ρ > 0, E ≥ 0, everything finite: else a recoverable failure naming
//      the particle);
//   2. the boundaries set the fields of their read-only particles that follow the state (the
//      mirrored Morris walls);
//   3. the pair sums over the state's particles and the read-only ones (src/hydro/pair_loop.hpp:
//      cell list, the pair terms of hydro/pair_terms.hpp, external forces) and the step limits
//      (23)–(24);
//   4. each boundary's law on the particles it owns and its forces on the gas (the repulsion
//      (25) of Monaghan walls).
// Between steps, update_particle_set() applies the boundaries' actions (inflow, outflow,
// re-entry). The runtime scene picks a compiled specialisation of the pair sums once, at
// construction (kernel, dimension, features, instruction set: DESIGN.md principle 2).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <stdexcept>
#include <utility>
#include <vector>

#include "sphark/eos.hpp"
#include "sphark/external_force.hpp"
#include "sphark/integrate/ode_system.hpp"
#include "sphark/kernels/kernels.hpp"
#include "sphark/parallel/communicator.hpp"
#include "sphark/scene.hpp"
#include "sphark/state.hpp"

namespace sphark {

// The physics constants of the pair sums.
struct PhysicsParameters {
  int dimension = 1;
  EquationOfState eos;                         // (10), or isothermal
  KernelKind kernel = KernelKind::cubic_spline;  // (6) by default
  double h = 0.0;                              // the constant smoothing length
  Viscosity viscosity;                         // (11)–(12)
  SchemeOptions scheme;                        // beyond the paper's scheme (scene.hpp)
  // Axes across which the neighbour search wraps (26): periodic and re-entry sides.
  std::array<bool, 3> wraps{false, false, false};
  std::array<double, 3> domain_min{}, domain_max{};
  ExternalForce external;  // none unless the case asks
  // The paper's constant h; with scheme.adaptive_h the initial h of the lattice (h_factor × its
  // largest spacing), and h_i = eta (m_i/ρ_i)^{1/D} per particle in the Rhs.
  double support_radius() const { return kernel_info(kernel).support * h; }
  double eta = 1.3;  // particles.h_factor
};

// Per-particle constants of the state's particles (not part of the ODE state).
struct ParticleConstants {
  std::vector<double> mass;
  std::vector<std::int64_t> id;
};

// What a particle is. Everything but gas is boundary machinery (SPEC §2): it takes part in
// the sums (7)–(9) as a neighbour; its own derivatives are those of its kind.
enum class ParticleKind : std::uint8_t {
  gas,       // in the state; evolves by (7)–(10)
  inflow,    // in the state; inflow zone: moves with the prescribed velocity, state fixed (§2.3)
  buffer,    // in the state; outflow buffer zone: moves on with the state it left with (§2.3)
  monaghan,  // read-only: Monaghan wall particle, fixed in every field, repulsion (25) (§2.1)
  morris,    // read-only position: Morris wall particle at rest; its ρ and E are in the state's
             // wall block and evolve by (7)–(8) (§2.2)
};

// The boundary particles outside the state's particle blocks (read-only neighbours, DESIGN
// principle 4), in the order the pair sums index them (before the state's particles).
// velocity and mass are as the sums see them (a mirrored Morris particle's follow the gas);
// density and energy of Morris particles are copied from the state's wall block.
struct Halo {
  std::vector<double> position, velocity;  // D per particle
  std::vector<double> density, energy, mass;
  std::vector<std::int64_t> id;
  std::vector<ParticleKind> kind;
  std::size_t size() const { return id.size(); }
};

// Wall time of the Rhs, accumulated over evaluations (`sphark run -v`, `sphark bench rhs`).
struct RhsTimings {
  double build_seconds = 0.0;    // cell list and gather
  double pair_seconds = 0.0;     // the pair loop
  double scatter_seconds = 0.0;  // back to the state's order, external forces, step limits
  double total_seconds = 0.0;    // the whole evaluation (also the state check and boundaries)
};

namespace hydro {
class PairLoop;
// The instruction set of the pair loop on this machine: "avx512" (F, VL, DQ), "avx2" (with FMA)
// or "baseline" — the best the CPU has, or the one the environment's SPHARK_KERNEL names
// (std::invalid_argument if it names one the CPU lacks, or no instruction set).
std::string pair_loop_isa();
}
namespace boundary {
class Boundary;
struct ParticleRecord;
struct Evaluation;
}  // namespace boundary
namespace hydro {
struct PairInput;
}  // namespace hydro
namespace parallel {
class Domain;
struct LocalParticles;
struct ParticleView;
}  // namespace parallel

// The particle set of a system with boundaries beyond the fields of the state — what a restart
// needs to continue it (docs/restart-and-failures.md): every state particle's mass, id, kind
// and owning boundary (index in the system's boundary list, or −1), in state order; the id the
// next new particle gets; and per boundary, its kind, axis, side and what its save hook wrote.
struct ParticleSet {
  struct Side {
    BoundaryKind kind;
    int axis = 0, side = 0;
    std::vector<std::pair<std::string, double>> saved;
  };
  ParticleConstants constants;
  std::vector<ParticleKind> kinds;
  std::vector<int> owners;
  std::int64_t next_id = 0;
  std::vector<Side> sides;
};

class SphSystem final : public OdeSystem {
 public:
  // Gas only: no boundary particles, no boundary actions.
  SphSystem(PhysicsParameters params, ParticleConstants constants);
  // With the boundaries of a scene: make_scene_system (boundary/scene_system.hpp).
  SphSystem(PhysicsParameters params, ParticleConstants constants, StateLayout layout, Halo halo,
            std::vector<ParticleKind> kinds, std::vector<int> owners,
            std::vector<std::unique_ptr<boundary::Boundary>> boundaries, std::int64_t next_id);
  ~SphSystem() override;
  SphSystem(const SphSystem&) = delete;
  SphSystem& operator=(const SphSystem&) = delete;

  int evaluate(double t, const double* y, double* ydot) override;
  std::size_t state_size() const override { return layout_.size(); }

  // Threads of the Rhs (0: OpenMP's default).
  void set_threads(int threads) { threads_ = threads; }
  int threads() const override { return threads_; }

  const StateLayout& layout() const { return layout_; }
  const PhysicsParameters& parameters() const { return params_; }
  const EquationOfState& eos() const { return params_.eos; }
  double h() const { return params_.h; }
  // The state's particles (gas and flow-boundary particles): masses, ids, kinds.
  const ParticleConstants& particles() const { return particles_; }
  std::size_t particle_count() const { return layout_.n; }
  std::span<const ParticleKind> kinds() const { return kinds_; }
  bool is_gas(std::size_t i) const { return kinds_.empty() || kinds_[i] == ParticleKind::gas; }
  std::size_t gas_count() const;
  // The read-only boundary particles (walls), as the last evaluation saw them.
  const Halo& halo() const { return halo_; }
  bool has_boundaries() const { return !boundaries_.empty(); }
  // Morris wall particles of the whole system (the state's wall block holds this rank's).
  std::size_t total_wall_count() const { return all_walls_.size(); }

  // p of the equation of state (10), for output.
  double pressure(double density, double energy) const { return params_.eos.pressure(density, energy); }

  // Between steps (DESIGN "BoundaryActions"): inflow, outflow and re-entry on the state y.
  // Returns the new state when particles were created, removed or reset — the integrator must
  // then be re-initialised with it — or nothing. Decomposed: collective, on this rank's
  // particles, with the serial run's order and new ids, and a new state on every rank when any
  // rank's particles changed (distribute).
  bool has_particle_actions() const;
  std::optional<std::vector<double>> update_particle_set(double t, std::span<const double> y);

  // Restart: the particle set (particle_set), and a saved one put back in place of the set-up's
  // (restore_particle_set: each boundary restores what it saved). std::invalid_argument naming
  // what does not fit this system (sizes, an owner that is not a boundary owning particles of
  // that kind, a boundary's saved value) — the system is then unchanged.
  ParticleSet particle_set() const;
  void restore_particle_set(const ParticleSet& set);

  // A new particle set (count, masses, ids) for the same physics, for a system without
  // boundaries (tests, a user's own particle management). The scratch is kept.
  void set_particles(ParticleConstants c);

  RhsTimings timings() const;
  void reset_timings();

  // Domain decomposition over the ranks of `comm` (issue 13; src/parallel/domain.hpp): keeps
  // this rank's share of the particles of `y` — the whole set-up's state, the same on every
  // rank — and returns its state; the Rhs then exchanges halo copies with the other ranks, and
  // its step limits are global. Every boundary kind, the paper's scheme (std::invalid_argument
  // for the modern scheme). Collective, like everything below, and update_particle_set with it.
  std::vector<double> distribute(const parallel::Communicator& comm, std::span<const double> y);
  bool distributed() const { return domain_ != nullptr; }
  const parallel::Domain* domain() const { return domain_.get(); }
  // Between steps: each particle to the rank that owns its position now. This rank's new state,
  // or nothing when no particle changed rank (the same on every rank).
  std::optional<std::vector<double>> migrate(std::span<const double> y);
  // A snapshot's share of this rank (write_state_snapshot writes the shares collectively): the
  // particles of its key block (parallel::Domain::key_block: about 1/P of all, whichever rank
  // holds them), in the serial run's order — their particle set (constants, kinds, owners; next
  // id and sides), their state (that layout, with every Morris wall's block, total_wall_count(),
  // on rank 0 and none on the others) and the key of the first. Not decomposed: this system's
  // particle set and y. Collective.
  struct OutputBlock {
    ParticleSet set;
    std::vector<double> state;
    std::size_t first_key = 0, walls = 0;
  };
  OutputBlock output_block(std::span<const double> y) const;

 private:
  int evaluate_distributed(double t, const double* y, double* ydot);
  void limit_touched(const StateView& dv, StepLimits& limits) const;
  void each_boundary(boundary::Evaluation& ev, void (boundary::Boundary::*hook)(boundary::Evaluation&));
  hydro::PairInput halo_input() const;
  parallel::ParticleView local_particles(const double* y) const;

  void rebuild(const std::vector<boundary::ParticleRecord>& ps);
  std::string side_name(std::size_t b) const;
  void update_limit_mask();
  int check_state(double t, const double* y);

  PhysicsParameters params_;
  ParticleConstants particles_;
  StateLayout layout_;
  Halo halo_;
  std::vector<ParticleKind> kinds_;  // per state particle; empty: all gas
  std::vector<int> owners_;          // per state particle: the boundary it belongs to, or −1
  std::vector<std::unique_ptr<boundary::Boundary>> boundaries_;
  std::vector<std::vector<std::size_t>> owned_;  // per boundary: the state particles it owns
  std::vector<std::size_t> morris_halo_;         // halo index of each wall-block entry
  std::vector<std::size_t> all_walls_;           // halo index of every Morris wall, the serial block's order
  std::unique_ptr<hydro::PairLoop> pairs_;
  std::vector<std::uint8_t> limit_mask_;         // per pair-sum index: criteria (23)/(24) it bounds
  std::vector<double> halo_drho_, halo_dene_;    // the pair sums of the halo particles
  std::vector<std::size_t> touched_;             // gas particles a boundary force acted on
  std::int64_t next_id_ = 0;
  int threads_ = 0;
  double other_seconds_ = 0.0;
  std::unique_ptr<parallel::Domain> domain_;       // null: this process holds every particle
  // The decomposed Rhs's read-only block (walls, then other ranks' copies), its keys and mask.
  std::vector<double> b_position_, b_velocity_, b_density_, b_energy_, b_mass_;
  std::vector<std::int64_t> key_;
  std::vector<std::uint8_t> mask_;
  // Decomposed Morris walls: each has one owner, the rank whose slab holds it, whose state's
  // wall block carries its ρ and E and whose Rhs makes its sums and mirror values; every rank
  // holds all walls' positions and receives the others' fields each Rhs (share_walls).
  std::vector<std::vector<std::size_t>> walls_of_rank_;  // per rank: its walls (indices of all_walls_)
  std::vector<char> halo_owned_;                         // per halo particle: a Morris wall this rank owns
  std::vector<double> reach_, wall_share_;
  long long failure_order_ = -1;  // check_state's failing particle's place in the serial check
  void own_walls();
  std::vector<double> walls_everywhere(const double* y) const;
  void share_walls();
  std::vector<double> adopt(const parallel::LocalParticles& p, std::span<const double> walls);
  // Decomposed particle sets: each particle's serial state index (its key: the order of its
  // sums) and its kind and owner as the decomposition carries them (tags).
  std::vector<std::int64_t> keys_;
  std::vector<std::int32_t> tags_;
  void retag();
  void renumber(const std::vector<double>& all, const std::vector<double>& events,
                std::vector<boundary::ParticleRecord>& next, std::vector<std::int64_t>& keys);
};

// A system of gas particles only (tests, benchmarks, set-up); throws std::invalid_argument for
// inconsistent constants or h ≤ 0.
std::unique_ptr<SphSystem> make_system(PhysicsParameters params, ParticleConstants constants);

}  // namespace sphark
