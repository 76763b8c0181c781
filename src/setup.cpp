#include "sphark/setup.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace sphark {
namespace {

double volume(const Region& r, int dim) {
  double v = 1.0;
  for (int d = 0; d < dim; ++d) v *= r.max[d] - r.min[d];
  return v;
}

// Particles per axis of each region (see setup.hpp).
std::vector<std::array<long, 3>> lattice_counts(const Scene& s, double dx) {
  const int dim = s.dimension;
  std::vector<std::array<long, 3>> counts(s.regions.size(), {1, 1, 1});
  if (dim == 1) {
    // Largest remainder: Σ n_r = N exactly.
    std::vector<double> exact(s.regions.size());
    long assigned = 0;
    for (std::size_t r = 0; r < s.regions.size(); ++r) {
      exact[r] = (s.regions[r].max[0] - s.regions[r].min[0]) / dx;
      counts[r][0] = static_cast<long>(std::floor(exact[r]));
      assigned += counts[r][0];
    }
    std::vector<std::size_t> idx(s.regions.size());
    std::iota(idx.begin(), idx.end(), 0);
    std::stable_sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) {
      return exact[a] - std::floor(exact[a]) > exact[b] - std::floor(exact[b]);
    });
    for (std::size_t k = 0; assigned < static_cast<long>(s.particle_count); ++k, ++assigned)
      ++counts[idx[k % idx.size()]][0];
  } else {
    for (std::size_t r = 0; r < s.regions.size(); ++r)
      for (int d = 0; d < dim; ++d)
        counts[r][d] = std::max(1L, std::lround((s.regions[r].max[d] - s.regions[r].min[d]) / dx));
  }
  return counts;
}

}  // namespace

PhysicsParameters physics_parameters(const Scene& scene, double h) {
  PhysicsParameters p;
  p.dimension = scene.dimension;
  p.gamma = scene.gamma;
  p.h = h;
  p.viscosity = scene.viscosity;
  for (int d = 0; d < 3; ++d) {
    p.periodic[d] = d < scene.dimension && scene.periodic(d);
    p.domain_min[d] = scene.domain_min[d];
    p.domain_max[d] = scene.domain_max[d];
  }
  return p;
}

InitialConditions make_initial_conditions(const Scene& scene) {
  const int dim = scene.dimension;
  if (scene.regions.empty()) throw CaseError("the case has no gas region");
  if (scene.particle_count == 0) throw CaseError("particles.count must be at least 1");
  double v_gas = 0.0;
  for (const auto& r : scene.regions) v_gas += volume(r, dim);
  const double dx = std::pow(v_gas / static_cast<double>(scene.particle_count), 1.0 / dim);
  const auto counts = lattice_counts(scene, dx);

  std::vector<double> pos, vel, rho, ene;
  ParticleConstants constants;
  for (std::size_t r = 0; r < scene.regions.size(); ++r) {
    const Region& reg = scene.regions[r];
    const long nr = counts[r][0] * counts[r][1] * counts[r][2];
    if (nr == 0) continue;
    const double m = reg.state.density * volume(reg, dim) / static_cast<double>(nr);
    const double e = reg.state.pressure / ((scene.gamma - 1.0) * reg.state.density);  // (10)
    for (long k = 0; k < counts[r][2]; ++k)
      for (long j = 0; j < counts[r][1]; ++j)
        for (long i = 0; i < counts[r][0]; ++i) {
          const long ijk[3] = {i, j, k};
          for (int d = 0; d < dim; ++d) {
            const double step = (reg.max[d] - reg.min[d]) / static_cast<double>(counts[r][d]);
            pos.push_back(reg.min[d] + (static_cast<double>(ijk[d]) + 0.5) * step);
            vel.push_back(reg.state.velocity[d]);
          }
          rho.push_back(reg.state.density);
          ene.push_back(e);
          constants.mass.push_back(m);
          constants.id.push_back(static_cast<std::int64_t>(constants.id.size()));
        }
  }

  InitialConditions ic;
  ic.spacing = dx;
  ic.parameters = physics_parameters(scene, scene.h_factor * dx);
  ic.constants = std::move(constants);
  ic.state.reserve(pos.size() + vel.size() + rho.size() + ene.size());
  for (auto* block : {&pos, &vel, &rho, &ene}) ic.state.insert(ic.state.end(), block->begin(), block->end());
  return ic;
}

}  // namespace sphark
