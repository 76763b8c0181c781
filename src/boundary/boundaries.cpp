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
          // Mirrored Morris layers are Δx/2 apart normal to the wall (measured: with Δx a
          // compressed 2D gas creeps between them), literal ones Δx; enough to fill 2h.
          const bool mirror = k == BoundaryKind::morris && scene.morris_mirror;
          const double ws = mirror ? 0.5 * dx_ : dx_;
          const int nl =
              k == BoundaryKind::morris ? static_cast<int>(std::ceil(CubicSpline<1>::support * params_.h / ws - 1e-9)) + 1 : 1;
          const auto kind = k == BoundaryKind::morris ? ParticleKind::morris : ParticleKind::monaghan;
          for (int l = 0; l < nl; ++l) {
            const std::size_t first = walls.size();
            // Monaghan particles are spaced r0/2 along the wall: a gas particle between two of
            // them is then within r0 of one (with spacing Δx and r0 = Δx/2 the midpoints are
            // force-free holes, and 2D gas leaks through). Their mass is ρ times their share of
            // the wall's lattice volume, so the wall's mass density is the adjacent gas's.
            const double along = kind == ParticleKind::monaghan ? 0.5 * wall_r0_ : dx_;
            add_layer(walls, a, plane + out * l * ws, ws, along, adj.state.density, adj.state, kind, true);
            // The layer on the wall line stands for part of its cell only. Literal walls: half
            // (the half cell beyond the gas lattice, whose last particles are Δx/2 inside): the
            // start is in equilibrium. Mirrored walls: 3/4 of its cell's volume, a measured
            // choice — with 1/2 a 2D gas particle sitting on a wall-line particle (where
            // ∇W → 0) creeps up to 3e-4 past the wall line after t ≈ 3; with the full cell
            // none does but ρ** is +0.9% instead of +0.5%; 3/4 costs a ρ dip of ~6% next to
            // the wall at the start.
            if (l == 0 && kind == ParticleKind::morris)
              for (std::size_t w = first; w < walls.size(); ++w) walls[w].m *= mirror ? 0.75 : 0.5;
            if (mirror)
              for (std::size_t w = first; w < walls.size(); ++w)
                morris_.push_back(MorrisWall{w, a, plane, out, l * ws, walls[w].m / walls[w].rho});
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
  // The particle set of a boundary system changes only through its own actions.
  void set_particles(ParticleConstants) override {
    throw std::logic_error("set_particles: a boundary system's particles change only by update_particle_set");
  }
  // The pair system's time (this decorator's own per-particle work is outside it); the pair
  // system lives as long as this one (set_particles on particle-set changes).
  Profile profile() const override { return inner_->profile(); }
  void reset_profile() override { inner_->reset_profile(); }

  const std::vector<ParticleKind>* kinds() const override { return &kinds_; }
  bool has_particle_actions() const override { return flow_; }

  int evaluate(double t, const double* y, double* ydot) override {
    if (!morris_.empty()) {
      // Morris particles as the pair sums see them (the state keeps u = 0, and their ρ and E
      // evolve by (7)-(8)): mirrored velocity and mass from the gas at the mirror point.
      scratch_.assign(y, y + layout_.size());
      masses_ = particles_.mass;
      mirror_morris(scratch_.data());
      inner_->set_masses(masses_);  // the wall masses of this state
      y = scratch_.data();
    }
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
  // A Morris particle: its index in the state, its wall (axis, plane, outward normal along
  // the axis), its depth beyond the wall line and the lattice volume it stands for.
  struct MorrisWall {
    std::size_t index;
    int axis;
    double plane, out, depth, volume;
  };

  // Deviation from SPEC §2.2, after Morris et al. (1997), who give the wall particles an
  // extrapolated velocity used only in the sums. For each Morris particle at depth d beyond
  // the wall line, the gas at its mirror point (d inside; Shepard interpolant of the gas
  // within 2h) gives (a) the velocity the sums see: the mirror point's, with the normal
  // component reversed (odd extension of u_n, zero on the wall line; tangential kept, free
  // slip); (b) its mass m = ρ_mirror V, V its lattice volume. With the initial masses the wall
  // lattice keeps the initial gas's mass density, so once the gas is compressed 4.5-fold the
  // pressure sum from the wall side is ~4× too weak and the gas leaks through; with the
  // mirrored mass the wall side of the sum has the gas's own mass density. The particles
  // still never move, the state keeps u = 0, and their ρ and E evolve by (7)-(8) (with the
  // mirrored velocities inside the sums) and give p, c and ρ̄ of the pairs. A particle whose
  // mirror point has no gas within 2h keeps u = 0 and its last mass.
  void mirror_morris(double* y) {
    const int D = dim_;
    const double h = params_.h, support = CubicSpline<1>::support * h;
    const double* pos = y + layout_.position();
    double* vel = y + layout_.velocity();
    const double* rho = y + layout_.density();
    double max_depth = 0.0;
    for (const auto& w : morris_) max_depth = std::max(max_depth, w.depth);
    for (int a = 0; a < D; ++a)
      for (int side = 0; side < 2; ++side) {
        if (scene_.boundary[a][side] != BoundaryKind::morris) continue;
        const double plane = side == 0 ? scene_.domain_min[a] : scene_.domain_max[a];
        // The gas that can be within 2h of a mirror point of this wall, sorted along the
        // first tangential axis b: each mirror point scans only the window |Δx_b| < 2h.
        const int b = D > 1 ? (a == 0 ? 1 : 0) : -1;
        near_.clear();
        for (std::size_t i = n_walls_; i < layout_.n; ++i)
          if (kinds_[i] == ParticleKind::gas && std::abs(pos[i * D + a] - plane) < max_depth + support)
            near_.push_back(i);
        if (b >= 0)
          std::sort(near_.begin(), near_.end(), [&](std::size_t i, std::size_t j) { return pos[i * D + b] < pos[j * D + b]; });
        const double Lb = b >= 0 && params_.periodic[b] ? scene_.domain_max[b] - scene_.domain_min[b] : 0.0;
        for (const auto& w : morris_) {
          if (w.axis != a || w.plane != plane) continue;
          double xm[3] = {0, 0, 0};  // the mirror point
          for (int d = 0; d < D; ++d) xm[d] = pos[w.index * D + d];
          xm[a] = plane - w.out * w.depth;
          double num_u[3] = {0, 0, 0}, num_rho = 0.0, den = 0.0;
          // Gas particles near_[k0, k1) seen with their coordinate b shifted by `shift`.
          auto add = [&](std::size_t k0, std::size_t k1, double shift) {
            for (std::size_t k = k0; k < k1; ++k) {
              const std::size_t i = near_[k];
              double r2 = 0.0;
              for (int d = 0; d < D; ++d) {
                double dd = pos[i * D + d] + (d == b ? shift : 0.0) - xm[d];
                if (d != a && d != b && params_.periodic[d]) {
                  const double L = scene_.domain_max[d] - scene_.domain_min[d];
                  dd -= L * std::round(dd / L);
                }
                r2 += dd * dd;
              }
              if (r2 >= support * support) continue;
              // The shape of (6) without its norm: the Shepard interpolant divides it out.
              const double f = CubicSpline<1>::shape(std::sqrt(r2) / h);
              const double wgt = particles_.mass[i] / rho[i] * f;
              den += wgt;
              num_rho += wgt * rho[i];
              for (int d = 0; d < D; ++d) num_u[d] += wgt * vel[i * D + d];
            }
          };
          if (b < 0) {
            add(0, near_.size(), 0.0);
          } else {
            auto window = [&](double shift) {  // gas with x_b + shift within 2h of the point
              auto key = [&](double v) {
                return std::size_t(std::lower_bound(near_.begin(), near_.end(), v,
                                                    [&](std::size_t i, double x) { return pos[i * D + b] < x; }) -
                                   near_.begin());
              };
              add(key(xm[b] - shift - support), key(xm[b] - shift + support), shift);
            };
            window(0.0);
            if (Lb > 0.0) {  // across the periodic seam of axis b
              window(Lb);
              window(-Lb);
            }
          }
          if (den <= 0.0) continue;
          masses_[w.index] = num_rho / den * w.volume;
          for (int d = 0; d < D; ++d) {
            const double u = num_u[d] / den;
            vel[w.index * D + d] = d == a ? (w.depth > 0.0 ? -u : 0.0) : u;
          }
        }
      }
  }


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
    if (inner_) {  // the same pair system with the new set: its scratch is reused
      inner_->set_particles(particles_);
      return;
    }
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
  std::vector<MorrisWall> morris_;
  std::vector<double> scratch_;     // the state as the sums see it (Morris particles mirrored)
  std::vector<std::size_t> near_;
  std::vector<double> masses_;      // the masses as the sums see them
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
