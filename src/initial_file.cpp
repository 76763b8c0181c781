// [initial] file: the particles of a run from an HDF5 file (initial_file.hpp).
#include "sphark/initial_file.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include "sphark/config.hpp"
#include "sphark/io/initial_file_reader.hpp"
#include "sphark/kernels/kernels.hpp"
#include "sphark/neighbours/cell_list.hpp"

namespace sphark {
namespace {

// The per-particle checks, each naming the file, the dataset and the particle.
class Checker {
 public:
  Checker(const std::string& where, const std::string& group) : where_(where), group_(group) {}

  [[noreturn]] void fail(const char* dataset, std::size_t i, const std::string& what) const {
    throw CaseError(where_ + ": " + group_ + dataset + ": particle " + std::to_string(i) + " " + what);
  }

  // Every value finite and, per `rule`, > 0 (positive) or >= 0.
  enum Rule { any, positive, non_negative };
  void values(const char* dataset, const std::vector<double>& v, std::size_t per_particle, Rule rule) const {
    for (std::size_t k = 0; k < v.size(); ++k) {
      const std::size_t i = k / per_particle;
      if (!std::isfinite(v[k])) fail(dataset, i, "= " + user_value_text(v[k]) + ": must be finite");
      if (rule == positive && !(v[k] > 0.0)) fail(dataset, i, "= " + user_value_text(v[k]) + ": must be > 0");
      if (rule == non_negative && !(v[k] >= 0.0)) fail(dataset, i, "= " + user_value_text(v[k]) + ": must be >= 0");
    }
  }

 private:
  const std::string& where_;
  const std::string& group_;
};

// Positions inside the domain; on wrapping axes (periodic) wrapped into it as the output does.
void check_positions(const Scene& scene, const PhysicsParameters& p, const Checker& check, std::vector<double>& pos) {
  static constexpr const char* axes[3] = {"x", "y", "z"};
  const int D = scene.dimension;
  for (std::size_t k = 0; k < pos.size(); ++k) {
    const int d = static_cast<int>(k % static_cast<std::size_t>(D));
    double& x = pos[k];
    if (p.wraps[d]) {
      const double L = p.domain_max[d] - p.domain_min[d];
      x -= L * std::floor((x - p.domain_min[d]) / L);
    }
    if (!(x >= p.domain_min[d] && x <= p.domain_max[d]))
      check.fail("position", k / D,
                 "has " + std::string(axes[d]) + " = " + user_value_text(x) + ": outside the domain [" +
                     user_value_text(p.domain_min[d]) + ", " + user_value_text(p.domain_max[d]) + "] on axis " + axes[d]);
  }
}

void check_ids(const Checker& check, const std::vector<std::int64_t>& id) {
  std::vector<std::size_t> order(id.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return id[a] < id[b]; });
  for (std::size_t k = 1; k < order.size(); ++k)
    if (id[order[k]] == id[order[k - 1]])
      check.fail("id", order[k], "= " + std::to_string(id[order[k]]) + ": also the id of particle " +
                                     std::to_string(order[k - 1]) + "; ids must be unique");
}

// ρ_i = Σ_j m_j W_ij (the pairs include i itself), for a file without densities.
template <int D>
std::vector<double> summation_density(const PhysicsParameters& p, const std::vector<double>& pos,
                                      const std::vector<double>& mass) {
  CellList<D> cl;
  const AnyKernel<D> w(p.kernel, p.h);
  const double support = w.support_radius();
  cl.configure(p.wraps, p.domain_min, p.domain_max, support);
  cl.build(pos.data(), mass.size());
  std::vector<double> rho(mass.size(), 0.0);
  for_each_pair(cl, support, [&](std::size_t i, std::size_t j, double r2) { rho[i] += mass[j] * w.value(std::sqrt(r2)); });
  return rho;
}

}  // namespace

InitialConditions make_file_initial_conditions(const Scene& scene) {
  const InitialFile& f = *scene.initial;
  const int D = scene.dimension;
  io::InitialParticles in = io::read_initial_particles(f.path, f.snapshot, D, f.where);
  const std::size_t n = in.size();
  if (n == 0) throw CaseError(f.where + ": " + in.group + "mass: the file has no particles");
  io::Snapshot& s = in.data;
  const Checker check(f.where, in.group);
  check.values("position", s.position, D, Checker::any);
  check.values("velocity", s.velocity, D, Checker::any);
  check.values("mass", s.mass, 1, Checker::positive);
  if (in.has_density) check.values("density", s.density, 1, Checker::positive);
  if (in.has_internal_energy) check.values("internal_energy", s.internal_energy, 1, Checker::non_negative);
  if (in.has_pressure) check.values("pressure", s.pressure, 1, Checker::non_negative);
  if (in.has_id) check_ids(check, s.id);

  InitialConditions ic;
  double volume = 1.0;
  for (int d = 0; d < D; ++d) volume *= scene.domain_max[d] - scene.domain_min[d];
  ic.spacing = std::pow(volume / static_cast<double>(n), 1.0 / D);
  double h = scene.h_factor * ic.spacing;
  if (in.sphark_format) {
    // The case that wrote the file sets h (and the spacing it reports): the same particles
    // then give the same run.
    try {
      const InitialConditions stored = make_initial_conditions(parse_scene(in.case_text, f.path + ":/case"));
      h = stored.parameters.h;
      ic.spacing = stored.spacing;
    } catch (const CaseError& e) {
      throw CaseError(f.where + ": the case stored in the file (root attribute 'case', which sets h; or give "
                                "particles.h) cannot be set up: " + e.what());
    }
  }
  if (f.h > 0.0) h = f.h;
  ic.parameters = physics_parameters(scene, h);
  check_positions(scene, ic.parameters, check, s.position);

  if (!in.has_density) {
    if (D == 1) s.density = summation_density<1>(ic.parameters, s.position, s.mass);
    if (D == 2) s.density = summation_density<2>(ic.parameters, s.position, s.mass);
    if (D == 3) s.density = summation_density<3>(ic.parameters, s.position, s.mass);
  }
  if (!in.has_internal_energy) {
    const EquationOfState eos = scene.eos();
    s.internal_energy.resize(n);
    for (std::size_t i = 0; i < n; ++i) s.internal_energy[i] = eos.energy(s.density[i], s.pressure[i]);  // (10)
  }
  if (!in.has_id) {
    s.id.resize(n);
    std::iota(s.id.begin(), s.id.end(), std::int64_t{0});
  }
  ic.constants.mass = std::move(s.mass);
  ic.constants.id = std::move(s.id);
  ic.state.reserve(n * (2 * D + 2));
  for (const auto* block : {&s.position, &s.velocity, &s.density, &s.internal_energy})
    ic.state.insert(ic.state.end(), block->begin(), block->end());
  return ic;
}

}  // namespace sphark
