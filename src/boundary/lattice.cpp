// Geometry shared by the boundary kinds: the regions next to a side, lattice layers, zones.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "boundary.hpp"

namespace sphark::boundary {

Boundary::Boundary(std::shared_ptr<const Scene> scene, int axis, int side)
    : scene_(std::move(scene)), axis_(axis), side_(side) {
  plane_ = side == 0 ? scene_->domain_min[axis] : scene_->domain_max[axis];
}

void Boundary::restore(const SavedValues& saved) {
  SavedValues mine;
  save(mine);
  const auto text = [](double v) {
    std::ostringstream o;
    o.precision(10);
    o << v;
    return o.str();
  };
  for (const auto& entry : mine) {
    const std::string& name = entry.first;  // not a structured binding: clang 14 cannot capture one
    const double value = entry.second;
    const auto it = std::find_if(saved.begin(), saved.end(), [&](const auto& s) { return s.first == name; });
    if (it == saved.end()) throw std::invalid_argument(name + " is missing (the case has " + text(value) + ")");
    // Bitwise: the values are parameters the particles were made with, not results.
    if (it->second != value)
      throw std::invalid_argument(name + " = " + text(it->second) + " in the file, " + text(value) + " in the case");
  }
}

const Region& region_at(const Scene& scene, const std::array<double, 3>& x) {
  for (const auto& r : scene.regions) {
    bool inside = true;
    for (int d = 0; d < scene.dimension; ++d) inside = inside && x[d] >= r.min[d] && x[d] <= r.max[d];
    if (inside) return r;
  }
  return scene.regions.front();
}

const Region& region_at_side(const Scene& scene, int axis, int side) {
  for (const auto& r : scene.regions)
    if (side == 0 ? r.min[axis] <= scene.domain_min[axis] : r.max[axis] >= scene.domain_max[axis]) return r;
  return scene.regions.front();
}

void add_layer(std::vector<ParticleRecord>& out, const Scene& scene, const EquationOfState& eos, int a, double at,
               double spacing, double tangential_spacing, double density, const GasState& state, ParticleKind kind,
               bool at_rest, std::int64_t& next_id, int owner) {
  const int D = scene.dimension;
  std::array<long, 3> count{1, 1, 1};
  std::array<double, 3> step{0, 0, 0};
  for (int b = 0; b < D; ++b) {
    if (b == a) continue;
    const double len = scene.domain_max[b] - scene.domain_min[b];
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
        ParticleRecord p;
        for (int b = 0; b < D; ++b)
          p.x[b] = b == a ? at : scene.domain_min[b] + (static_cast<double>(ijk[b]) + 0.5) * step[b];
        for (int b = 0; b < D; ++b) p.u[b] = at_rest ? 0.0 : state.velocity[b];
        p.rho = density;
        p.e = eos.energy(state.density, state.pressure);  // (10)
        p.m = density * volume;
        p.id = next_id++;
        p.kind = kind;
        p.owner = owner;
        out.push_back(p);
      }
}

void take_regions_state(std::vector<ParticleRecord>& out, std::size_t first, const Scene& scene,
                        const EquationOfState& eos, int a, double plane, double density) {
  for (std::size_t k = first; k < out.size(); ++k) {
    ParticleRecord& p = out[k];
    std::array<double, 3> foot = p.x;
    foot[a] = plane;
    const GasState& g = region_at(scene, foot).state;
    p.m *= g.density / density;
    p.rho = g.density;
    p.e = eos.energy(g.density, g.pressure);  // (10)
  }
}

std::pair<double, double> zone_spacing(const Scene& scene, int a, double m, double rho) {
  const int D = scene.dimension;
  const double t = std::pow(m / rho, 1.0 / D);
  double cell = 1.0;
  for (int b = 0; b < D; ++b) {
    if (b == a) continue;
    const double len = scene.domain_max[b] - scene.domain_min[b];
    cell *= len / static_cast<double>(std::max(1L, std::lround(len / t)));
  }
  return {m / (rho * cell), t};
}

int zone_layers(const PhysicsParameters& params, double spacing) {
  return static_cast<int>(std::ceil(params.support_radius() / spacing - 1e-9));
}

}  // namespace sphark::boundary
