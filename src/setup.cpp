#include "sphark/setup.hpp"

#include "sphark/boundary/registry.hpp"
#include "sphark/expressions.hpp"
#include "sphark/initial_file.hpp"

#include "sphark/kernels/kernels.hpp"
#include "sphark/neighbours/cell_list.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace sphark {
namespace {

double volume(const Region& r, int dim) {
  double v = 1.0;
  for (int d = 0; d < dim; ++d) v *= r.max[d] - r.min[d];
  return v;
}

// Particles per axis of each region for particles of mass m (see setup.hpp).
std::vector<std::array<long, 3>> lattice_counts(const Scene& s, double m) {
  const int dim = s.dimension;
  std::vector<std::array<long, 3>> counts(s.regions.size(), {1, 1, 1});
  if (dim == 1) {
    // Largest remainder on n_r = ρ_r L_r / m: Σ n_r = N exactly.
    std::vector<double> exact(s.regions.size());
    long assigned = 0;
    for (std::size_t r = 0; r < s.regions.size(); ++r) {
      exact[r] = s.regions[r].state.density * volume(s.regions[r], 1) / m;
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
    for (std::size_t r = 0; r < s.regions.size(); ++r) {
      const double dx = std::pow(m / s.regions[r].state.density, 1.0 / dim);
      for (int d = 0; d < dim; ++d)
        counts[r][d] = std::max(1L, std::lround((s.regions[r].max[d] - s.regions[r].min[d]) / dx));
    }
  }
  return counts;
}

// particles.smooth_interfaces (setup.hpp): Shepard interpolants of the region states at
// particles that see another region within the kernel support.
template <int D>
void smooth_interfaces(const PhysicsParameters& p, const std::vector<double>& mass, const std::vector<int>& region,
                       std::vector<double>& pos, std::vector<double>& vel, std::vector<double>& rho,
                       std::vector<double>& ene) {
  const std::size_t n = mass.size();
  CellList<D> cl;
  const AnyKernel<D> w(p.kernel, p.h);
  const double support = w.support_radius();
  cl.configure(p.wraps, p.domain_min, p.domain_max, support);
  cl.build(pos.data(), n);
  // Σ_j m_j W_ij, Σ_j V_j W_ij, Σ_j V_j p_j W_ij, Σ_j V_j u_j W_ij with V_j = m_j/ρ_j.
  std::vector<double> sm(n, 0.0), sv(n, 0.0), sp(n, 0.0), su(n * D, 0.0);
  std::vector<char> interface(n, 0);
  for_each_pair(cl, support, [&](std::size_t i, std::size_t j, double r2) {
    const double wij = w.value(std::sqrt(r2));
    const double vol = mass[j] / rho[j];
    interface[i] = interface[i] || region[j] != region[i];
    sm[i] += mass[j] * wij;
    sv[i] += vol * wij;
    sp[i] += vol * p.eos.pressure(rho[j], ene[j]) * wij;
    for (int d = 0; d < D; ++d) su[i * D + d] += vol * vel[j * D + d] * wij;
  });
  std::vector<double> new_rho(rho), new_prs(n), new_vel(vel);
  for (std::size_t i = 0; i < n; ++i) {
    new_prs[i] = p.eos.pressure(rho[i], ene[i]);
    if (!interface[i]) continue;
    new_rho[i] = sm[i] / sv[i];
    new_prs[i] = sp[i] / sv[i];
    for (int d = 0; d < D; ++d) new_vel[i * D + d] = su[i * D + d] / sv[i];
  }
  rho = new_rho;
  vel = new_vel;
  for (std::size_t i = 0; i < n; ++i) ene[i] = p.eos.energy(rho[i], new_prs[i]);  // (10)
}

// [[regions]] velocity_radial, [perturbation] and [blast] (scene.hpp), after the lattice.
void apply_initial_features(const Scene& scene, const std::vector<double>& mass, const std::vector<int>& region,
                            const std::vector<double>& pos, std::vector<double>& vel, std::vector<double>& ene) {
  const int D = scene.dimension;
  const std::size_t n = mass.size();
  std::array<double, 3> centre{};
  for (int d = 0; d < D; ++d) centre[d] = 0.5 * (scene.domain_min[d] + scene.domain_max[d]);
  for (std::size_t i = 0; i < n; ++i) {
    const double v = scene.regions[region[i]].velocity_radial;
    if (v == 0.0) continue;
    double r = 0.0;
    for (int d = 0; d < D; ++d) r += (pos[i * D + d] - centre[d]) * (pos[i * D + d] - centre[d]);
    r = std::sqrt(r);
    if (r == 0.0) continue;  // r̂ undefined at the centre
    for (int d = 0; d < D; ++d) vel[i * D + d] += v * (pos[i * D + d] - centre[d]) / r;
  }
  if (scene.perturbation.velocity != 0.0) {
    const double L = scene.domain_max[0] - scene.domain_min[0];
    const double k = 2.0 * std::acos(-1.0) * static_cast<double>(scene.perturbation.wavelengths) / L;
    for (std::size_t i = 0; i < n; ++i)
      vel[i * D] += scene.perturbation.velocity * std::sin(k * (pos[i * D] - scene.domain_min[0]));
  }
  if (scene.blast) {
    const Blast& b = *scene.blast;
    std::vector<std::size_t> inside;
    std::vector<double> weight;
    double m_inside = 0.0, nearest = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < n; ++i) {
      double r2 = 0.0;
      for (int d = 0; d < D; ++d) r2 += (pos[i * D + d] - b.centre[d]) * (pos[i * D + d] - b.centre[d]);
      nearest = std::min(nearest, std::sqrt(r2));
      // Cubic-spline weight (6) of support `radius` (h_b = radius/2), unnormalised: it cancels.
      const double q = 2.0 * std::sqrt(r2) / b.radius;
      const double w = q < 1.0 ? 1.0 - 1.5 * q * q + 0.75 * q * q * q : q < 2.0 ? 0.25 * (2.0 - q) * (2.0 - q) * (2.0 - q) : 0.0;
      if (w > 0.0) {
        inside.push_back(i);
        weight.push_back(w);
        m_inside += mass[i] * w;
      }
    }
    if (inside.empty())
      throw CaseError("blast.radius = " + std::to_string(b.radius) +
                      ": no particle within it of blast.centre (the nearest is at " + std::to_string(nearest) + ")");
    // ΔE_i = E W_i / Σ_j m_j W_j: Σ m_i ΔE_i = E, smooth in r (a top hat in a few particles
    // makes their cold neighbours' energy (8) negative within one step: SPH does pdV work with
    // the neighbour's pressure).
    for (std::size_t k = 0; k < inside.size(); ++k) ene[inside[k]] += b.energy * weight[k] / m_inside;
  }
}

}  // namespace

PhysicsParameters physics_parameters(const Scene& scene, double h) {
  PhysicsParameters p;
  p.dimension = scene.dimension;
  p.eos = scene.eos();
  p.kernel = scene.kernel;
  p.h = h;
  p.viscosity = scene.viscosity;
  p.external = scene.external;
  for (int d = 0; d < 3; ++d) {
    // Periodic and re-entry axes: the search wraps across the seam (26).
    p.wraps[d] = d < scene.dimension && boundary_info(scene.boundary[d][0]).wraps;
    p.domain_min[d] = scene.domain_min[d];
    p.domain_max[d] = scene.domain_max[d];
  }
  return p;
}

InitialConditions make_initial_conditions(const Scene& scene) {
  const int dim = scene.dimension;
  if (scene.disk) return make_disk(scene);  // [disk] instead of [[regions]]: setup_disk.cpp
  if (scene.initial) return make_file_initial_conditions(scene);  // [initial] file: initial_file.cpp
  if (scene.regions.empty()) throw CaseError("the case has no gas region");
  if (scene.particle_count == 0) throw CaseError("particles.count must be at least 1");
  double total_mass = 0.0;
  for (const auto& r : scene.regions) total_mass += r.state.density * volume(r, dim);
  const double m_nominal = total_mass / static_cast<double>(scene.particle_count);
  const auto counts = lattice_counts(scene, m_nominal);
  const EquationOfState ic_eos = scene.eos();
  double dx = 0.0;  // the largest spacing of any region

  std::vector<double> pos, vel, rho, ene;
  std::vector<int> region_of;
  ParticleConstants constants;
  for (std::size_t r = 0; r < scene.regions.size(); ++r) {
    const Region& reg = scene.regions[r];
    const long nr = counts[r][0] * counts[r][1] * counts[r][2];
    if (nr == 0) continue;
    const double m = reg.state.density * volume(reg, dim) / static_cast<double>(nr);
    const double e = ic_eos.energy(reg.state.density, reg.state.pressure);  // (10)
    for (int d = 0; d < dim; ++d) dx = std::max(dx, (reg.max[d] - reg.min[d]) / static_cast<double>(counts[r][d]));
    // Lattice order: the axis with the most particles varies slowest, as the Rhs's cell order
    // does (neighbours.hpp), so that its gather from the state reads nearly in sequence.
    std::array<int, 3> axis{0, 1, 2};  // axis[0] fastest
    std::stable_sort(axis.begin(), axis.begin() + dim, [&](int a, int b) { return counts[r][a] < counts[r][b]; });
    for (long c2 = 0; c2 < counts[r][axis[2]]; ++c2)
      for (long c1 = 0; c1 < counts[r][axis[1]]; ++c1)
        for (long c0 = 0; c0 < counts[r][axis[0]]; ++c0) {
          long ijk[3];
          ijk[axis[0]] = c0;
          ijk[axis[1]] = c1;
          ijk[axis[2]] = c2;
          for (int d = 0; d < dim; ++d) {
            const double step = (reg.max[d] - reg.min[d]) / static_cast<double>(counts[r][d]);
            pos.push_back(reg.min[d] + (static_cast<double>(ijk[d]) + 0.5) * step);
            vel.push_back(reg.state.velocity[d]);
          }
          rho.push_back(reg.state.density);
          ene.push_back(e);
          constants.mass.push_back(m);
          region_of.push_back(static_cast<int>(r));
          constants.id.push_back(static_cast<std::int64_t>(constants.id.size()));
        }
  }

  // Fields given as expressions (expressions.hpp), before anything that reads ρ, E or u.
  apply_region_expressions(scene, ic_eos, region_of, pos, vel, rho, ene, constants.mass);

  InitialConditions ic;
  ic.spacing = dx;
  ic.parameters = physics_parameters(scene, scene.h_factor * dx);
  if (scene.smooth_interfaces) {
    const auto& p = ic.parameters;
    if (dim == 1) smooth_interfaces<1>(p, constants.mass, region_of, pos, vel, rho, ene);
    if (dim == 2) smooth_interfaces<2>(p, constants.mass, region_of, pos, vel, rho, ene);
    if (dim == 3) smooth_interfaces<3>(p, constants.mass, region_of, pos, vel, rho, ene);
  }
  apply_initial_features(scene, constants.mass, region_of, pos, vel, ene);
  ic.constants = std::move(constants);
  ic.state.reserve(pos.size() + vel.size() + rho.size() + ene.size());
  for (auto* block : {&pos, &vel, &rho, &ene}) ic.state.insert(ic.state.end(), block->begin(), block->end());
  return ic;
}

}  // namespace sphark
