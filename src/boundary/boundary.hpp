// What a boundary kind can do (SPEC §2), as one interface: one class per kind in this folder,
// made by make_boundary (registry.cpp) for each side of the scene that needs one. The SPH
// system (src/hydro/system.cpp) calls them at four points:
//   set-up         create_particles: read-only wall particles (the halo, outside the ODE state)
//                  and particles the state carries (inflow zone, outflow buffer);
//   each Rhs call  prepare (before the pair sums: halo fields that follow the state) and apply
//                  (after them: the law of its own particles, its forces on the gas);
//   between steps  the fate of gas particles beyond its plane and of its own particles
//                  (inflow, outflow, re-entry);
//   always         whether the neighbour search wraps across its axis (the registry's `wraps`);
//   restart        save / restore: what the side keeps beyond the system's particle set (the
//                  particles it owns, the Morris wall block and the next id are the system's).
// Geometry: side 0 is at domain_min[axis], side 1 at domain_max[axis]; outward() is −1 or +1
// along the axis. Any axis of the scene.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "sphark/hydro/system.hpp"
#include "sphark/scene.hpp"
#include "sphark/state.hpp"

namespace sphark::boundary {

// One particle with all its fields: the set-up's and the between-step actions' unit.
struct ParticleRecord {
  std::array<double, 3> x{}, u{};
  double rho = 0.0, e = 0.0, m = 0.0;
  std::int64_t id = 0;
  ParticleKind kind = ParticleKind::gas;
  int owner = -1;  // the boundary a zone particle belongs to (index in the system's list)
};

// Gas of other ranks, read-only (D positions and velocities per particle; a decomposed Rhs's halo
// copies, in key order).
struct GasCopies {
  const double *position = nullptr, *velocity = nullptr, *density = nullptr, *mass = nullptr;
  const std::int64_t* key = nullptr;
  std::size_t n = 0;
};

struct BoundarySetup {
  const Scene& scene;
  const PhysicsParameters& params;
  double spacing;   // Δx of the gas lattice (the set-up's largest spacing)
  double gas_mass;  // mass of a gas particle
  std::int64_t& next_id;
  std::vector<ParticleRecord>& halo;   // read-only particles: walls
  std::vector<ParticleRecord>& state;  // the state's particles: the gas, then zone particles
  int self;                            // this boundary's index (owner of its zone particles)
};

struct Evaluation {
  const PhysicsParameters& params;
  ConstStateView y;
  std::span<const ParticleKind> kinds;  // of the state's particles
  std::span<const double> mass;         // of the state's particles
  std::span<const std::size_t> owned;   // the state particles this boundary owns
  Halo& halo;
  StateView dydt;                        // apply: the derivatives so far
  StepLimits& limits;                    // apply: (23)–(24) so far
  std::vector<std::size_t>& touched;     // apply: gas particles given a force (their (23) is redone)
  // A decomposed system (src/parallel/domain.hpp; otherwise empty): the other ranks' gas this
  // rank sees (halo copies: ids are keys), the keys of y's particles in the serial sums' order
  // (empty: their index) and, per halo particle, whether this rank owns it (empty: all).
  const GasCopies* copies = nullptr;
  std::span<const std::int64_t> keys = {};
  std::span<const char> halo_owned = {};
};

// Named values of one boundary side (save / restore).
using SavedValues = std::vector<std::pair<std::string, double>>;

class Boundary {
 public:
  Boundary(std::shared_ptr<const Scene> scene, int axis, int side);
  virtual ~Boundary() = default;
  virtual BoundaryKind kind() const = 0;

  int axis() const { return axis_; }
  int side() const { return side_; }
  double plane() const { return plane_; }
  double outward() const { return side_ == 0 ? -1.0 : 1.0; }
  // Beyond this side's plane, on the outer side.
  bool beyond(const double* x) const { return side_ == 0 ? x[axis_] < plane_ : x[axis_] > plane_; }

  virtual void create_particles(BoundarySetup&) {}
  // The halo index range [begin, end) of the particles create_particles added there.
  void set_halo_range(std::size_t begin, std::size_t end) {
    halo_begin_ = begin;
    halo_end_ = end;
  }
  std::size_t halo_begin() const { return halo_begin_; }
  std::size_t halo_end() const { return halo_end_; }
  // Which of (23) (limit_force = 1) and (24) (limit_signal = 2) the states of its particles
  // (its halo particles and the state particles it owns) bound.
  virtual std::uint8_t step_criteria() const { return 0; }

  virtual void prepare(Evaluation&) {}
  virtual void apply(Evaluation&) {}
  // A decomposed system: the coordinates along `axis` of the points, other than its halo
  // particles themselves, whose neighbourhoods prepare reads for the halo particles this rank
  // owns (`halo_owned`; Morris walls: their mirror points), appended to out.
  virtual void reach(const Halo&, std::span<const char> /*halo_owned*/, int /*axis*/, std::vector<double>&) const {}

  virtual bool changes_particle_set() const { return false; }
  // A gas particle at x (D components) that this boundary acts on.
  virtual bool acts_on_gas(const double*) const { return false; }
  // One of its own particles at x that it acts on.
  virtual bool acts_on_own(const double*) const { return false; }
  // What replaces p in the next particle set (appended to out: nothing if removed).
  virtual void act_on_gas(ParticleRecord p, std::vector<ParticleRecord>& out, std::int64_t&) { out.push_back(p); }
  virtual void act_on_own(ParticleRecord p, std::vector<ParticleRecord>& out, std::int64_t&) { out.push_back(p); }

  // Restart: what this side keeps between steps, as named values written with each snapshot
  // (docs/output.md "The boundary group"). The kinds of today keep nothing that changes: their
  // particles are the system's, so they save the parameters their particles were made and act
  // with — a restart whose case changed them ([boundary.*] keys) would silently be another run.
  virtual void save(SavedValues&) const {}
  // Continues from `saved` (what save wrote). The default, for kinds whose saved values do not
  // change, requires them to be the ones this side has: std::invalid_argument naming the value,
  // the file's and the case's, otherwise. A kind with state that changes overrides it.
  virtual void restore(const SavedValues& saved);

 protected:
  std::shared_ptr<const Scene> scene_;
  int axis_, side_;
  double plane_;
  std::size_t halo_begin_ = 0, halo_end_ = 0;
};

// The object of a kind with behaviour (registry's needs_object), for one side.
std::unique_ptr<Boundary> make_boundary(BoundaryKind kind, std::shared_ptr<const Scene> scene, int axis, int side);

// Shared geometry of boundary lattices (lattice.cpp).
// The region whose box touches side `side` of axis `axis` (the gas next to a wall).
const Region& region_at_side(const Scene& scene, int axis, int side);
// The region containing x (the first; the first region if none).
const Region& region_at(const Scene& scene, const std::array<double, 3>& x);
// One lattice layer normal to axis a at coordinate `at`: tangentially the cell centres of the
// domain's extent with spacing ≈ tangential_spacing; `spacing` the layer's normal thickness
// (its particles' volume is spacing × the tangential cell); state ρ, E of `state`, velocity
// zero if at_rest; new ids.
void add_layer(std::vector<ParticleRecord>& out, const Scene& scene, const EquationOfState& eos, int a, double at,
               double spacing, double tangential_spacing, double density, const GasState& state, ParticleKind kind,
               bool at_rest, std::int64_t& next_id, int owner);
// The particles out[first …] of a layer on the plane x_a = `plane`, made with the state of one
// region of density `density`: each takes instead the density and energy of the region at its
// foot on the plane (region_at), its mass scaled with the density — a wall along a tube whose
// regions differ starts from each one's state (the same values where it is that region).
void take_regions_state(std::vector<ParticleRecord>& out, std::size_t first, const Scene& scene,
                        const EquationOfState& eos, int a, double plane, double density);
// Lattice of an inflow or buffer zone of density ρ: tangential spacing (m/ρ)^(1/D) fitted to
// the domain, normal spacing such that a particle has exactly the gas particles' mass m (the
// particle flux through the zone then matches the gas lattice's). Returns {normal, tangential}.
std::pair<double, double> zone_spacing(const Scene& scene, int a, double m, double rho);
// Layers of a zone: enough to fill the kernel support (⌈support/Δx⌉).
int zone_layers(const PhysicsParameters& params, double spacing);

}  // namespace sphark::boundary
