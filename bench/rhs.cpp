#include "rhs.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <malloc.h>
#include <random>
#include <sstream>

#include "sphark/hydro/system.hpp"
#include "sphark/neighbours/cell_list.hpp"
#include "sphark/state.hpp"

namespace sphark::bench {
namespace {

template <int D>
std::size_t count_pairs(const std::vector<double>& pos, const PhysicsParameters& p) {
  CellList<D> cl;
  const double support = p.support_radius();
  cl.configure(p.wraps, p.domain_min, p.domain_max, support);
  cl.build(pos.data(), pos.size() / D);
  std::size_t pairs = 0;
  for_each_pair(cl, support, [&](std::size_t i, std::size_t j, double) { pairs += i != j; });
  return pairs;
}

}  // namespace

namespace {
std::size_t status_bytes(const char* key) {
  std::ifstream f("/proc/self/status");
  std::string line;
  const std::string k(key);
  while (std::getline(f, line))
    if (line.rfind(k, 0) == 0) return std::stoull(line.substr(k.size())) * 1024;
  return 0;
}
}  // namespace

std::size_t peak_rss_bytes() { return status_bytes("VmHWM:"); }
std::size_t rss_bytes() { return status_bytes("VmRSS:"); }
bool reset_peak_rss() {
  std::ofstream f("/proc/self/clear_refs");
  if (!f) return false;
  f << "5";
  return static_cast<bool>(f.flush());
}

RhsResult run_rhs(const RhsCase& c) {
  // Large blocks from mmap, returned to the system when freed (no dynamic threshold): the
  // memory of one case is then measured from a clean baseline.
  mallopt(M_MMAP_THRESHOLD, 1 << 20);
  malloc_trim(0);
  reset_peak_rss();
  const std::size_t rss0 = rss_bytes();
  const int D = c.dimension;
  const auto per_axis = static_cast<std::size_t>(std::max(1.0, std::round(std::pow(double(c.n), 1.0 / D))));
  std::size_t n = 1;
  for (int d = 0; d < D; ++d) n *= per_axis;
  const double dx = 1.0 / double(per_axis);

  PhysicsParameters p;
  p.dimension = D;
  p.eos = EquationOfState::ideal_gas(5.0 / 3.0);
  p.kernel = c.kernel;
  p.h = c.h_factor * dx;
  p.viscosity.enabled = c.viscosity;
  if (c.modern) {
    p.scheme.adaptive_h = true;
    p.scheme.conductivity = 1.0;
    p.scheme.viscosity_switch = c.viscosity;
    p.scheme.balsara = true;
    p.eta = c.h_factor;
  }
  if (c.external) {
    p.external.uniform_enabled = true;
    p.external.uniform = {0.1, 0.1, 0.1};
  }
  for (int d = 0; d < D; ++d) {
    p.wraps[d] = c.periodic;
    p.domain_min[d] = 0.0;
    p.domain_max[d] = 1.0;
  }
  ParticleConstants pc;
  pc.mass.assign(n, std::pow(dx, D));
  pc.id.resize(n);
  StateLayout l{D, n, 0};
  l.n_alpha = p.scheme.viscosity_switch ? n : 0;
  std::vector<double> y(l.size(), 1.0), ydot(l.size());  // α = 1 (viscosity.alpha) with the switch
  const StateView v(y.data(), l);
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (std::size_t i = 0; i < n; ++i) {
    pc.id[i] = static_cast<std::int64_t>(i);
    std::size_t rest = i;
    for (int d = 0; d < D; ++d) {
      v.x(i, d) = (double(rest % per_axis) + 0.5 + 0.1 * u(rng)) * dx;
      rest /= per_axis;
      v.u(i, d) = 0.1 * u(rng);
    }
    v.rho(i) = 1.0 + 0.05 * u(rng);
    v.e(i) = 1.5;
  }
  std::vector<double> pos(y.begin(), y.begin() + D * n);
  const std::size_t pairs = D == 1 ? count_pairs<1>(pos, p) : D == 2 ? count_pairs<2>(pos, p) : count_pairs<3>(pos, p);
  pos = {};

  auto sys = make_system(p, pc);
  sys->set_threads(c.threads);
  // Warm-up: allocates scratch, touches pages, settles the cell list.
  sys->evaluate(0.0, y.data(), ydot.data());
  sys->evaluate(0.0, y.data(), ydot.data());
  sys->reset_timings();
  int repeats = c.repeats;
  if (repeats <= 0) {
    const auto t0 = std::chrono::steady_clock::now();
    sys->evaluate(0.0, y.data(), ydot.data());
    const double one = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    repeats = std::clamp(static_cast<int>(1.0 / std::max(one, 1e-9)), 5, 200);
    sys->reset_timings();
  }
  std::vector<double> times;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    sys->evaluate(0.0, y.data(), ydot.data());
    times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  std::nth_element(times.begin(), times.begin() + times.size() / 2, times.end());
  RhsResult r;
  r.config = c;
  r.particles = n;
  r.repeats = repeats;
  r.mean_neighbours = double(pairs) / double(n);
  r.median_seconds = times[times.size() / 2];
  r.ns_per_particle = 1e9 * r.median_seconds / double(n);
  r.pairs_per_second = double(pairs) / r.median_seconds;
  const RhsTimings prof = sys->timings();
  r.build_fraction = prof.build_seconds / prof.total_seconds;
  r.pair_fraction = prof.pair_seconds / prof.total_seconds;
  r.scatter_fraction = prof.scatter_seconds / prof.total_seconds;
  const std::size_t peak = peak_rss_bytes();
  r.peak_rss_per_particle = double(peak > rss0 ? peak - rss0 : 0) / double(n);
  return r;
}

std::string csv_header() {
  return "label,dimension,kernel,particles,threads,viscosity,periodic,external,h_factor,mean_neighbours,median_s,"
         "ns_per_particle,pairs_per_s,pairs_per_s_per_core,build_fraction,pair_fraction,scatter_fraction,"
         "peak_rss_bytes_per_particle,relative_to_lean,repeats,isa,scheme";
}

std::string csv_row(const RhsResult& r) {
  std::ostringstream o;
  o << r.config.label << ',' << r.config.dimension << ',' << kernel_info(r.config.kernel).name << ',' << r.particles
    << ',' << r.config.threads << ',' << r.config.viscosity << ',' << r.config.periodic << ',' << r.config.external
    << ',' << r.config.h_factor << ',' << r.mean_neighbours << ',' << r.median_seconds << ',' << r.ns_per_particle << ','
    << r.pairs_per_second << ',' << r.pairs_per_second / r.config.threads << ',' << r.build_fraction << ','
    << r.pair_fraction << ',' << r.scatter_fraction << ',' << r.peak_rss_per_particle << ',' << r.relative_to_lean << ','
    << r.repeats << ',' << hydro::pair_loop_isa() << ',' << (r.config.modern ? "modern" : "paper");
  return o.str();
}

std::string json(const std::vector<RhsResult>& rs) {
  std::ostringstream o;
  o << "[\n";
  for (std::size_t i = 0; i < rs.size(); ++i) {
    const auto& r = rs[i];
    o << "  {\"label\": \"" << r.config.label << "\", \"dimension\": " << r.config.dimension << ", \"kernel\": \""
      << kernel_info(r.config.kernel).name << "\", \"particles\": " << r.particles
      << ", \"threads\": " << r.config.threads << ", \"viscosity\": " << (r.config.viscosity ? "true" : "false")
      << ", \"periodic\": " << (r.config.periodic ? "true" : "false")
      << ", \"external\": " << (r.config.external ? "true" : "false") << ", \"h_factor\": " << r.config.h_factor
      << ", \"mean_neighbours\": " << r.mean_neighbours << ", \"median_s\": " << r.median_seconds
      << ", \"ns_per_particle\": " << r.ns_per_particle << ", \"pairs_per_s\": " << r.pairs_per_second
      << ", \"pairs_per_s_per_core\": " << r.pairs_per_second / r.config.threads
      << ", \"build_fraction\": " << r.build_fraction << ", \"pair_fraction\": " << r.pair_fraction
      << ", \"scatter_fraction\": " << r.scatter_fraction
      << ", \"peak_rss_bytes_per_particle\": " << r.peak_rss_per_particle
      << ", \"relative_to_lean\": " << r.relative_to_lean
      << ", \"repeats\": " << r.repeats << ", \"isa\": \"" << hydro::pair_loop_isa() << "\", \"scheme\": \""
      << (r.config.modern ? "modern" : "paper") << "\"}" << (i + 1 < rs.size() ? "," : "") << "\n";
  }
  o << "]\n";
  return o.str();
}

}  // namespace sphark::bench
