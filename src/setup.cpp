#include "sphark/setup.hpp"

#include "sphark/boundary/registry.hpp"
#include "sphark/expressions.hpp"
#include "sphark/initial_file.hpp"

#include "sphark/kernels/kernels.hpp"
#include "sphark/neighbours/cell_list.hpp"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <numbers>
#include <numeric>
#include <stdexcept>
#include <string>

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

// The modern scheme's consistent start (sph.smoothing_length = "adaptive"; modern_traversal.hpp):
// each particle's ρ_i is set to the summation density Σ_j m_j W(r_ij, h_i) at
// h_i = η (m_i/ρ_i)^{1/D}, that relation solved per particle by Newton–Raphson to
// |Δh|/h < 1e-12 (safeguarded: a step at most doubles or halves h); its pressure is kept (the
// region's, or its smoothed value), so E_i = E(ρ_i, p_i) (10). A region's raw density step is
// then what the particles represent, and the evolved ρ of (7') starts on the summation density.
template <int D, class K>
void consistent_density(const PhysicsParameters& p, const std::vector<double>& mass, const std::vector<double>& pos,
                        std::vector<double>& rho, std::vector<double>& ene) {
  const std::size_t n = mass.size();
  const double eta = p.eta, sigma = K::sigma();
  auto hpow = [](double h, int k) { double v = 1.0; for (int a = 0; a < k; ++a) v *= h; return v; };
  std::vector<double> h(n), prs(n);
  double h_max = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    prs[i] = p.eos.pressure(rho[i], ene[i]);
    h[i] = eta * std::pow(mass[i] / rho[i], 1.0 / D);
    h_max = std::max(h_max, h[i]);
  }
  // Cells of the support at a cap on h; a particle whose h outgrows it restarts the pass with
  // the cap doubled (the free ends of a domain: h grows by ~2^{1/D} there).
  double cap = 2.0 * h_max;
  for (int attempt = 0; attempt < 8; ++attempt) {
    CellList<D> cl;
    cl.configure(p.wraps, p.domain_min, p.domain_max, K::support * cap);
    cl.build(pos.data(), n);
    const auto& order = cl.order();
    bool outgrown = false;
    std::vector<double> h_new(n), rho_new(n);
    for (std::size_t c = 0; c < cl.cell_count() && !outgrown; ++c) {
      NeighbourSegment<D> seg[CellList<D>::max_segments];
      const int nseg = cl.neighbour_segments(c, seg);
      for (std::uint32_t k = cl.cell_begin(c); k < cl.cell_end(c) && !outgrown; ++k) {
        const std::size_t i = order[k];
        double hi = h[i], rs = 0.0;
        for (int it = 0; it < 100; ++it) {
          // ρ_sum(h) and dρ_sum/dh = Σ m_j ∂W/∂h, ∂W/∂h = −σ/h^{D+1} (D f + q f'(q)).
          double sum = 0.0, dsum = 0.0;
          for (int sg = 0; sg < nseg; ++sg)
            for (std::uint32_t t = seg[sg].begin; t < seg[sg].end; ++t) {
              double r2 = 0.0;
              for (int d = 0; d < D; ++d) {
                const double dx = cl.coordinate(d)[k] - cl.coordinate(d)[t] - seg[sg].shift[d];
                r2 += dx * dx;
              }
              const double q = std::sqrt(r2) / hi;
              if (!(q < K::support)) continue;
              const double mj = mass[order[t]];
              sum += mj * K::shape(q);
              dsum -= mj * (D * K::shape(q) + q * q * K::shape_gradient_over_q(q));
            }
          sum *= sigma / hpow(hi, D);
          dsum *= sigma / hpow(hi, D + 1);
          const double target = mass[i] * hpow(eta / hi, D);  // ρ(h) = m (η/h)^D
          const double f = sum - target, df = dsum + D * target / hi;
          double next = df != 0.0 ? hi - f / df : 2.0 * hi;
          next = std::clamp(next, 0.5 * hi, 2.0 * hi);
          const bool done = std::abs(next - hi) < 1e-12 * hi;
          hi = next;
          rs = mass[i] * hpow(eta / hi, D);
          if (done) break;
        }
        if (hi > cap) outgrown = true;
        h_new[i] = hi;
        rho_new[i] = rs;
      }
    }
    if (outgrown) {
      cap *= 2.0;
      continue;
    }
    for (std::size_t i = 0; i < n; ++i) {
      rho[i] = rho_new[i];
      ene[i] = p.eos.energy(rho[i], prs[i]);  // (10), the set-up's pressure
    }
    return;
  }
  throw CaseError("sph.smoothing_length = \"adaptive\": the initial smoothing lengths did not settle (h > 256 x the lattice's)");
}

template <int D>
void consistent_density(const PhysicsParameters& p, const std::vector<double>& mass, const std::vector<double>& pos,
                        std::vector<double>& rho, std::vector<double>& ene) {
  with_kernel<D>(p.kernel, [&](auto* k) {
    consistent_density<D, std::remove_pointer_t<decltype(k)>>(p, mass, pos, rho, ene);
  });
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
      throw CaseError("blast.radius = " + setup_message_number(b.radius) +
                      ": no particle within it of blast.centre (the nearest is at " + setup_message_number(nearest) + ")");
    // ΔE_i = E W_i / Σ_j m_j W_j: Σ m_i ΔE_i = E, smooth in r (a top hat in a few particles
    // makes their cold neighbours' energy (8) negative within one step: SPH does pdV work with
    // the neighbour's pressure).
    for (std::size_t k = 0; k < inside.size(); ++k) ene[inside[k]] += b.energy * weight[k] / m_inside;
  }
}


// ---- plan_setup (setup.hpp): the derived quantities, checked before any particle is placed ----

constexpr const char* axis_name[3] = {"x", "y", "z"};

std::string num(double v) { return setup_message_number(v); }

// "regions.1 (right)": the override path of the region and its name.
std::string region_key(const Scene& s, std::size_t r) {
  const std::string& name = s.regions[r].name;
  return "regions." + std::to_string(r) + (name.empty() ? std::string() : " (" + name + ")");
}

// Estimated peak memory per gas particle. Measured (shock_tube_2d, 30 000 -> 240 000 particles,
// 1 thread, peak RSS): rk2 ~500 B, ARKODE fixed ~780 B, ARKODE adaptive (Dormand-Prince)
// ~1190 B, CVODE ~890 B per particle, i.e. 10, 16, 25 and 18 state vectors of 2D + 2 doubles.
// The estimate stays a little below those (the integrator's vectors, 4 more for the set-up's
// blocks and the neighbour search's gathered copies, 100 B of mass, id and cell indices), so
// that it refuses only a run that cannot fit; boundary particles are not counted.
double bytes_per_particle(const Scene& s) {
  const IntegratorSettings& in = s.integrator;
  const double vectors = in.method == IntegratorMethod::rk2      ? 4.0
                         : in.method == IntegratorMethod::cvode  ? 12.0
                         : in.mode == StepMode::fixed            ? 10.0
                                                                 : 12.0;
  return 8.0 * (2.0 * s.dimension + 2.0) * (vectors + 4.0) + 100.0;
}

// MemAvailable of /proc/meminfo in bytes; 0 when it cannot be read (then not compared).
double memory_available() {
  std::ifstream in("/proc/meminfo");
  std::string key, unit;
  double value = 0.0;
  while (in >> key >> value) {
    std::getline(in, unit);
    if (key == "MemAvailable:") return value * 1024.0;  // the file counts kB
  }
  return 0.0;
}

// The memory the set-up and the run will need against MemAvailable (plan.particles set).
void check_memory(const Scene& scene, SetupPlan& plan) {
  const double n = std::max(static_cast<double>(plan.particles), plan.peak_particles);
  const bool inflow = n > static_cast<double>(plan.particles);  // the inflow's gas decides it
  plan.bytes_per_particle = bytes_per_particle(scene);
  plan.bytes = n * plan.bytes_per_particle;
  plan.available = memory_available();
  // Beyond the address space whatever the machine (and the sizes of the set-up's vectors).
  const double address_space = static_cast<double>(std::numeric_limits<std::size_t>::max()) / 16.0;
  const double limit = plan.available > 0.0 ? plan.available : address_space;
  if (!(plan.bytes <= limit))
    throw CaseError((inflow ? "boundary.inflow.density = " + num(scene.inflow.density) + ": the domain filled with the inflow's gas"
                            : "particles.count = " + num(static_cast<double>(scene.particle_count)) + ": the set-up") +
                    " needs about " + num(plan.bytes) + " bytes (" + num(n) + " particles x " + num(plan.bytes_per_particle) +
                    " bytes for the state, the integrator's vectors and the neighbour search), more than the " +
                    (plan.available > 0.0 ? num(plan.available) + " bytes available (MemAvailable, /proc/meminfo)"
                                          : num(address_space) + " bytes a process can address") +
                    (inflow ? "; lower boundary.inflow.density or particles.count" : "; lower particles.count"));
}

// Particles within a ball of radius `ratio` spacings of a lattice (its length, area or volume).
double neighbours_within(double ratio, int D) {
  return D == 1 ? 2.0 * ratio : D == 2 ? std::numbers::pi * ratio * ratio : 4.0 / 3.0 * std::numbers::pi * ratio * ratio * ratio;
}

// The checks that follow the spacing, common to regions and disks: h, the kernel support, the
// first CFL step and the number of steps.
// `at_rest_without_force`: nothing at all can accelerate the gas or carry a signal at the start
// apart from pressure (every velocity equal, no external force, no blast, no Monaghan wall), so
// with c_max = 0 the CFL step (22)–(24) is unbounded. `interior`: some region has particles a full
// kernel support away from its faces, which feel exactly the uniform external acceleration.
void check_plan(const Scene& scene, SetupPlan& plan, bool at_rest_without_force, bool interior) {
  plan.h = scene.h_factor * plan.spacing;
  if (!std::isfinite(plan.h) || plan.h < DBL_MIN)
    throw CaseError("particles.h_factor = " + num(scene.h_factor) + ": h = h_factor x spacing = " + num(plan.h) +
                    " (spacing " + num(plan.spacing) + ") is not a positive finite normal number");
  const KernelInfo& k = kernel_info(scene.kernel);
  if (!(k.support * plan.h > plan.spacing))
    throw CaseError("particles.h_factor = " + num(scene.h_factor) + ": the kernel support " + num(k.support) +
                    " h = " + num(k.support * plan.h) + " does not reach the nearest particle (spacing " +
                    num(plan.spacing) + "): no particle would interact; h_factor must be > " + num(1.0 / k.support) +
                    " for sph.kernel = " + std::string(k.name));

  // The densest particles' neighbours, ~ the volume of the support's ball / spacing_min^D: h is
  // the lowest density's, so a density contrast (or a huge h_factor) multiplies them.
  // (Adaptive h: every particle's h is h_factor times its own spacing.)
  const double ratio = scene.scheme.adaptive_h ? k.support * scene.h_factor : k.support * plan.h / plan.spacing_min;
  const int D = scene.dimension;
  plan.neighbours = neighbours_within(ratio, D);
  if (!(plan.neighbours <= max_neighbours))
    throw CaseError("particles.h_factor = " + num(scene.h_factor) + ": the densest particles (spacing " + num(plan.spacing_min) +
                    ") would have about " + num(plan.neighbours) + " neighbours within the kernel support " + num(k.support * plan.h) +
                    " (h = h_factor x the largest spacing " + num(plan.spacing) + "), more than " + num(max_neighbours) +
                    ": every Rhs evaluation would take ~" + num(plan.neighbours * 1e-8) +
                    " s per particle; lower particles.h_factor or the density contrast of the regions");

  // A wrapping axis (periodic, re-entry) must hold 3 cells of one support: the minimum-image
  // search (cell_list.hpp) refuses less, but only after the set-up has placed every particle.
  for (int d = 0; d < scene.dimension && !scene.disk; ++d) {
    const BoundaryKindInfo& b = boundary_info(scene.boundary[d][0]);
    const double length = scene.domain_max[d] - scene.domain_min[d], support = k.support * plan.h;
    if (b.wraps && !(std::floor(length / support) >= 3.0))
      throw CaseError("boundary." + std::string(axis_name[d]) + " = \"" + std::string(b.name) + "\": the axis is " +
                      num(length) + " long, less than 3 kernel supports (3 x " + num(support) + " = " + num(3.0 * support) +
                      ", h = particles.h_factor x spacing = " + num(plan.h) +
                      "): the minimum-image search needs 3 cells across it; raise particles.count or lower particles.h_factor");
  }

  // The first CFL step, from above (setup.hpp): (24) without the velocity term, (23) with the
  // uniform external acceleration alone (felt exactly by interior particles of a uniform region).
  const double alpha = scene.viscosity.enabled ? scene.viscosity.alpha : 0.0;
  const double signal = plan.sound_speed * (1.0 + 1.2 * alpha);
  const double signal_dt = signal > 0.0 ? plan.h / signal : std::numeric_limits<double>::infinity();
  double g = 0.0;
  if (scene.external.uniform_enabled && interior)
    for (int d = 0; d < scene.dimension; ++d) g = std::hypot(g, scene.external.uniform[d]);
  const double force_dt = g > 0.0 ? std::sqrt(plan.h / g) : std::numeric_limits<double>::infinity();
  const double K = scene.integrator.courant_number;
  plan.first_step = K * std::min(signal_dt, force_dt);
  const std::string inputs = "integrator.courant = " + num(K) + ", h = " + num(plan.h) +
                             " (particles.h_factor x spacing), largest initial sound speed " + num(plan.sound_speed) +
                             ", viscosity.alpha = " + num(alpha) +
                             (g > 0.0 ? ", |external.uniform| = " + num(g) : std::string());
  if (std::isinf(plan.first_step) && at_rest_without_force) {
    std::string keys;
    for (std::size_t r = 0; r < scene.regions.size(); ++r) keys += (r ? ", " : "") + ("regions." + std::to_string(r) + ".pressure");
    throw CaseError(keys + " = 0: the sound speed is 0 everywhere and the gas is at rest (or moves uniformly) with "
                    "no force on it: nothing limits the CFL step (22)-(24), it is unbounded, and nothing would happen "
                    "(at rest the total energy is 0 and its drift 0/0); give a region a pressure > 0");
  }
  if (!(plan.first_step > 0.0))
    throw CaseError("integrator.courant = " + num(K) + ": the first CFL step (22)-(24) is about " +
                    num(plan.first_step) + ", not a positive number (" + inputs + ")");
  const double t_end = scene.end_time();
  plan.steps = std::isfinite(plan.first_step) ? t_end / plan.first_step : 0.0;
  if (plan.steps > static_cast<double>(scene.integrator.max_steps))
    throw CaseError("integrator.max_steps = " + num(static_cast<double>(scene.integrator.max_steps)) +
                    ": the run to t = " + num(t_end) + " (the last of output.times) needs " +
                    (std::isfinite(plan.steps) ? "at least about " + num(plan.steps) : std::string("more than 1e+308")) +
                    " steps: the first CFL step (22)-(24) is at most " + num(plan.first_step) + " (" + inputs +
                    "); raise integrator.max_steps or change those keys");
}

// The inflow zone's particles (the gas's mass m, at boundary.inflow.density; lattice.cpp
// zone_spacing) against the run's constant h: the kernel support must reach the next one, or
// the zone is not a continuum (the gas leaks away between particles that come once in many
// steps), and their neighbours must stay within what check_plan allows the gas.
void check_inflow_zone(const Scene& scene, const SetupPlan& plan) {
  const int D = scene.dimension;
  const KernelInfo& k = kernel_info(scene.kernel);
  const double rho = scene.inflow.density, spacing = std::pow(plan.mass / rho, 1.0 / D), support = k.support * plan.h;
  const std::string head = "boundary.inflow.density = " + num(rho) + ": the inflow zone's particles (the gas's mass m = " +
                           num(plan.mass) + ") are " + num(spacing) + " apart";
  if (!(support > spacing))
    throw CaseError(head + ", beyond the kernel support " + num(support) + " (h = " + num(plan.h) +
                    "): the inflow would not be resolved; boundary.inflow.density must be above m / support^D = " +
                    num(plan.mass / std::pow(support, D)) + " (or raise particles.h_factor)");
  const double ratio = support / spacing;
  const double neighbours = neighbours_within(ratio, D);
  if (!(neighbours <= max_neighbours))
    throw CaseError(head + ": each would have about " + num(neighbours) + " neighbours within the kernel support " + num(support) +
                    ", more than " + num(max_neighbours) + "; lower boundary.inflow.density towards the gas's");
}

SetupPlan plan_regions(const Scene& scene) {
  const int dim = scene.dimension;
  if (scene.regions.empty()) throw CaseError("the case has no gas region");
  if (scene.particle_count == 0) throw CaseError("particles.count must be at least 1");
  double scale = 0.0;  // the largest |coordinate| of the domain
  for (int d = 0; d < dim; ++d) {
    const double w = scene.domain_max[d] - scene.domain_min[d];
    if (!std::isfinite(w))
      throw CaseError(std::string("domain.max, domain.min: the width on axis ") + axis_name[d] + ", " +
                      num(scene.domain_max[d]) + " - " + num(scene.domain_min[d]) + ", overflows to " + num(w) +
                      "; the width must be a finite number");
    scale = std::max({scale, std::abs(scene.domain_min[d]), std::abs(scene.domain_max[d])});
  }
  double total_mass = 0.0;
  for (std::size_t r = 0; r < scene.regions.size(); ++r) {
    const Region& reg = scene.regions[r];
    const double v = volume(reg, dim);
    if (!(v > 0.0) || !std::isfinite(v))
      throw CaseError(region_key(scene, r) + ": the volume of the region (the product of its widths) is " + num(v) +
                      "; it must be a positive finite number");
    if (!std::isfinite(reg.state.density * v))
      throw CaseError(region_key(scene, r) + ": density = " + num(reg.state.density) + ": the region's mass density x volume = " +
                      num(reg.state.density * v) + " overflows");
    total_mass += reg.state.density * v;
  }
  if (!std::isfinite(total_mass)) throw CaseError("regions: the total gas mass " + num(total_mass) + " overflows");
  SetupPlan plan;
  // The same mass as make_initial_conditions computes (bitwise: same operations).
  plan.mass = total_mass / static_cast<double>(scene.particle_count);
  if (!(plan.mass > 0.0))
    throw CaseError("particles.count = " + num(static_cast<double>(scene.particle_count)) + ": the particle mass M/N = " +
                    num(plan.mass) + " (M = " + num(total_mass) + ") underflows to 0");

  // The lattice total, in floating point: the counts themselves may not fit a long yet.
  double total = 0.0;
  if (dim == 1) {
    total = static_cast<double>(scene.particle_count);
  } else {
    for (const Region& reg : scene.regions) {
      const double dx = std::pow(plan.mass / reg.state.density, 1.0 / dim);
      double nr = 1.0;
      for (int d = 0; d < dim; ++d) nr *= std::max(1.0, std::round((reg.max[d] - reg.min[d]) / dx));
      total += nr;
    }
  }
  // (std::size_t holds ~1.8e19; a larger total is refused by the memory check anyway.)
  plan.particles = total < 1e19 ? static_cast<std::size_t>(total) : std::numeric_limits<std::size_t>::max();
  // An inflow boundary fills the domain, in time, with gas of its density at the gas's mass m:
  // the run will hold up to the domain's volume x boundary.inflow.density / m particles (or the
  // initial ones, if more); the memory check counts those.
  plan.peak_particles = total;
  if (scene.has(BoundaryKind::inflow)) {
    double domain = 1.0;
    for (int d = 0; d < dim; ++d) domain *= scene.domain_max[d] - scene.domain_min[d];
    plan.peak_particles = std::max(total, domain * scene.inflow.density / plan.mass);
  }
  // The memory first: it bounds the counts, so the lattice below fits a long.
  check_memory(scene, plan);
  plan.counts = lattice_counts(scene, plan.mass);

  // Every region gets particles (along every axis at its equal-mass spacing), or the counts.
  std::string got;
  for (std::size_t r = 0; r < scene.regions.size(); ++r) {
    long nr = 1;
    for (int d = 0; d < dim; ++d) nr *= plan.counts[r][d];
    got += (r ? ", " : "") + region_key(scene, r) + " " + std::to_string(nr);
  }
  for (std::size_t r = 0; r < scene.regions.size(); ++r) {
    const Region& reg = scene.regions[r];
    const double dx = std::pow(plan.mass / reg.state.density, 1.0 / dim);
    for (int d = 0; d < dim; ++d) {
      const double L = reg.max[d] - reg.min[d];
      const bool empty = dim == 1 ? plan.counts[r][0] == 0 : std::round(L / dx) < 1.0;
      if (!empty) continue;
      // 1D: n_r = ρ V / m ≥ 1 needs N ≥ M / (ρ V); 2D/3D: round(L/Δx) ≥ 1 needs Δx ≤ 2L, N ≥ M / (ρ (2L)^D).
      const double needed = dim == 1 ? total_mass / (reg.state.density * L)
                                     : total_mass / (reg.state.density * std::pow(2.0 * L, dim));
      throw CaseError(region_key(scene, r) + ": density = " + num(reg.state.density) +
                      (dim == 1 ? std::string(": the region gets no particle")
                                : std::string(": the region holds less than half a particle along axis ") + axis_name[d] +
                                      " (the lattice would stretch one particle over it)") +
                      ": at the equal mass m = M/N = " + num(plan.mass) + " its spacing is " + num(dx) +
                      " for a width of " + num(L) + " (particles per region: " + got +
                      "); raise particles.count to at least " + std::to_string(static_cast<long long>(std::min(std::ceil(needed), 9e18))) + " or the region's density");
    }
  }

  // The spacings, as make_initial_conditions computes them: Δx_max for h, the smallest against
  // the resolution of positions (particles closer than ~1000 ulps of their coordinates merge).
  double dx_min = std::numeric_limits<double>::infinity();
  std::size_t densest = 0;
  for (std::size_t r = 0; r < scene.regions.size(); ++r)
    for (int d = 0; d < dim; ++d) {
      const double step = (scene.regions[r].max[d] - scene.regions[r].min[d]) / static_cast<double>(plan.counts[r][d]);
      plan.spacing = std::max(plan.spacing, step);
      if (step < dx_min) dx_min = step, densest = r;
    }
  plan.spacing_min = dx_min;
  if (!(dx_min > 1024.0 * DBL_EPSILON * scale))
    throw CaseError(region_key(scene, densest) + ": the lattice spacing " + num(dx_min) +
                    " is below what double-precision positions near " + num(scale) + " resolve (" +
                    num(1024.0 * DBL_EPSILON * scale) + "); lower particles.count or move the domain nearer 0");

  // c_max and whether anything but pressure could move the gas at the start.
  const EquationOfState eos = scene.eos();
  bool uniform_velocity = scene.perturbation.velocity == 0.0;
  for (const Region& reg : scene.regions) {
    plan.sound_speed = std::max(plan.sound_speed, eos.sound_speed_of(reg.state.density, reg.state.pressure));
    uniform_velocity = uniform_velocity && reg.velocity_radial == 0.0 && reg.state.velocity == scene.regions[0].state.velocity;
  }
  if (scene.has(BoundaryKind::inflow)) {
    plan.sound_speed = std::max(plan.sound_speed, eos.sound_speed_of(scene.inflow.density, scene.inflow.pressure));
    uniform_velocity = uniform_velocity && scene.inflow.velocity == scene.regions[0].state.velocity;
  }
  const bool forceless = uniform_velocity && !scene.external.any() && !(scene.blast && scene.blast->energy != 0.0) &&
                         !scene.has(BoundaryKind::monaghan);
  // A particle a kernel support away from every face of its region (2h < 2.6 Δx ⇒ > 2 h/Δx + 1 per axis).
  bool interior = false;
  const double layers = 2.0 * kernel_info(scene.kernel).support * scene.h_factor * plan.spacing;
  for (std::size_t r = 0; r < scene.regions.size() && !interior; ++r) {
    bool all = true;
    for (int d = 0; d < dim; ++d) all = all && scene.regions[r].max[d] - scene.regions[r].min[d] > layers + plan.spacing;
    interior = all;
  }
  check_plan(scene, plan, forceless, interior);
  if (scene.has(BoundaryKind::inflow)) check_inflow_zone(scene, plan);
  return plan;
}

// check_consistent_start: regions a and b touch on every axis (a shared face, edge or corner),
// or are joined across the seam of a periodic or re-entry axis.
bool in_contact(const Scene& s, const Region& a, const Region& b) {
  for (int d = 0; d < s.dimension; ++d) {
    const double tol = 1e-9 * (s.domain_max[d] - s.domain_min[d]);
    const bool touch = std::min(a.max[d], b.max[d]) - std::max(a.min[d], b.min[d]) >= -tol;
    auto ends = [&](const Region& lo, const Region& hi) {
      return std::abs(lo.min[d] - s.domain_min[d]) <= tol && std::abs(hi.max[d] - s.domain_max[d]) <= tol;
    };
    const bool seam = boundary_info(s.boundary[d][0]).wraps && (ends(a, b) || ends(b, a));
    if (!touch && !seam) return false;
  }
  return true;
}

// "regions.1 (right).density = 0.125" of a Region made in code; the reader's "FILE:LINE: ..." else.
std::string field_source(const Scene& s, std::size_t r, const std::string& source, const char* key, double v) {
  return !source.empty() ? source : region_key(s, r) + "." + key + " = " + num(v);
}

}  // namespace

std::string check_consistent_start(const Scene& scene) {
  const bool check_density = !scene.scheme.adaptive_h;
  const bool check_pressure = check_density && !(scene.scheme.conductivity > 0.0);
  if (!check_density || scene.disk || scene.initial || (scene.smooth_interfaces_given && scene.smooth_interfaces))
    return "";
  auto ratio = [](double x, double y) { return x == y ? 1.0 : std::max(x, y) / std::min(x, y); };
  for (std::size_t b = 1; b < scene.regions.size(); ++b)
    for (std::size_t a = 0; a < b; ++a) {
      const Region &ra = scene.regions[a], &rb = scene.regions[b];
      if (!in_contact(scene, ra, rb)) continue;
      const bool constant_density = !ra.expressions.density && !rb.expressions.density;
      const bool constant_pressure = !ra.expressions.pressure && !rb.expressions.pressure;
      const double rd = constant_density ? ratio(ra.state.density, rb.state.density) : 1.0;
      const double rp = check_pressure && constant_pressure ? ratio(ra.state.pressure, rb.state.pressure) : 1.0;
      const bool density_step = !(rd <= raw_step_density_ratio), pressure_step = !(rp <= raw_step_pressure_ratio);
      if (!density_step && !pressure_step) continue;
      std::string what = density_step
          ? field_source(scene, b, rb.density_source, "density", rb.state.density) + ": a raw step against " +
                region_key(scene, a) + "'s density " + num(ra.state.density) + " (ratio " + num(rd) + ", above " +
                num(raw_step_density_ratio) + ")"
          : field_source(scene, b, rb.pressure_source, "pressure", rb.state.pressure) + ": a raw step against " +
                region_key(scene, a) + "'s pressure " + num(ra.state.pressure) + " (ratio " + num(rp) + ", above " +
                num(raw_step_pressure_ratio) + ")";
      if (density_step && pressure_step)
        what += " and pressure " + num(ra.state.pressure) + " : " + num(rb.state.pressure) + " (ratio " + num(rp) +
                ", above " + num(raw_step_pressure_ratio) + ")";
      what += std::string(": with the paper scheme's constant h and the density by the continuity equation (7), "
                          "never re-summed, such a step is inconsistent with the particles at the interface, and "
                          "measured, the run stops within its first steps (a particle there reaches density or "
                          "internal energy < 0; docs/cases.md \"A raw step between regions\")");
      if (scene.smooth_interfaces_given)
        return what + "; runs the raw step as particles.smooth_interfaces = false asks";
      throw CaseError(what + "; set particles.smooth_interfaces = true (the step as the kernel resolves it) or "
                             "sph.scheme = \"modern\" (summation density), or particles.smooth_interfaces = false "
                             "to run the raw step anyway");
    }
  return "";
}

std::string setup_message_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

SetupPlan plan_setup(const Scene& scene) {
  if (!scene.disk) return plan_regions(scene);
  SetupPlan plan = plan_disk(scene);
  check_memory(scene, plan);
  // The disk's gas is never at rest (it rotates in the potential): no "unbounded" case; its
  // external force is balanced by the rotation, so (23) is not estimated from it.
  check_plan(scene, plan, false, false);
  return plan;
}

PhysicsParameters physics_parameters(const Scene& scene, double h) {
  PhysicsParameters p;
  p.dimension = scene.dimension;
  p.eos = scene.eos();
  p.kernel = scene.kernel;
  p.h = h;
  p.viscosity = scene.viscosity;
  p.scheme = scene.scheme;
  p.eta = scene.h_factor;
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
  // Every derived quantity checked before a particle is placed; the plan's counts are the lattice.
  const SetupPlan plan = plan_setup(scene);
  const auto& counts = plan.counts;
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
  if (scene.scheme.adaptive_h) {
    const auto& p = ic.parameters;
    if (dim == 1) consistent_density<1>(p, constants.mass, pos, rho, ene);
    if (dim == 2) consistent_density<2>(p, constants.mass, pos, rho, ene);
    if (dim == 3) consistent_density<3>(p, constants.mass, pos, rho, ene);
  }
  ic.constants = std::move(constants);
  ic.state.reserve(pos.size() + vel.size() + rho.size() + ene.size());
  for (auto* block : {&pos, &vel, &rho, &ene}) ic.state.insert(ic.state.end(), block->begin(), block->end());
  return ic;
}

}  // namespace sphark
