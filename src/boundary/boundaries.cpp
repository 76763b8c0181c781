// Boundary particles and between-step actions: see include/sphark/boundary/boundaries.hpp.
#include "sphark/boundary/boundaries.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "sphark/kernel.hpp"

namespace sphark {
namespace {

struct Particle {
  std::array<double, 3> x{}, u{};
  double rho = 0.0, e = 0.0, m = 0.0;
  std::int64_t id = 0;
  ParticleKind kind = ParticleKind::gas;
};

double energy_of(const GasState& s, double gamma) { return s.pressure / ((gamma - 1.0) * s.density); }  // (10)

const Region& region_at(const Scene& scene, const std::array<double, 3>& x) {
  for (const auto& r : scene.regions) {
    bool inside = true;
    for (int d = 0; d < scene.dimension; ++d) inside = inside && x[d] >= r.min[d] && x[d] <= r.max[d];
    if (inside) return r;
  }
  return scene.regions.front();
}

// The region whose box touches side `side` of axis `axis` (the gas next to a wall).
const Region& region_at_side(const Scene& scene, int axis, int side) {
  for (const auto& r : scene.regions)
    if (side == 0 ? r.min[axis] <= scene.domain_min[axis] : r.max[axis] >= scene.domain_max[axis]) return r;
  return scene.regions.front();
}

class BoundarySystem final : public System {
 public:
  BoundarySystem(const Scene& scene, InitialConditions& ic)
      : System(ic.parameters, ic.constants, StateLayout{scene.dimension, ic.constants.mass.size(), 0}),
        scene_(scene),
        dim_(scene.dimension) {
    const int D = dim_;
    dx_ = ic.spacing;
    layers_ = static_cast<int>(std::ceil(CubicSpline<1>::support * params_.h / dx_ - 1e-9));
    std::vector<Particle> ps = unpack(ic.state, ParticleKind::gas);
    next_id_ = static_cast<std::int64_t>(ps.size());

    // Defaults of (25), see scene.hpp.
    double speed2 = 0.0;
    for (const auto& r : scene.regions) {
      double u2 = 0.0;
      for (int d = 0; d < D; ++d) u2 += r.state.velocity[d] * r.state.velocity[d];
      speed2 = std::max(speed2, scene.gamma * r.state.pressure / r.state.density + u2);
    }
    wall_D_ = scene.monaghan.D > 0.0 ? scene.monaghan.D : speed2;
    wall_r0_ = scene.monaghan.r0 > 0.0 ? scene.monaghan.r0 : 0.5 * dx_;

    std::vector<Particle> walls;
    for (int a = 0; a < D; ++a)
      for (int side = 0; side < 2; ++side) {
        const BoundaryKind k = scene.boundary[a][side];
        const double plane = side == 0 ? scene.domain_min[a] : scene.domain_max[a];
        const double out = side == 0 ? -1.0 : 1.0;  // outward normal along a
        if (k == BoundaryKind::monaghan || k == BoundaryKind::morris) {
          const Region& adj = region_at_side(scene, a, side);
          const int nl = k == BoundaryKind::morris ? layers_ + 1 : 1;
          const auto kind = k == BoundaryKind::morris ? ParticleKind::morris : ParticleKind::monaghan;
          for (int l = 0; l < nl; ++l) {
            const std::size_t first = walls.size();
            // Monaghan particles are spaced r0/2 along the wall: a gas particle between two of
            // them is then within r0 of one (with spacing Δx and r0 = Δx/2 the midpoints are
            // force-free holes, and 2D gas leaks through). Their mass is ρ times their share of
            // the wall's lattice volume, so the wall's mass density is the adjacent gas's.
            const double along = kind == ParticleKind::monaghan ? 0.5 * wall_r0_ : dx_;
            add_layer(walls, a, plane + out * l * dx_, dx_, along, adj.state.density, adj.state, kind, true);
            // The layer on the wall line stands for the half cell beyond the gas lattice (whose
            // last particles are Δx/2 inside): half the mass, so the kernel sums see the wall's
            // matter where it is and the start is in equilibrium.
            if (l == 0 && kind == ParticleKind::morris)
              for (std::size_t w = first; w < walls.size(); ++w) walls[w].m *= 0.5;
          }
          if (k == BoundaryKind::monaghan) {
            MonaghanSide ms{a, side, plane, {}};
            for (const auto& w : walls)
              if (w.kind == ParticleKind::monaghan && w.x[a] == plane) ms.particles.push_back(w.x);
            const int b = tangential(a);
            std::sort(ms.particles.begin(), ms.particles.end(),
                      [b](const auto& p, const auto& q) { return b < 0 ? false : p[b] < q[b]; });
            monaghan_.push_back(std::move(ms));
          }
        } else if (k == BoundaryKind::inflow) {
          flow_ = true;
          // Normal spacing such that an inflow particle has the gas particles' mass exactly
          // on the tangential lattice: the particle flux then matches the outflow's.
          const auto [dxn, dxt] = zone_spacing(a, ic.constants.mass.front(), scene.inflow.density);
          inflow_dx_[side] = dxn;
          for (int l = 0; l < layers_; ++l)
            add_layer(ps, a, plane + out * (l + 0.5) * dxn, dxn, dxt, scene.inflow.density, scene.inflow,
                      ParticleKind::inflow, false);
        } else if (k == BoundaryKind::outflow) {
          flow_ = true;
          if (scene.outflow_buffer) {
            const Region& adj = region_at_side(scene, a, side);
            const auto [dxn, dxt] = zone_spacing(a, ic.constants.mass.front(), adj.state.density);
            for (int l = 0; l < layers_; ++l)
              add_layer(ps, a, plane + out * (l + 0.5) * dxn, dxn, dxt, adj.state.density, adj.state,
                        ParticleKind::buffer, false);
          }
        } else if (k == BoundaryKind::reentry) {
          flow_ = true;
        }
      }
    n_walls_ = walls.size();
    walls.insert(walls.end(), ps.begin(), ps.end());
    rebuild(walls);
    ic.state = pack(walls);
    ic.constants = particles_;
  }

  void set_threads(int threads) override {
    threads_ = threads;
    inner_->set_threads(threads);
  }
  int threads() const override { return threads_; }

  const std::vector<ParticleKind>* kinds() const override { return &kinds_; }
  bool has_particle_actions() const override { return flow_; }

  int evaluate(double t, const double* y, double* ydot) override {
    const int flag = inner_->evaluate(t, y, ydot);
    if (flag != 0) {
      failure_ = inner_->failure();
      return flag;
    }
    failure_.reset();
    limits_ = inner_->last_limits();
    ++evaluations_;
    const int D = dim_;
    const std::size_t n = layout_.n;
    double* dpos = ydot + layout_.position();
    double* dvel = ydot + layout_.velocity();
    double* drho = ydot + layout_.density();
    double* dene = ydot + layout_.energy();
    for (std::size_t i = 0; i < n; ++i) {
      switch (kinds_[i]) {
        case ParticleKind::gas: break;
        case ParticleKind::morris:  // fixed, u = 0; ρ and E by (7)–(8)
          for (int d = 0; d < D; ++d) dpos[i * D + d] = dvel[i * D + d] = 0.0;
          break;
        case ParticleKind::monaghan:  // fixed in every property
          for (int d = 0; d < D; ++d) dpos[i * D + d] = dvel[i * D + d] = 0.0;
          drho[i] = dene[i] = 0.0;
          break;
        case ParticleKind::inflow:  // moves with the prescribed state
        case ParticleKind::buffer:
          for (int d = 0; d < D; ++d) dvel[i * D + d] = 0.0;
          drho[i] = dene[i] = 0.0;
          break;
      }
    }
    if (!monaghan_.empty()) repulsion(y, dvel);
    return 0;
  }

  std::optional<std::vector<double>> update_particle_set(double, std::span<const double> y) override {
    if (!flow_) return std::nullopt;
    const int D = dim_;
    const double lo = scene_.domain_min[0], hi = scene_.domain_max[0], L = hi - lo;
    // Quick scan: does any particle need an action?
    bool act = false;
    for (std::size_t i = n_walls_; i < layout_.n && !act; ++i) {
      const double x = y[layout_.position() + i * D];
      act = needs_action(kinds_[i], x, lo, hi);
    }
    if (!act) return std::nullopt;

    std::vector<Particle> ps = unpack(y, ParticleKind::gas);
    std::vector<Particle> next(ps.begin(), ps.begin() + static_cast<std::ptrdiff_t>(n_walls_));
    for (std::size_t i = n_walls_; i < ps.size(); ++i) {
      Particle p = ps[i];
      const double x = p.x[0];
      const int side = x < lo ? 0 : x > hi ? 1 : -1;  // the side it is beyond, if any
      const BoundaryKind k = side < 0 ? BoundaryKind::free : scene_.boundary[0][side];
      if (p.kind == ParticleKind::inflow) {
        if (side < 0) {  // crossed into the domain: gas now, and a new one upstream in the zone
          Particle q = p;
          const int in_side = x - lo < hi - x ? 0 : 1;
          q.x[0] += (in_side == 0 ? -1.0 : 1.0) * layers_ * inflow_dx_[in_side];
          q.id = next_id_++;
          p.kind = ParticleKind::gas;
          next.push_back(p);
          next.push_back(q);
          continue;
        }
        next.push_back(p);
      } else if (p.kind == ParticleKind::buffer) {
        const double far = side == 0 ? lo - layers_ * dx_ : hi + layers_ * dx_;
        if (side >= 0 && (side == 0 ? x < far : x > far)) continue;  // left the zone: removed
        next.push_back(p);
      } else {  // gas
        if (k == BoundaryKind::outflow) {
          if (scene_.outflow_buffer) {
            p.kind = ParticleKind::buffer;
            next.push_back(p);
          }
          continue;  // plain outflow: the particle stops taking part
        }
        if (k == BoundaryKind::inflow) continue;  // back-flow through an inlet: removed
        if (k == BoundaryKind::reentry) {
          // SPEC §2.4: a new particle at the opposite side with the initial parameters.
          p.x[0] += side == 1 ? -L : L;
          const Region& r = region_at(scene_, p.x);
          p.rho = r.state.density;
          p.e = energy_of(r.state, scene_.gamma);
          for (int d = 0; d < D; ++d) p.u[d] = r.state.velocity[d];
          p.id = next_id_++;
        }
        next.push_back(p);
      }
    }
    rebuild(next);
    return pack(next);
  }

 private:
  struct MonaghanSide {
    int axis, side;
    double plane;
    std::vector<std::array<double, 3>> particles;  // sorted by the first tangential axis
  };

  bool needs_action(ParticleKind k, double x, double lo, double hi) const {
    const bool outside = x < lo || x > hi;
    if (k == ParticleKind::inflow) return !outside;
    if (k == ParticleKind::buffer) return x < lo - layers_ * dx_ || x > hi + layers_ * dx_;
    if (k != ParticleKind::gas || !outside) return false;
    const BoundaryKind b = scene_.boundary[0][x < lo ? 0 : 1];
    return b == BoundaryKind::outflow || b == BoundaryKind::inflow || b == BoundaryKind::reentry;
  }

  int tangential(int a) const { return dim_ == 1 ? -1 : (a == 0 ? 1 : 0); }

  // Lattice of an inflow or buffer zone of density ρ: tangential spacing (m/ρ)^(1/D) fitted to
  // the domain, normal spacing such that a particle has exactly the gas particles' mass m (the
  // particle flux through the zone then matches the gas lattice's).
  std::pair<double, double> zone_spacing(int a, double m, double rho) const {
    const double t = std::pow(m / rho, 1.0 / dim_);
    double cell = 1.0;
    for (int b = 0; b < dim_; ++b) {
      if (b == a) continue;
      const double len = scene_.domain_max[b] - scene_.domain_min[b];
      cell *= len / static_cast<double>(std::max(1L, std::lround(len / t)));
    }
    return {m / (rho * cell), t};
  }

  // One lattice layer normal to axis a at coordinate `at`, tangentially the gas lattice.
  void add_layer(std::vector<Particle>& out, int a, double at, double spacing, double tangential_spacing, double density,
                 const GasState& state, ParticleKind kind, bool at_rest) {
    const int D = dim_;
    std::array<long, 3> count{1, 1, 1};
    std::array<double, 3> step{0, 0, 0};
    for (int b = 0; b < D; ++b) {
      if (b == a) continue;
      const double len = scene_.domain_max[b] - scene_.domain_min[b];
      count[b] = std::max(1L, std::lround(len / tangential_spacing));
      step[b] = len / static_cast<double>(count[b]);
    }
    double volume = spacing;
    for (int b = 0; b < D; ++b)
      if (b != a) volume *= step[b];
    for (long k = 0; k < count[2]; ++k)
      for (long j = 0; j < count[1]; ++j)
        for (long i = 0; i < count[0]; ++i) {
          const long ijk[3] = {i, j, k};
          Particle p;
          for (int b = 0; b < D; ++b)
            p.x[b] = b == a ? at : scene_.domain_min[b] + (static_cast<double>(ijk[b]) + 0.5) * step[b];
          for (int b = 0; b < D; ++b) p.u[b] = at_rest ? 0.0 : state.velocity[b];
          p.rho = density;
          p.e = energy_of(state, scene_.gamma);
          p.m = density * volume;
          p.id = next_id_++;
          p.kind = kind;
          out.push_back(p);
        }
  }

  // (25) on gas particles within r0 of a Monaghan wall particle.
  void repulsion(const double* y, double* dvel) {
    const int D = dim_;
    const double r0 = wall_r0_, r02 = r0 * r0, h = params_.h;
    double min_force = limits_.force;
    for (std::size_t i = n_walls_; i < layout_.n; ++i) {
      if (kinds_[i] != ParticleKind::gas) continue;
      const double* xi = y + layout_.position() + i * D;
      bool touched = false;
      for (const auto& w : monaghan_) {
        if (std::abs(xi[w.axis] - w.plane) >= r0) continue;
        const int b = tangential(w.axis);
        auto first = w.particles.begin(), last = w.particles.end();
        const double Lb = b >= 0 ? scene_.domain_max[b] - scene_.domain_min[b] : 0.0;
        const bool per_b = b >= 0 && params_.periodic[b];
        for (double shift : {0.0, Lb, -Lb}) {
          if (shift != 0.0 && !per_b) continue;
          if (b >= 0) {
            const double yb = xi[b] + shift;
            first = std::lower_bound(w.particles.begin(), w.particles.end(), yb - r0,
                                     [b](const auto& p, double v) { return p[b] < v; });
            last = std::upper_bound(first, w.particles.end(), yb + r0,
                                    [b](double v, const auto& p) { return v < p[b]; });
          }
          for (auto it = first; it != last; ++it) {
            double rv[3] = {0, 0, 0}, r2 = 0.0;
            for (int d = 0; d < D; ++d) {
              rv[d] = xi[d] - (*it)[d] + (d == b ? shift : 0.0);
              r2 += rv[d] * rv[d];
            }
            if (r2 >= r02 || r2 == 0.0) continue;
            const double s2 = r02 / r2, s6 = s2 * s2 * s2;
            const double f = wall_D_ * (s6 * s6 - s6) / r2;  // (25)
            for (int d = 0; d < D; ++d) dvel[i * D + d] += f * rv[d];
            touched = true;
          }
          if (b < 0) break;
        }
      }
      if (touched) {
        double a2 = 0.0;
        for (int d = 0; d < D; ++d) a2 += dvel[i * D + d] * dvel[i * D + d];
        if (a2 > 0.0) min_force = std::min(min_force, std::sqrt(h / std::sqrt(a2)));  // (23)
      }
    }
    limits_.force = min_force;
  }

  std::vector<Particle> unpack(std::span<const double> y, ParticleKind default_kind) const {
    const int D = dim_;
    const std::size_t n = particles_.mass.size();
    const StateLayout l{D, n, 0};
    std::vector<Particle> ps(n);
    for (std::size_t i = 0; i < n; ++i) {
      for (int d = 0; d < D; ++d) {
        ps[i].x[d] = y[l.position() + i * D + d];
        ps[i].u[d] = y[l.velocity() + i * D + d];
      }
      ps[i].rho = y[l.density() + i];
      ps[i].e = y[l.energy() + i];
      ps[i].m = particles_.mass[i];
      ps[i].id = particles_.id[i];
      ps[i].kind = kinds_.empty() ? default_kind : kinds_[i];
    }
    return ps;
  }

  std::vector<double> pack(const std::vector<Particle>& ps) const {
    const int D = dim_;
    const StateLayout l{D, ps.size(), 0};
    std::vector<double> y(l.size());
    for (std::size_t i = 0; i < ps.size(); ++i) {
      for (int d = 0; d < D; ++d) {
        y[l.position() + i * D + d] = ps[i].x[d];
        y[l.velocity() + i * D + d] = ps[i].u[d];
      }
      y[l.density() + i] = ps[i].rho;
      y[l.energy() + i] = ps[i].e;
    }
    return y;
  }

  // A new particle set: constants, kinds, layout and the inner SPH system over all of them.
  void rebuild(const std::vector<Particle>& ps) {
    particles_.mass.resize(ps.size());
    particles_.id.resize(ps.size());
    kinds_.resize(ps.size());
    for (std::size_t i = 0; i < ps.size(); ++i) {
      particles_.mass[i] = ps[i].m;
      particles_.id[i] = ps[i].id;
      kinds_[i] = ps[i].kind;
    }
    layout_.n = ps.size();
    inner_ = make_system(params_, particles_);
    inner_->set_threads(threads_);
  }

  Scene scene_;
  int dim_;
  double dx_ = 0.0;
  int layers_ = 1;
  std::array<double, 2> inflow_dx_{0.0, 0.0};
  double wall_D_ = 0.0, wall_r0_ = 0.0;
  std::vector<MonaghanSide> monaghan_;
  std::size_t n_walls_ = 0;  // wall particles come first and never change
  bool flow_ = false;
  std::vector<ParticleKind> kinds_;
  std::unique_ptr<System> inner_;
  int threads_ = 0;
  std::int64_t next_id_ = 0;
};

bool needs_boundary_system(const Scene& s) {
  for (auto k : {BoundaryKind::monaghan, BoundaryKind::morris, BoundaryKind::inflow, BoundaryKind::outflow,
                 BoundaryKind::reentry})
    if (s.has(k)) return true;
  return false;
}

}  // namespace

std::unique_ptr<System> make_scene_system(const Scene& scene, InitialConditions& ic) {
  if (!needs_boundary_system(scene)) return make_system(ic.parameters, ic.constants);
  return std::make_unique<BoundarySystem>(scene, ic);
}

}  // namespace sphark
