// Solid wall of Morris particles, SPEC §2.2: layers of particles beyond the wall line, the first
// on it, at rest and fixed in place (read-only positions), whose density and energy evolve by
// (7)–(8) like the gas's (the state's wall block) and take part in the sums.
//
// Deviation from SPEC §2.2 by default ([boundary.morris] mirror = true), after Morris et al.
// (1997), who give the wall particles an extrapolated velocity used only in the sums. For each
// wall particle at depth d beyond the wall line, the gas at its mirror point (d inside; Shepard
// interpolant of the gas within the kernel support) gives (a) the velocity the sums see: the
// mirror point's, with the normal component reversed (odd extension of u_n, zero on the wall
// line; tangential kept, free slip); (b) its mass m = ρ_mirror V, V its lattice volume. With the
// initial masses the wall lattice keeps the initial gas's mass density, so once the gas is
// compressed 4.5-fold the pressure sum from the wall side is ~4× too weak and the gas leaks
// through; with the mirrored mass the wall side of the sum has the gas's own mass density. A
// wall particle whose mirror point has no gas within the support has u = 0 and its set-up mass.
// Geometry: layers Δx/2 apart when mirrored (measured: with Δx a compressed 2D gas creeps
// between them), Δx when literal; enough layers to fill the support (⌈support/spacing⌉ + 1).
#include <algorithm>
#include <cmath>

#include "boundary.hpp"

namespace sphark::boundary {
namespace {

class MorrisWall final : public Boundary {
 public:
  using Boundary::Boundary;
  BoundaryKind kind() const override { return BoundaryKind::morris; }
  // Their ρ and E evolve: their signal speed bounds the step (24); they do not move (no (23)).
  std::uint8_t step_criteria() const override { return 2; }

  void create_particles(BoundarySetup& s) override {
    const Scene& scene = *scene_;
    const Region& adj = region_at_side(scene, axis_, side_);
    mirror_ = scene.morris_mirror;
    support_ = s.params.support_radius();
    h_ = s.params.h;
    wraps_ = s.params.wraps;
    shape_ = with_kernel_shape(s.params);
    const double out = outward();
    const double ws = mirror_ ? 0.5 * s.spacing : s.spacing;
    const int nl = static_cast<int>(std::ceil(support_ / ws - 1e-9)) + 1;
    for (int l = 0; l < nl; ++l) {
      const std::size_t first = s.halo.size();
      add_layer(s.halo, scene, s.params.eos, axis_, plane_ + out * l * ws, ws, s.spacing, adj.state.density, adj.state,
                ParticleKind::morris, true, s.next_id, -1);
      // A wall along regions of different states (a tube's side): each particle the state of
      // the gas it borders at the start (with one state, the wall under the low-pressure side of
      // wall_morris_2d with y walls pushed that gas off at ten times its pressure: E < 0 at step 21).
      take_regions_state(s.halo, first, scene, s.params.eos, axis_, plane_, adj.state.density);
      // The layer on the wall line stands for part of its cell only. Literal walls: half (the
      // half cell beyond the gas lattice, whose last particles are Δx/2 inside): the start is in
      // equilibrium. Mirrored walls: 3/4 of its cell's volume, a measured choice — with 1/2 a 2D
      // gas particle sitting on a wall-line particle (where ∇W → 0) creeps up to 3e-4 past the
      // wall line after t ≈ 3; with the full cell none does but ρ** is +0.9% instead of +0.5%;
      // 3/4 costs a ρ dip of ~6% next to the wall at the start.
      if (l == 0)
        for (std::size_t w = first; w < s.halo.size(); ++w) s.halo[w].m *= mirror_ ? 0.75 : 0.5;
      for (std::size_t w = first; w < s.halo.size(); ++w)
        walls_.push_back(WallParticle{w, l * ws, s.halo[w].m / s.halo[w].rho, s.halo[w].m});
    }
  }

  // [boundary.morris] mirror and the number of wall particles (their ρ and E are the state's
  // wall block, saved by the system).
  void save(SavedValues& out) const override {
    out.emplace_back("mirror", mirror_ ? 1.0 : 0.0);
    out.emplace_back("particles", static_cast<double>(walls_.size()));
  }

  // The velocities and masses the sums see (mirror = true; else u = 0 and the set-up mass), of
  // the walls this rank owns (all but on a decomposed system), from the gas it sees (its own
  // and, decomposed, the other ranks' copies).
  void prepare(Evaluation& ev) override {
    if (!mirror_) return;
    const int D = scene_->dimension, a = axis_;
    const double h = h_, support = support_;
    const ConstStateView& y = ev.y;
    const std::size_t n = y.count();
    const GasCopies none;
    const GasCopies& cp = ev.copies ? *ev.copies : none;
    // Gas particle i of the set seen: i < n is the state's, else copy i − n.
    auto X = [&](std::size_t i, int d) { return i < n ? y.x(i, d) : cp.position[(i - n) * D + d]; };
    auto U = [&](std::size_t i, int d) { return i < n ? y.u(i, d) : cp.velocity[(i - n) * D + d]; };
    auto RHO = [&](std::size_t i) { return i < n ? y.rho(i) : cp.density[i - n]; };
    auto M = [&](std::size_t i) { return i < n ? ev.mass[i] : cp.mass[i - n]; };
    auto KEY = [&](std::size_t i) {
      return i < n ? (ev.keys.empty() ? static_cast<std::int64_t>(i) : ev.keys[i]) : cp.key[i - n];
    };
    auto owned = [&](std::size_t w) { return ev.halo_owned.empty() || ev.halo_owned[w] != 0; };
    double max_depth = 0.0;
    for (const auto& w : walls_) max_depth = std::max(max_depth, w.depth);
    // The gas that can be within the support of a mirror point of this wall, sorted along the
    // first tangential axis b: each mirror point scans only the window |Δx_b| < support. Ties in
    // x_b (a lattice column) go in the serial sums' order of the particles, so that every rank
    // adds a mirror point's terms in one order whatever gas it holds.
    const int b = D > 1 ? (a == 0 ? 1 : 0) : -1;
    near_.clear();
    for (std::size_t i = 0; i < n + cp.n; ++i)
      if ((i >= n || ev.kinds.empty() || ev.kinds[i] == ParticleKind::gas) && std::abs(X(i, a) - plane_) < max_depth + support)
        near_.push_back(i);
    std::sort(near_.begin(), near_.end(), [&](std::size_t i, std::size_t j) {
      if (b >= 0 && X(i, b) != X(j, b)) return X(i, b) < X(j, b);
      return KEY(i) < KEY(j);
    });
    const double Lb = b >= 0 && wraps_[b] ? scene_->domain_max[b] - scene_->domain_min[b] : 0.0;
    Halo& halo = ev.halo;
    for (const auto& w : walls_) {
      if (!owned(w.index)) continue;
      double* u_w = halo.velocity.data() + w.index * D;
      for (int d = 0; d < D; ++d) u_w[d] = 0.0;
      halo.mass[w.index] = w.mass;
      double xm[3] = {0, 0, 0};  // the mirror point
      for (int d = 0; d < D; ++d) xm[d] = halo.position[w.index * D + d];
      xm[a] = mirror_point(w);
      double num_u[3] = {0, 0, 0}, num_rho = 0.0, den = 0.0;
      // Gas particles near_[k0, k1) seen with their coordinate b shifted by `shift`.
      auto add = [&](std::size_t k0, std::size_t k1, double shift) {
        for (std::size_t k = k0; k < k1; ++k) {
          const std::size_t i = near_[k];
          double r2 = 0.0;
          for (int d = 0; d < D; ++d) {
            double dd = X(i, d) + (d == b ? shift : 0.0) - xm[d];
            if (d != a && d != b && wraps_[d]) {
              const double L = scene_->domain_max[d] - scene_->domain_min[d];
              dd -= L * std::round(dd / L);
            }
            r2 += dd * dd;
          }
          if (r2 >= support * support) continue;
          // The kernel's shape without its norm: the Shepard interpolant divides it out.
          const double f = shape_(std::sqrt(r2) / h);
          const double rho = RHO(i);
          const double wgt = M(i) / rho * f;
          den += wgt;
          num_rho += wgt * rho;
          for (int d = 0; d < D; ++d) num_u[d] += wgt * U(i, d);
        }
      };
      if (b < 0) {
        add(0, near_.size(), 0.0);
      } else {
        auto window = [&](double shift) {  // gas with x_b + shift within the support of the point
          auto key = [&](double v) {
            return std::size_t(std::lower_bound(near_.begin(), near_.end(), v,
                                                [&](std::size_t i, double x) { return X(i, b) < x; }) -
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
      halo.mass[w.index] = num_rho / den * w.volume;
      for (int d = 0; d < D; ++d) {
        const double u = num_u[d] / den;
        u_w[d] = d == a ? (w.depth > 0.0 ? -u : 0.0) : u;
      }
    }
  }

  // The mirror points of the walls this rank owns, along `axis`.
  void reach(const Halo& halo, std::span<const char> halo_owned, int axis, std::vector<double>& out) const override {
    if (!mirror_) return;
    const int D = scene_->dimension;
    for (const auto& w : walls_)
      if (halo_owned.empty() || halo_owned[w.index] != 0)
        out.push_back(axis == axis_ ? mirror_point(w) : halo.position[w.index * D + axis]);
  }

 private:
  // A wall particle: its halo index, its depth beyond the wall line, the lattice volume it
  // stands for and its set-up mass.
  struct WallParticle {
    std::size_t index;
    double depth, volume, mass;
  };
  // Its mirror point's coordinate along the wall's axis: depth d inside the wall line.
  double mirror_point(const WallParticle& w) const { return plane_ - outward() * w.depth; }
  using Shape = double (*)(double);
  static Shape with_kernel_shape(const PhysicsParameters& p) {
    switch (p.dimension) {
      case 1: return with_kernel<1>(p.kernel, [](auto* k) -> Shape { return &std::remove_pointer_t<decltype(k)>::shape; });
      case 2: return with_kernel<2>(p.kernel, [](auto* k) -> Shape { return &std::remove_pointer_t<decltype(k)>::shape; });
      default: return with_kernel<3>(p.kernel, [](auto* k) -> Shape { return &std::remove_pointer_t<decltype(k)>::shape; });
    }
  }

  bool mirror_ = true;
  double support_ = 0.0, h_ = 0.0;
  std::array<bool, 3> wraps_{};
  Shape shape_ = nullptr;
  std::vector<WallParticle> walls_;
  std::vector<std::size_t> near_;
};

}  // namespace

std::unique_ptr<Boundary> make_morris_wall(std::shared_ptr<const Scene> scene, int axis, int side) {
  return std::make_unique<MorrisWall>(std::move(scene), axis, side);
}

}  // namespace sphark::boundary
