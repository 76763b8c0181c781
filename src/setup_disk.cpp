// The [disk] set-up of SPEC §2.5 (setup.hpp, make_disk): a 2D gas disk of density
// ρ(r) = ρ0 / cosh(r/L) (28) out to r = R, in rotational equilibrium
// v_φ² = r dΦ/dr + (r/ρ) dp/dr in the external potential of the case (27).
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <numbers>
#include <numeric>
#include <string>

#include "sphark/kernels/kernels.hpp"
#include "sphark/neighbours/cell_list.hpp"
#include "sphark/setup.hpp"

namespace sphark {
namespace {

constexpr double two_pi = 2.0 * std::numbers::pi;

// The profile (28) and two running integrals on a fine radial table, by the trapezoid rule:
//   mass(r)  = 2π ∫_0^r ρ(s) s ds            (enclosed mass)
//   rings(r) = ∫_0^r ds / Δ(s),  Δ = sqrt(m/ρ)  (number of rings of local spacing Δ inside r)
struct DiskProfile {
  const Disk& disk;
  static constexpr int intervals = 200000;  // relative quadrature error ~1e-11
  std::vector<double> mass_table, rings_table;

  explicit DiskProfile(const Disk& d) : disk(d) {
    mass_table.assign(intervals + 1, 0.0);
    const double dr = d.radius / intervals;
    for (int k = 1; k <= intervals; ++k) {
      const double r0 = (k - 1) * dr, r1 = k * dr;
      mass_table[k] = mass_table[k - 1] + 0.5 * dr * two_pi * (density(r0) * r0 + density(r1) * r1);
    }
  }
  double density(double r) const { return disk.rho0 / std::cosh(r / disk.scale); }  // (28)
  // (1/ρ) dp/dr of the continuum profile.
  double pressure_gradient_over_density(double r, double gamma) const {
    const double dlnrho = -std::tanh(r / disk.scale) / disk.scale;
    if (disk.initial_pressure == DiskPressure::isothermal) return disk.sound_speed * disk.sound_speed * dlnrho;
    return disk.K * gamma * std::pow(density(r), gamma - 1.0) * dlnrho;
  }
  double pressure(double rho, double gamma) const {
    return disk.initial_pressure == DiskPressure::isothermal ? disk.sound_speed * disk.sound_speed * rho : disk.K * std::pow(rho, gamma);
  }
  double total_mass() const { return mass_table.back(); }
  void tabulate_rings(double m) {
    rings_table.assign(intervals + 1, 0.0);
    const double dr = disk.radius / intervals;
    for (int k = 1; k <= intervals; ++k)
      rings_table[k] = rings_table[k - 1] + 0.5 * dr * (std::sqrt(density((k - 1) * dr) / m) + std::sqrt(density(k * dr) / m));
  }
  // The radius at which a monotone table reaches `value` (linear interpolation).
  double invert(const std::vector<double>& table, double value) const {
    if (value <= table.front()) return 0.0;
    if (value >= table.back()) return disk.radius;
    const auto it = std::upper_bound(table.begin(), table.end(), value);
    const auto k = static_cast<double>(it - table.begin());
    const double lo = *(it - 1), hi = *it;
    return (k - 1.0 + (value - lo) / (hi - lo)) * disk.radius / intervals;
  }
  double at(const std::vector<double>& table, double r) const {
    const double x = std::clamp(r / disk.radius, 0.0, 1.0) * intervals;
    const int k = std::min(static_cast<int>(x), intervals - 1);
    return table[k] + (x - k) * (table[k + 1] - table[k]);
  }
};

struct Ring {
  double radius;
  std::size_t count;
};

// Equal-mass rings (setup.hpp): a centre particle, then K rings whose edges are equally spaced
// in the ring coordinate rings(r) and whose particle counts are the annulus masses / m, rounded
// by largest remainder to add up to N − 1; edges are then moved to enclose exactly those masses.
std::vector<Ring> place_rings(DiskProfile& prof, std::size_t n, double m) {
  std::vector<Ring> rings{{0.0, 1}};
  const double r0 = prof.invert(prof.mass_table, m);  // edge of the centre particle's cell
  prof.tabulate_rings(m);
  const double k0 = prof.at(prof.rings_table, r0), k_edge = prof.rings_table.back();
  const auto count = static_cast<std::size_t>(std::max(1.0, std::round(k_edge - k0)));
  std::vector<double> exact(count);
  double prev = prof.at(prof.mass_table, r0);
  for (std::size_t j = 0; j < count; ++j) {
    const double edge = prof.invert(prof.rings_table, k0 + (k_edge - k0) * static_cast<double>(j + 1) / static_cast<double>(count));
    const double next = j + 1 == count ? prof.total_mass() : prof.at(prof.mass_table, edge);
    exact[j] = (next - prev) / m;
    prev = next;
  }
  std::vector<std::size_t> counts(count);
  std::size_t assigned = 0;
  for (std::size_t j = 0; j < count; ++j) assigned += counts[j] = static_cast<std::size_t>(std::floor(exact[j]));
  std::vector<std::size_t> idx(count);
  std::iota(idx.begin(), idx.end(), 0);
  std::stable_sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) {
    return exact[a] - std::floor(exact[a]) > exact[b] - std::floor(exact[b]);
  });
  for (std::size_t k = 0; assigned < n - 1; ++k, ++assigned) ++counts[idx[k % count]];
  double inner = m;  // enclosed mass at the inner edge of ring j
  for (std::size_t j = 0; j < count; ++j) {
    if (counts[j] == 0) continue;
    const double ring_mass = static_cast<double>(counts[j]) * m;
    rings.push_back({prof.invert(prof.mass_table, inner + 0.5 * ring_mass), counts[j]});  // mass midpoint
    inner += ring_mass;
  }
  return rings;
}

std::string num(double v) { return setup_message_number(v); }

}  // namespace

SetupPlan plan_disk(const Scene& scene) {
  if (!scene.disk) throw CaseError("make_disk: the case has no [disk]");
  if (scene.dimension != 2) throw CaseError("a [disk] needs dimension = 2");
  const Disk& disk = *scene.disk;
  const std::size_t n = scene.particle_count;
  if (n < 8) throw CaseError("particles.count = " + std::to_string(n) + ": a [disk] needs at least 8 particles");
  const std::string shape = "disk.rho0 = " + num(disk.rho0) + ", disk.scale = " + num(disk.scale) + ", disk.radius = " + num(disk.radius);
  const DiskProfile prof(disk);
  SetupPlan plan;
  plan.particles = n;
  // The same m and spacing as make_disk computes (same operations).
  const double total = prof.total_mass();
  if (!(total > 0.0) || !std::isfinite(total))
    throw CaseError(shape + ": the disk's mass M(R) = " + num(total) + " is not a positive finite number");
  plan.mass = total / static_cast<double>(n);
  if (!(plan.mass > 0.0))
    throw CaseError("particles.count = " + num(static_cast<double>(n)) + ": the particle mass M/N = " + num(plan.mass) +
                    " underflows to 0");
  const double edge = prof.density(disk.radius);
  if (!(edge > 0.0))
    throw CaseError("disk.radius = " + num(disk.radius) + ": the density at the edge, disk.rho0 / cosh(R/L) = " +
                    num(edge) + ", underflows (R/L = " + num(disk.radius / disk.scale) + "; it must stay below ~700)");
  plan.spacing = std::sqrt(plan.mass / edge);
  // The smallest spacing, at the centre, against the resolution of positions near the disk.
  const double centre_spacing = std::sqrt(plan.mass / disk.rho0);
  plan.spacing_min = centre_spacing;
  const double scale = std::max(std::abs(disk.centre[0]), std::abs(disk.centre[1])) + disk.radius;
  if (!std::isfinite(plan.spacing) || !(centre_spacing > 1024.0 * DBL_EPSILON * scale))
    throw CaseError(shape + ": the spacing sqrt(m/rho) runs from " + num(centre_spacing) + " at the centre to " +
                    num(plan.spacing) + " at the edge, which double-precision positions near " + num(scale) +
                    " do not resolve; change particles.count or the disk");
  // c_max from below: the centre particle's summation density is within a few % of rho0 (half
  // of it is a safe floor); c grows with ρ for the polytropic profile and not at all for the
  // isothermal one.
  const double rho_c = 0.5 * disk.rho0;
  plan.sound_speed = scene.eos().sound_speed_of(rho_c, prof.pressure(rho_c, scene.gamma));
  return plan;
}

InitialConditions make_disk(const Scene& scene) {
  const SetupPlan plan = plan_setup(scene);  // every derived quantity checked first
  const Disk& disk = *scene.disk;
  const std::size_t n = plan.particles;
  const double gamma = scene.gamma;

  DiskProfile prof(disk);
  const double m = prof.total_mass() / static_cast<double>(n);
  const std::vector<Ring> rings = place_rings(prof, n, m);

  // Constant h from the spacing at the edge, sqrt(m/ρ(R)): every particle has at least the
  // nominal neighbour count (the centre has cosh(R/L) times as many).
  InitialConditions ic;
  ic.spacing = std::sqrt(m / prof.density(disk.radius));
  const double h = scene.h_factor * ic.spacing;
  ic.parameters = physics_parameters(scene, h);

  std::vector<double> pos, ring_radius;
  std::vector<std::size_t> ring_of;
  pos.reserve(2 * n);
  for (std::size_t j = 0; j < rings.size(); ++j) {
    // Alternate rings turned by half a spacing, so neighbouring rings do not line up radially.
    const double phase = 0.5 * static_cast<double>(j % 2);
    for (std::size_t i = 0; i < rings[j].count; ++i) {
      const double phi = two_pi * (static_cast<double>(i) + phase) / static_cast<double>(rings[j].count);
      pos.push_back(disk.centre[0] + rings[j].radius * std::cos(phi));
      pos.push_back(disk.centre[1] + rings[j].radius * std::sin(phi));
      ring_of.push_back(j);
    }
  }
  ic.constants.mass.assign(n, m);
  ic.constants.id.resize(n);
  std::iota(ic.constants.id.begin(), ic.constants.id.end(), std::int64_t{0});

  // ρ_i: the SPH summation density Σ_j m W_ij of the placed particles. With h constant the
  // continuity equation (7) is exactly its time derivative, so ρ_i stays the summation density.
  std::vector<double> rho(n, 0.0), ene(n);
  {
    CellList<2> cl;
    const AnyKernel<2> w(scene.kernel, h);
    const double support = w.support_radius();
    cl.configure({false, false}, {0.0, 0.0}, {0.0, 0.0}, support);
    cl.build(pos.data(), n);
    for_each_pair(cl, support, [&](std::size_t i, std::size_t, double r2) { rho[i] += m * w.value(std::sqrt(r2)); });
  }
  const EquationOfState eos = scene.eos();
  for (std::size_t i = 0; i < n; ++i) ene[i] = eos.energy(rho[i], prof.pressure(rho[i], gamma));  // (10)

  // Velocities. The radial force on each ring is measured, not assumed: one Rhs evaluation at
  // rest gives the SPH pressure acceleration (9) of every particle, averaged over its ring;
  // v_φ² = −r (⟨a_r⟩_pressure + ⟨a_r⟩_external). So the ring lattice, the smoothing and the
  // summation density the particles actually have are all in the balance, and the disk starts
  // without a radial kick. Rings whose kernel reaches past the edge (r > R − 2h) feel the
  // expansion into vacuum, which no rotation can balance: they take the continuum (r/ρ) dp/dr.
  const StateLayout layout{2, n, 0};
  std::vector<double> y(layout.size(), 0.0), ydot(layout.size(), 0.0);
  const StateView state(y.data(), layout);
  const ConstStateView rates(ydot.data(), layout);
  std::copy(pos.begin(), pos.end(), state.positions().begin());
  std::copy(rho.begin(), rho.end(), state.densities().begin());
  std::copy(ene.begin(), ene.end(), state.energies().begin());
  {
    PhysicsParameters gas_only = ic.parameters;
    gas_only.external = ExternalForce{};
    auto sys = make_system(gas_only, ic.constants);
    if (sys->evaluate(0.0, y.data(), ydot.data()) != 0)
      throw CaseError("the [disk] set-up produced a state the equations refuse" +
                      (sys->failure() ? ": " + sys->failure()->reason : std::string()));
  }
  std::vector<double> a_pressure(rings.size(), 0.0), a_external(rings.size(), 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = pos[2 * i] - disk.centre[0], dy = pos[2 * i + 1] - disk.centre[1];
    const double r = std::hypot(dx, dy);
    if (r == 0.0) continue;
    const double* a = rates.velocity(i);
    double ext[2] = {0.0, 0.0};
    scene.external.add<2>(&pos[2 * i], ext);
    a_pressure[ring_of[i]] += (a[0] * dx + a[1] * dy) / r;
    a_external[ring_of[i]] += (ext[0] * dx + ext[1] * dy) / r;
  }
  std::vector<double> v_phi(rings.size(), 0.0);
  for (std::size_t j = 1; j < rings.size(); ++j) {
    const double r = rings[j].radius, cnt = static_cast<double>(rings[j].count);
    const double ap = r > disk.radius - ic.parameters.support_radius() ? -prof.pressure_gradient_over_density(r, gamma)
                                                                     : a_pressure[j] / cnt;
    v_phi[j] = std::sqrt(std::max(0.0, -r * (ap + a_external[j] / cnt)));
  }
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = pos[2 * i] - disk.centre[0], dy = pos[2 * i + 1] - disk.centre[1];
    const double r = std::hypot(dx, dy);
    if (r == 0.0) continue;
    state.u(i, 0) = -v_phi[ring_of[i]] * dy / r;  // counter-clockwise
    state.u(i, 1) = v_phi[ring_of[i]] * dx / r;
  }
  ic.state = std::move(y);
  return ic;
}

}  // namespace sphark
