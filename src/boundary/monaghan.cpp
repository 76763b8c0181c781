// Solid wall of Monaghan virtual particles, SPEC §2.1: one layer on the wall line, fixed in
// every field (read-only neighbours in the sums), and the repulsive force (25) on gas
// particles closer than r0 to one of them:
//   F = D [(r0/r)^12 − (r0/r)^6] r_vec / r²   for r < r0 (per unit mass, from the wall
//   particle to the gas particle), 0 beyond; included in the force criterion (23).
// Defaults (scene.hpp MonaghanWall): D = the largest c² + |u|² of the initial regions, r0 = half
// the lattice spacing (the distance of the first gas layer from the wall line).
// Along the wall the particles are spaced r0/2: a gas particle between two of them is then
// within r0 of one (with spacing Δx and r0 = Δx/2 the midpoints are force-free holes, and 2D
// gas leaks through). Their mass is ρ times their share of the wall's lattice volume, so the
// wall's mass density is the adjacent gas's.
#include <algorithm>
#include <cmath>

#include "boundary.hpp"

namespace sphark::boundary {
namespace {

class MonaghanWall final : public Boundary {
 public:
  using Boundary::Boundary;
  BoundaryKind kind() const override { return BoundaryKind::monaghan; }

  void create_particles(BoundarySetup& s) override {
    const Scene& scene = *scene_;
    const int D = scene.dimension;
    // Defaults of (25), see scene.hpp.
    double speed2 = 0.0;
    for (const auto& r : scene.regions) {
      double u2 = 0.0;
      for (int d = 0; d < D; ++d) u2 += r.state.velocity[d] * r.state.velocity[d];
      speed2 = std::max(speed2, s.params.eos.sound_speed_squared(r.state.density, r.state.pressure) + u2);
    }
    depth_ = scene.monaghan.D > 0.0 ? scene.monaghan.D : speed2;
    r0_ = scene.monaghan.r0 > 0.0 ? scene.monaghan.r0 : 0.5 * s.spacing;
    h_ = s.params.h;
    const Region& adj = region_at_side(scene, axis_, side_);
    const std::size_t first = s.halo.size();
    add_layer(s.halo, scene, s.params.eos, axis_, plane_, s.spacing, 0.5 * r0_, adj.state.density, adj.state,
              ParticleKind::monaghan, true, s.next_id, -1);
    // Sorted along the first tangential axis: a gas particle looks only at the window within r0.
    for (std::size_t k = first; k < s.halo.size(); ++k) points_.push_back(s.halo[k].x);
    const int b = tangential();
    std::sort(points_.begin(), points_.end(), [b](const auto& p, const auto& q) { return b < 0 ? false : p[b] < q[b]; });
    wraps_ = s.params.wraps;
  }

  // (25) on the gas particles within r0 of a particle of this wall.
  void apply(Evaluation& ev) override {
    const Scene& scene = *scene_;
    const int D = scene.dimension, a = axis_, b = tangential();
    const double r0 = r0_, r02 = r0 * r0;
    const double Lb = b >= 0 ? scene.domain_max[b] - scene.domain_min[b] : 0.0;
    const bool per_b = b >= 0 && wraps_[b];
    for (std::size_t i = 0; i < ev.y.count(); ++i) {
      if (!ev.kinds.empty() && ev.kinds[i] != ParticleKind::gas) continue;
      const double* xi = ev.y.position(i);
      if (std::abs(xi[a] - plane_) >= r0) continue;
      double* dv = ev.dydt.velocity(i);
      bool touched = false;
      auto first = points_.begin(), last = points_.end();
      for (double shift : {0.0, Lb, -Lb}) {
        if (shift != 0.0 && !per_b) continue;
        if (b >= 0) {
          const double yb = xi[b] + shift;
          first = std::lower_bound(points_.begin(), points_.end(), yb - r0, [b](const auto& p, double v) { return p[b] < v; });
          last = std::upper_bound(first, points_.end(), yb + r0, [b](double v, const auto& p) { return v < p[b]; });
        }
        for (auto it = first; it != last; ++it) {
          double rv[3] = {0, 0, 0}, r2 = 0.0;
          for (int d = 0; d < D; ++d) {
            rv[d] = xi[d] - (*it)[d] + (d == b ? shift : 0.0);
            if (d != a && d != b && wraps_[d]) {  // 3D: the other tangential axis, minimum image
              const double L = scene.domain_max[d] - scene.domain_min[d];
              rv[d] -= L * std::round(rv[d] / L);
            }
            r2 += rv[d] * rv[d];
          }
          if (r2 >= r02 || r2 == 0.0) continue;
          const double s2 = r02 / r2, s6 = s2 * s2 * s2;
          const double f = depth_ * (s6 * s6 - s6) / r2;  // (25)
          for (int d = 0; d < D; ++d) dv[d] += f * rv[d];
          touched = true;
        }
        if (b < 0) break;
      }
      if (touched) ev.touched.push_back(i);
    }
  }

  // The repulsion (25) and the wall lattice: [boundary.monaghan] D and r0 as resolved.
  void save(SavedValues& out) const override {
    out.emplace_back("D", depth_);
    out.emplace_back("r0", r0_);
  }

 private:
  int tangential() const { return scene_->dimension == 1 ? -1 : (axis_ == 0 ? 1 : 0); }

  double depth_ = 0.0, r0_ = 0.0, h_ = 0.0;
  std::array<bool, 3> wraps_{};
  std::vector<std::array<double, 3>> points_;  // its particles, sorted along the tangential axis
};

}  // namespace

std::unique_ptr<Boundary> make_monaghan_wall(std::shared_ptr<const Scene> scene, int axis, int side) {
  return std::make_unique<MonaghanWall>(std::move(scene), axis, side);
}

}  // namespace sphark::boundary
