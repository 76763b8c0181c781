// Flow through the boundary, SPEC §2.3–2.4: inflow, outflow (plain or buffered) and re-entry
// (inflow equal to outflow). These kinds act between steps: particles are created, removed or
// reset, and the integrator restarts from the new state.
//   inflow   a zone of ⌈support/Δx⌉ layers upstream of the plane holds particles in the
//            [boundary.inflow] state, moving with its velocity (dr/dt = u, the rest fixed);
//            one that crosses into the domain becomes gas and a new one is created upstream in
//            the zone (one zone length behind); gas flowing back out through an inlet is removed.
//   outflow  plain (the paper's): a gas particle that crosses the plane stops taking part.
//            Buffered ([boundary.outflow] buffer = true): it becomes a buffer particle that
//            moves on with the state it left with (a neighbour of the gas at the outlet, which
//            then feels no free surface) and is removed when it leaves the zone.
//   reentry  a gas particle that leaves through one side comes back at the opposite side with
//            the initial state of the region there (a new particle, new id); the neighbour
//            search wraps across the axis with (26) (the registry's `wraps`).
// New particles get new ids; ids are never reused.
#include <cmath>
#include <string>

#include "boundary.hpp"

namespace sphark::boundary {
namespace {

// The law of inflow and buffer particles inside an Rhs evaluation: they move with their own
// velocity; velocity, density and energy stay fixed.
void freeze(Evaluation& ev) {
  const int D = ev.y.dimension();
  for (std::size_t i : ev.owned) {
    for (int d = 0; d < D; ++d) ev.dydt.u(i, d) = 0.0;
    ev.dydt.rho(i) = ev.dydt.e(i) = 0.0;
  }
}

// A prescribed gas state as saved values: PREFIXdensity, PREFIXpressure, PREFIXvelocity_x ….
void save_state(SavedValues& out, const GasState& g, int D, const std::string& prefix = "") {
  out.emplace_back(prefix + "density", g.density);
  out.emplace_back(prefix + "pressure", g.pressure);
  static const char* const names[3] = {"velocity_x", "velocity_y", "velocity_z"};
  for (int d = 0; d < D; ++d) out.emplace_back(prefix + names[d], g.velocity[d]);
}

bool inside(const Scene& s, int a, const double* x) { return !(x[a] < s.domain_min[a]) && !(x[a] > s.domain_max[a]); }

class Inflow final : public Boundary {
 public:
  using Boundary::Boundary;
  BoundaryKind kind() const override { return BoundaryKind::inflow; }

  void create_particles(BoundarySetup& s) override {
    // Normal spacing such that an inflow particle has the gas particles' mass exactly on the
    // tangential lattice: the particle flux then matches the outflow's.
    const auto [dxn, dxt] = zone_spacing(*scene_, axis_, s.gas_mass, scene_->inflow.density);
    dxn_ = dxn;
    layers_ = zone_layers(s.params, s.spacing);
    for (int l = 0; l < layers_; ++l)
      add_layer(s.state, *scene_, s.params.eos, axis_, plane_ + outward() * (l + 0.5) * dxn, dxn, dxt,
                scene_->inflow.density, scene_->inflow, ParticleKind::inflow, false, s.next_id, s.self);
  }
  void apply(Evaluation& ev) override { freeze(ev); }
  // The zone lattice new inflow particles continue and the [boundary.inflow] state its
  // particles carry (the phase of the inflow is in their positions, saved by the system).
  void save(SavedValues& out) const override {
    out.emplace_back("zone_spacing", dxn_);
    out.emplace_back("zone_layers", layers_);
    save_state(out, scene_->inflow, scene_->dimension, "inflow_");
  }

  bool changes_particle_set() const override { return true; }
  bool acts_on_gas(const double* x) const override { return beyond(x); }  // back-flow through the inlet
  bool acts_on_own(const double* x) const override { return inside(*scene_, axis_, x); }
  void act_on_gas(ParticleRecord, std::vector<ParticleRecord>&, std::int64_t&) override {}  // removed
  void act_on_own(ParticleRecord p, std::vector<ParticleRecord>& out, std::int64_t& next_id) override {
    if (!acts_on_own(p.x.data())) {
      out.push_back(p);
      return;
    }
    // Crossed into the domain: gas now, and a new one upstream in the zone.
    ParticleRecord q = p;
    q.x[axis_] += outward() * layers_ * dxn_;
    q.id = next_id++;
    p.kind = ParticleKind::gas;
    p.owner = -1;
    out.push_back(p);
    out.push_back(q);
  }

 private:
  double dxn_ = 0.0;
  int layers_ = 1;
};

class Outflow final : public Boundary {
 public:
  using Boundary::Boundary;
  BoundaryKind kind() const override { return BoundaryKind::outflow; }

  void create_particles(BoundarySetup& s) override {
    buffer_ = scene_->outflow_buffer;
    layers_ = zone_layers(s.params, s.spacing);
    far_ = plane_ + outward() * layers_ * s.spacing;
    self_ = s.self;
    if (!buffer_) return;
    const Region& adj = region_at_side(*scene_, axis_, side_);
    const auto [dxn, dxt] = zone_spacing(*scene_, axis_, s.gas_mass, adj.state.density);
    for (int l = 0; l < layers_; ++l)
      add_layer(s.state, *scene_, s.params.eos, axis_, plane_ + outward() * (l + 0.5) * dxn, dxn, dxt,
                adj.state.density, adj.state, ParticleKind::buffer, false, s.next_id, s.self);
  }
  void apply(Evaluation& ev) override { freeze(ev); }
  // [boundary.outflow] buffer and the outer edge of the zone (its particles are the system's).
  void save(SavedValues& out) const override {
    out.emplace_back("buffer", buffer_ ? 1.0 : 0.0);
    out.emplace_back("zone_edge", far_);
  }

  bool changes_particle_set() const override { return true; }
  bool acts_on_gas(const double* x) const override { return beyond(x); }
  // A buffer particle that has left the zone.
  bool acts_on_own(const double* x) const override { return side_ == 0 ? x[axis_] < far_ : x[axis_] > far_; }
  void act_on_gas(ParticleRecord p, std::vector<ParticleRecord>& out, std::int64_t&) override {
    if (!buffer_) return;  // plain outflow: the particle stops taking part
    p.kind = ParticleKind::buffer;
    p.owner = self_;
    out.push_back(p);
  }
  void act_on_own(ParticleRecord p, std::vector<ParticleRecord>& out, std::int64_t&) override {
    if (!acts_on_own(p.x.data())) out.push_back(p);  // else left the zone: removed
  }

 private:
  bool buffer_ = false;
  int layers_ = 1, self_ = -1;
  double far_ = 0.0;  // the outer edge of the buffer zone
};

class Reentry final : public Boundary {
 public:
  using Boundary::Boundary;
  BoundaryKind kind() const override { return BoundaryKind::reentry; }
  void create_particles(BoundarySetup& s) override { eos_ = s.params.eos; }

  // The state a re-entering particle gets: the initial one of each region.
  void save(SavedValues& out) const override {
    for (std::size_t r = 0; r < scene_->regions.size(); ++r)
      save_state(out, scene_->regions[r].state, scene_->dimension, "region" + std::to_string(r) + "_");
  }
  bool changes_particle_set() const override { return true; }
  bool acts_on_gas(const double* x) const override { return beyond(x); }
  // SPEC §2.4: a new particle at the opposite side with the initial parameters.
  void act_on_gas(ParticleRecord p, std::vector<ParticleRecord>& out, std::int64_t& next_id) override {
    const Scene& s = *scene_;
    const double L = s.domain_max[axis_] - s.domain_min[axis_];
    p.x[axis_] += side_ == 1 ? -L : L;
    const Region& r = region_at(s, p.x);
    p.rho = r.state.density;
    p.e = eos_.energy(r.state.density, r.state.pressure);  // (10)
    for (int d = 0; d < s.dimension; ++d) p.u[d] = r.state.velocity[d];
    p.id = next_id++;
    out.push_back(p);
  }

 private:
  EquationOfState eos_;
};

}  // namespace

std::unique_ptr<Boundary> make_inflow(std::shared_ptr<const Scene> scene, int axis, int side) {
  return std::make_unique<Inflow>(std::move(scene), axis, side);
}
std::unique_ptr<Boundary> make_outflow(std::shared_ptr<const Scene> scene, int axis, int side) {
  return std::make_unique<Outflow>(std::move(scene), axis, side);
}
std::unique_ptr<Boundary> make_reentry(std::shared_ptr<const Scene> scene, int axis, int side) {
  return std::make_unique<Reentry>(std::move(scene), axis, side);
}

}  // namespace sphark::boundary
