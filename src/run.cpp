#include "sphark/run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iomanip>
#include <ostream>
#include <sstream>

#include <sys/resource.h>

#include "sphark/boundary/registry.hpp"
#include "sphark/config.hpp"
#include "sphark/io/hdf5_output.hpp"
#include "sphark/setup.hpp"
#include "parallel/domain.hpp"
#include "parallel/every_rank.hpp"

namespace sphark {
namespace {

using Clock = std::chrono::steady_clock;


// Gas particles beyond the line of a wall side (SPEC §2.1–2.2: there should be none).
std::size_t beyond_walls(const Scene& scene, const SphSystem& sys, std::span<const double> y) {
  const ConstStateView v(y.data(), sys.layout());
  const int D = v.dimension();
  std::size_t count = 0;
  for (std::size_t i = 0; i < v.count(); ++i) {
    if (!sys.is_gas(i)) continue;
    bool out = false;
    for (int a = 0; a < D; ++a) {
      const double x = v.x(i, a);
      for (int side = 0; side < 2; ++side) {
        if (!boundary_info(scene.boundary[a][side]).wall) continue;
        out = out || (side == 0 ? x < scene.domain_min[a] : x > scene.domain_max[a]);
      }
    }
    count += out;
  }
  return count;
}

// "x_min", "y_max": the name of a side (the boundary group's sides/NAME).
std::string side_name(int axis, int side) { return std::string(1, "xyz"[axis]) + (side == 0 ? "_min" : "_max"); }

bool has_walls(const Scene& scene) {
  for (int a = 0; a < scene.dimension; ++a)
    for (int side = 0; side < 2; ++side)
      if (boundary_info(scene.boundary[a][side]).wall) return true;
  return false;
}

std::string format_duration(double s) {
  std::ostringstream o;
  if (s < 60) o << std::fixed << std::setprecision(1) << s << " s";
  else if (s < 3600) o << int(s / 60) << " min " << int(std::fmod(s, 60)) << " s";
  else o << int(s / 3600) << " h " << int(std::fmod(s, 3600) / 60) << " min";
  return o.str();
}

// Thrown by the observers when RunOptions::interrupt asks the run to stop; before_first_step:
// nothing of this run has been written yet.
struct Interrupted {
  int signal;
  bool before_first_step;
};

// The observers of `sphark run`: snapshots at the output times (and at the start), a
// diagnostics row, the wall check and the stop request after every step, the verbose line and
// the progress line.
class RunObservers final : public Observer {
 public:
  // out: the one file, every rank's writer in a decomposed run (each writes its rows).
  RunObservers(io::SnapshotWriter* out, const RunOptions& opt, RunSummary& summary, std::ostream* log,
               Clock::time_point wall0)
      : out_(out), opt_(opt), summary_(summary), log_(log), wall0_(wall0), last_progress_(Clock::now()) {}

  void at_start(const Simulation& sim) override {
    if (const int sig = interrupt_requested(sim)) throw Interrupted{sig, true};
    if (sim.scene().output.initial_snapshot) snapshot(sim);
  }

  // RunOptions::interrupt, the largest over the ranks (collective when decomposed).
  int interrupt_requested(const Simulation& sim) const {
    const int local = opt_.interrupt ? opt_.interrupt->load(std::memory_order_relaxed) : 0;
    return sim.communicator().size() > 1 ? static_cast<int>(sim.communicator().max(static_cast<double>(local))) : local;
  }

  // The state as one snapshot; a decomposed run's written by every rank, each its rows in the
  // serial run's particle order. Collective.
  void snapshot(const Simulation& sim) {
    const auto t0 = Clock::now();
    parallel::on_every_rank(sim.communicator(),
                            [&] { write_state_snapshot(*out_, sim.system(), sim.state(), sim.time(), sim.step()); });
    ++summary_.snapshots;
    summary_.output_seconds += std::chrono::duration<double>(Clock::now() - t0).count();
  }

  void after_step(const Simulation& sim) override {
    if (summary_.has_walls) {
      // Every rank's gas (a sum over ranks when decomposed).
      const auto beyond = static_cast<std::size_t>(
          sim.communicator().sum(static_cast<long long>(beyond_walls(sim.scene(), sim.system(), sim.state()))));
      summary_.beyond_walls_max = std::max(summary_.beyond_walls_max, beyond);
      summary_.beyond_walls_particle_steps += static_cast<long>(beyond);
    }
    const Totals tot = sim.totals();
    out_->append_diagnostics({sim.time(), sim.integrator().last_step(), sim.step(), sim.rhs_evaluations(), tot.mass,
                              tot.momentum, tot.energy});
    if (log_ && opt_.verbosity == Verbosity::verbose)
      *log_ << "step " << sim.step() << " t = " << sim.time() << " dt = " << sim.integrator().last_step() << "\n";
    // The live line (a terminal), redrawn every 0.5 s; or a line of its own every
    // progress_every seconds (a log file).
    const bool live = opt_.progress;
    const bool lines = !live && opt_.verbosity == Verbosity::normal && opt_.progress_every > 0.0;
    if (log_ && (live || lines) &&
        Clock::now() - last_progress_ > std::chrono::duration<double>(live ? 0.5 : opt_.progress_every)) {
      last_progress_ = Clock::now();
      const double elapsed = std::chrono::duration<double>(last_progress_ - wall0_).count();
      const double t_end = sim.scene().end_time();
      const double frac = (sim.time() - sim.start_time()) / (t_end - sim.start_time());
      *log_ << (live ? "\r  " : "sphark: ") << "t = " << std::setprecision(4) << sim.time() << " / " << t_end
            << "  step " << sim.step() << "  dt = " << std::setprecision(3) << sim.integrator().last_step()
            << "  n = " << summary_.particles << (live ? "" : "  elapsed " + format_duration(elapsed))
            << "  left ~" << format_duration(frac > 0 ? elapsed * (1 - frac) / frac : 0.0);
      if (live) *log_ << "    " << std::flush;
      else *log_ << "\n";
    }
    // A stop request is honoured between steps: the state is then a complete step's.
    if (const int sig = interrupt_requested(sim)) throw Interrupted{sig, false};
  }

  void at_output(const Simulation& sim, std::size_t) override { snapshot(sim); }

 private:
  io::SnapshotWriter* out_;
  const RunOptions& opt_;
  RunSummary& summary_;
  std::ostream* log_;
  Clock::time_point wall0_, last_progress_;
};

// Physics of two set-ups that must agree for a restart to be a continuation; "" if they do.
std::string physics_difference(const Scene& a, const InitialConditions& x, const Scene& b, const InitialConditions& y) {
  const auto& p = x.parameters;
  const auto& q = y.parameters;
  std::string d;
  const auto check = [&](bool same, const char* what) {
    if (!same) d += std::string(d.empty() ? "" : ", ") + what;
  };
  check(a.dimension == b.dimension, "dimension");
  check(p.eos.gamma == q.eos.gamma, "gamma");
  check(p.eos.kind == q.eos.kind && p.eos.sound_speed == q.eos.sound_speed, "equation of state");
  check(p.kernel == q.kernel, "kernel");
  check(p.h == q.h, "smoothing length (particles.h_factor, count, regions)");
  check(p.viscosity.enabled == q.viscosity.enabled && p.viscosity.alpha == q.viscosity.alpha &&
            p.viscosity.beta == q.viscosity.beta && p.viscosity.epsilon == q.viscosity.epsilon,
        "viscosity");
  check(p.scheme.adaptive_h == q.scheme.adaptive_h && p.scheme.conductivity == q.scheme.conductivity &&
            p.scheme.conductivity_signal == q.scheme.conductivity_signal &&
            p.scheme.conductivity_threshold == q.scheme.conductivity_threshold &&
            p.scheme.viscosity_switch == q.scheme.viscosity_switch && p.scheme.alpha_min == q.scheme.alpha_min &&
            p.scheme.decay == q.scheme.decay && p.scheme.balsara == q.scheme.balsara,
        "scheme (sph.scheme and its parts)");
  check(p.wraps == q.wraps && a.boundary == b.boundary, "boundary");
  check(p.domain_min == q.domain_min && p.domain_max == q.domain_max, "domain");
  check(p.external.uniform_enabled == q.external.uniform_enabled && p.external.uniform == q.external.uniform &&
            p.external.halo_enabled == q.external.halo_enabled,
        "external force");
  check(x.constants.id == y.constants.id && x.constants.mass == y.constants.mass, "particles (ids, masses)");
  return d;
}

}  // namespace

// Writes the state y at time t as one snapshot; periodic coordinates are wrapped into the domain.
// A system with boundaries, or with an axis the search wraps across, adds the group `boundary`
// (docs/output.md): the rest of its state, so that a restart continues it bitwise.
// Decomposed: every rank writes the rows of its key block (SphSystem::output_block) into the
// one file, collectively (the writer is every rank's, on the system's communicator).
void write_state_snapshot(io::SnapshotWriter& out, const SphSystem& sys, std::span<const double> y, double t,
                          long step) {
  const parallel::Domain* domain = sys.domain();
  const SphSystem::OutputBlock block = domain ? sys.output_block(y) : SphSystem::OutputBlock{};
  const ConstStateView v(domain ? block.state.data() : y.data(),
                         domain ? StateLayout{sys.layout().dimension, block.set.constants.mass.size(), block.walls}
                                : sys.layout());
  const ParticleConstants& constants = domain ? block.set.constants : sys.particles();
  const auto& p = sys.parameters();
  const int D = v.dimension();
  const bool wraps = std::find(p.wraps.begin(), p.wraps.begin() + D, true) != p.wraps.begin() + D;  // a periodic axis
  const bool with_boundary = sys.has_boundaries() || wraps;
  io::BoundarySnapshot bs;
  ParticleSet own_set;  // the particle set: the block's, or this system's
  if (with_boundary && !domain) own_set = sys.particle_set();
  const ParticleSet& set = domain ? block.set : own_set;
  // Gas particles only (boundary particles are machinery, not part of the solution).
  std::vector<std::size_t> gas;
  gas.reserve(v.count());
  for (std::size_t i = 0; i < v.count(); ++i) {
    if (domain ? set.kinds.empty() || set.kinds[i] == ParticleKind::gas : sys.is_gas(i)) {
      gas.push_back(i);
      continue;
    }
    // An inflow or buffer particle: as it is in the state, and where (its key).
    const auto& s = set.sides[static_cast<std::size_t>(set.owners[i])];
    bs.index.push_back(static_cast<std::int64_t>(block.first_key + i));
    for (int d = 0; d < D; ++d) {
      bs.position.push_back(v.x(i, d));
      bs.velocity.push_back(v.u(i, d));
    }
    bs.density.push_back(v.rho(i));
    bs.internal_energy.push_back(v.e(i));
    bs.mass.push_back(set.constants.mass[i]);
    bs.id.push_back(set.constants.id[i]);
    bs.kind.push_back(static_cast<std::int32_t>(set.kinds[i]));
    bs.owner.push_back(2 * s.axis + s.side);
  }
  // This rank's first row of the gas datasets: the gas of the blocks before its own.
  std::size_t first_row = 0;
  if (domain) {
    const double mine = static_cast<double>(gas.size());
    const std::vector<double> counts = domain->all_gather(std::span<const double>(&mine, 1));
    for (int q = 0; q < domain->communicator().rank(); ++q) first_row += static_cast<std::size_t>(counts[q]);
  }
  const std::size_t n = gas.size();
  // All gas (no inflow or buffer particle in the state): the state's blocks are the datasets'
  // rows as they are (particle-major positions and velocities), read in place; the positions
  // are copied only to be wrapped. Nothing else is copied: a snapshot of 10⁶ particles
  // assembled 88 MB of copies (0.2 s, most of it first touches of fresh pages) before.
  const bool all_gas = n == v.count();
  const bool copy_position = !all_gas || wraps;
  std::vector<double> pos(copy_position ? D * n : 0), vel(all_gas ? 0 : D * n), rho(all_gas ? 0 : n),
      ene(all_gas ? 0 : n), mass(all_gas ? 0 : n), pressure(n);
  std::vector<std::int64_t> id(all_gas ? 0 : n);
  // The modern scheme's h_i = η (m_i/ρ_i)^{1/D} (adaptive h) and α_i (the switch: state).
  const bool adaptive = p.scheme.adaptive_h, switched = v.alpha_count() > 0;
  std::vector<double> hs(adaptive ? n : 0), alphas(switched ? n : 0);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = gas[k];
    if (adaptive) hs[k] = p.eta * std::pow(constants.mass[i] / v.rho(i), 1.0 / D);
    if (switched) alphas[k] = v.alpha(i);
    pressure[k] = sys.pressure(v.rho(i), v.e(i));
    if (copy_position) {
      bool wrapped = false;
      for (int d = 0; d < D; ++d) {
        double x = v.x(i, d);
        if (p.wraps[d]) {
          const double L = p.domain_max[d] - p.domain_min[d];
          x -= L * std::floor((x - p.domain_min[d]) / L);
        }
        wrapped = wrapped || x != v.x(i, d);
        pos[k * D + d] = x;
      }
      // The wrapped position is the same point, not the same bits: the pair sums of a restart
      // from it would round differently. The state's own is kept for those that moved.
      if (with_boundary && wrapped) {
        bs.unwrapped_index.push_back(static_cast<std::int64_t>(first_row + k));
        for (int d = 0; d < D; ++d) bs.unwrapped_position.push_back(v.x(i, d));
      }
    }
    if (all_gas) continue;
    for (int d = 0; d < D; ++d) vel[k * D + d] = v.u(i, d);
    rho[k] = v.rho(i);
    ene[k] = v.e(i);
    mass[k] = constants.mass[i];
    id[k] = constants.id[i];
  }
  io::SnapshotData s;
  s.dimension = D;
  s.time = t;
  s.step = step;
  s.n = n;
  s.position = copy_position ? std::span<const double>(pos) : v.positions().first(D * n);
  s.velocity = all_gas ? v.velocities().first(D * n) : std::span<const double>(vel);
  s.density = all_gas ? v.densities().first(n) : std::span<const double>(rho);
  s.internal_energy = all_gas ? v.energies().first(n) : std::span<const double>(ene);
  s.pressure = pressure;
  s.mass = all_gas ? std::span<const double>(constants.mass).first(n) : std::span<const double>(mass);
  s.id = all_gas ? std::span<const std::int64_t>(constants.id).first(n) : std::span<const std::int64_t>(id);
  s.smoothing_length = hs;
  s.alpha = alphas;
  if (with_boundary) {
    const Halo& halo = sys.halo();  // every wall on every rank; written with their ρ and E (rank 0's)
    for (std::size_t k = 0; k < halo.size() && v.wall_count() > 0; ++k)
      if (halo.kind[k] == ParticleKind::morris) bs.wall_id.push_back(halo.id[k]);
    bs.wall_density.assign(v.wall_densities().begin(), v.wall_densities().end());
    bs.wall_internal_energy.assign(v.wall_energies().begin(), v.wall_energies().end());
    // Without boundaries no particle is ever created: the next id follows the gas's (every rank's).
    const double next_gas_id = s.id.empty() ? 0.0 : static_cast<double>(*std::max_element(s.id.begin(), s.id.end()) + 1);
    bs.next_id = sys.has_boundaries() ? set.next_id
                 : domain             ? static_cast<std::int64_t>(domain->communicator().max(next_gas_id))
                                      : static_cast<std::int64_t>(next_gas_id);
    for (const auto& side : set.sides)
      bs.sides.push_back({side_name(side.axis, side.side), std::string(boundary_info(side.kind).name), side.axis,
                          side.side, side.saved});
    if (domain) {  // attributes: rank 0's values on every rank (a collective write takes one value)
      std::vector<double> shared{static_cast<double>(bs.next_id)};
      for (const auto& side : bs.sides)
        for (const auto& [name, value] : side.values) shared.push_back(value);
      domain->communicator().broadcast(shared);
      bs.next_id = static_cast<std::int64_t>(shared[0]);
      std::size_t r = 1;
      for (auto& side : bs.sides)
        for (auto& [name, value] : side.values) value = shared[r++];
    }
    s.boundary = &bs;
  }
  out.write_snapshot(s);
}

namespace {

// A restart point that is not a state of the case (a corrupt or foreign file): CaseError
// naming the file, the snapshot and the dataset, with what was found and what is allowed.
class RestartCheck {
 public:
  RestartCheck(const std::string& file, std::size_t index)
      : head_("--restart " + file + ": snapshot " + std::to_string(index) + ", "), group_(snapshot_path(index)) {}
  [[noreturn]] void fail(const std::string& what, const std::string& problem) const {
    throw CaseError(head_ + (what.empty() ? group_ : group_ + "/" + what) + ": " + problem);
  }
  // Every value finite and, by `sign`, any (0), > 0 (1) or >= 0 (−1); `ids` name the particle
  // of a bad value (per particle, `per` values each).
  void values(const std::string& what, const std::vector<double>& v, std::span<const std::int64_t> ids,
              std::size_t per, int sign) const {
    for (std::size_t j = 0; j < v.size(); ++j) {
      const double x = v[j];
      const bool ok = std::isfinite(x) && (sign == 0 || (sign > 0 ? x > 0.0 : x >= 0.0));
      if (ok) continue;
      const std::size_t i = j / per;
      const std::string who = i < ids.size() ? "particle id " + std::to_string(ids[i]) : "entry " + std::to_string(i);
      fail(what, who + " has " + number(x) + ", allowed: finite" + (sign > 0 ? " and > 0" : sign < 0 ? " and >= 0" : ""));
    }
  }
  static std::string number(double x) {
    std::ostringstream o;
    o << std::setprecision(10) << x;
    return o.str();
  }

 private:
  static std::string snapshot_path(std::size_t index) {
    std::ostringstream o;
    o << "/snapshots/" << std::setw(6) << std::setfill('0') << index;
    return o.str();
  }
  std::string head_, group_;
};

// The fields of a snapshot's gas (and its boundary group) a state is made of: finite, ρ > 0,
// E >= 0, m > 0 — the state check of the Rhs would refuse anything else at the first step, or
// a NaN time would run on with NaN times (it did: exit 0).
void check_restart_values(const RestartCheck& c, const io::Snapshot& s, const Scene& scene) {
  const double t_end = scene.end_time();
  if (!std::isfinite(s.time) || s.time < 0.0 || s.time > t_end)
    c.fail("", "attribute time = " + RestartCheck::number(s.time) + ", allowed: finite, 0 .. " +
                   RestartCheck::number(t_end) + " (the case's output times)");
  if (s.step < 0) c.fail("", "attribute step = " + std::to_string(s.step) + ", allowed: >= 0");
  const std::size_t D = static_cast<std::size_t>(scene.dimension);
  c.values("position", s.position, s.id, D, 0);
  c.values("velocity", s.velocity, s.id, D, 0);
  c.values("density", s.density, s.id, 1, 1);
  c.values("internal_energy", s.internal_energy, s.id, 1, -1);
  c.values("mass", s.mass, s.id, 1, 1);
  c.values("alpha", s.alpha, s.id, 1, -1);  // (the viscosity switch's; empty without it)
  if (!s.boundary) return;
  const io::BoundarySnapshot& b = *s.boundary;
  c.values("boundary/position", b.position, b.id, D, 0);
  c.values("boundary/velocity", b.velocity, b.id, D, 0);
  c.values("boundary/density", b.density, b.id, 1, 1);
  c.values("boundary/internal_energy", b.internal_energy, b.id, 1, -1);
  c.values("boundary/mass", b.mass, b.id, 1, 1);
  c.values("boundary/wall_density", b.wall_density, b.wall_id, 1, 1);
  c.values("boundary/wall_internal_energy", b.wall_internal_energy, b.wall_id, 1, -1);
  c.values("boundary/unwrapped_position", b.unwrapped_position, {}, D, 0);
}

// The gas positions of the state: the snapshot's, those it wrapped replaced by the state's own
// (the boundary group's unwrapped_position), when it has the group.
std::vector<double> gas_positions(const RestartCheck& c, const io::Snapshot& s, int D) {
  std::vector<double> x = s.position;
  if (!s.boundary) return x;
  const io::BoundarySnapshot& b = *s.boundary;
  for (std::size_t j = 0; j < b.unwrapped_index.size(); ++j) {
    const std::int64_t k = b.unwrapped_index[j];
    if (k < 0 || static_cast<std::size_t>(k) >= s.size())
      c.fail("boundary/unwrapped_index", "entry " + std::to_string(j) + " is " + std::to_string(k) +
                                             ", allowed: >= 0 and below the snapshot's " + std::to_string(s.size()) +
                                             " gas particles");
    for (int d = 0; d < D; ++d) x[static_cast<std::size_t>(k) * D + d] = b.unwrapped_position[j * D + d];
  }
  return x;
}

// The state and particle set of a scene with boundaries from a snapshot with its boundary
// group, checked against the set-up's system `sys` (which it then holds).
void restore_boundary_state(const RestartCheck& c, const io::Snapshot& s, const Scene& scene, SphSystem& sys,
                            StartPoint& r) {
  if (!s.boundary)
    c.fail("boundary", "missing: a scene with walls or flow boundaries needs it (a file written before their "
                       "restart was supported cannot be continued)");
  const io::BoundarySnapshot& b = *s.boundary;
  const int D = scene.dimension;
  const ParticleSet setup = sys.particle_set();
  // Boundary sides: the case's, in its order.
  if (b.sides.size() != setup.sides.size())
    c.fail("boundary/sides", std::to_string(b.sides.size()) + " sides, the case has " +
                                 std::to_string(setup.sides.size()) + " with boundary particles or actions");
  ParticleSet set;
  set.sides = setup.sides;
  for (std::size_t k = 0; k < b.sides.size(); ++k) {
    const auto& f = b.sides[k];
    auto& mine = set.sides[k];
    const std::string name = side_name(mine.axis, mine.side);
    if (f.name != name || f.kind != boundary_info(mine.kind).name)
      c.fail("boundary/sides/" + f.name, "a " + f.kind + " side, the case has " + name + " = " +
                                             std::string(boundary_info(mine.kind).name));
    mine.saved = f.values;
  }
  // Morris walls: the case's particles, with the file's ρ and E.
  std::vector<std::int64_t> wall_ids;
  for (std::size_t k = 0; k < sys.halo().size(); ++k)
    if (sys.halo().kind[k] == ParticleKind::morris) wall_ids.push_back(sys.halo().id[k]);
  if (b.wall_id != wall_ids)
    c.fail("boundary/wall_id", std::to_string(b.wall_id.size()) +
                                   " Morris wall particles whose ids are not the case's " +
                                   std::to_string(wall_ids.size()));
  // The state's particle order: the boundary group's at their index, the gas in the others.
  const std::size_t m = b.id.size(), n = s.size() + m;
  std::vector<long> slot(n, -1);  // ≥ 0: entry of the boundary group; −1: the next gas particle
  for (std::size_t j = 0; j < m; ++j) {
    const std::int64_t i = b.index[j];
    if (i < 0 || static_cast<std::size_t>(i) >= n || (j > 0 && i <= b.index[j - 1]))
      c.fail("boundary/index", "entry " + std::to_string(j) + " is " + std::to_string(i) +
                                   ", allowed: increasing, 0 .. " + std::to_string(n - 1));
    slot[static_cast<std::size_t>(i)] = static_cast<long>(j);
  }
  r.state.assign(StateLayout{D, n, wall_ids.size()}.size(), 0.0);
  const StateView y(r.state.data(), StateLayout{D, n, wall_ids.size()});
  const std::vector<double> gas_x = gas_positions(c, s, D);
  std::vector<std::int64_t> ids;
  for (std::size_t i = 0, g = 0; i < n; ++i) {
    const bool gas = slot[i] < 0;
    const std::size_t j = gas ? g++ : static_cast<std::size_t>(slot[i]);
    const std::vector<double>& x = gas ? gas_x : b.position;
    const std::vector<double>& u = gas ? s.velocity : b.velocity;
    for (int d = 0; d < D; ++d) {
      y.x(i, d) = x[j * D + d];
      y.u(i, d) = u[j * D + d];
    }
    y.rho(i) = gas ? s.density[j] : b.density[j];
    y.e(i) = gas ? s.internal_energy[j] : b.internal_energy[j];
    set.constants.mass.push_back(gas ? s.mass[j] : b.mass[j]);
    set.constants.id.push_back(gas ? s.id[j] : b.id[j]);
    ids.push_back(set.constants.id.back());
    if (gas) {
      set.kinds.push_back(ParticleKind::gas);
      set.owners.push_back(-1);
      continue;
    }
    const std::int32_t kind = b.kind[j];
    if (kind != static_cast<std::int32_t>(ParticleKind::inflow) && kind != static_cast<std::int32_t>(ParticleKind::buffer))
      c.fail("boundary/kind", "particle id " + std::to_string(b.id[j]) + " has kind " + std::to_string(kind) +
                                  ", allowed: 1 (inflow), 2 (buffer)");
    set.kinds.push_back(static_cast<ParticleKind>(kind));
    int owner = -1;
    for (std::size_t k = 0; k < set.sides.size(); ++k)
      if (2 * set.sides[k].axis + set.sides[k].side == b.owner[j]) owner = static_cast<int>(k);
    if (owner < 0)
      c.fail("boundary/owner", "particle id " + std::to_string(b.id[j]) + " has owner " + std::to_string(b.owner[j]) +
                                   ", which is not a side of the case with boundary particles");
    set.owners.push_back(owner);
  }
  for (std::size_t w = 0; w < wall_ids.size(); ++w) {
    y.wall_rho(w) = b.wall_density[w];
    y.wall_e(w) = b.wall_internal_energy[w];
  }
  // Ids: each once, all below the next one; the walls' count as taken.
  ids.insert(ids.end(), wall_ids.begin(), wall_ids.end());
  std::sort(ids.begin(), ids.end());
  if (const auto dup = std::adjacent_find(ids.begin(), ids.end()); dup != ids.end())
    c.fail("id", "particle id " + std::to_string(*dup) + " occurs twice (gas, boundary group or walls)");
  if (!ids.empty() && b.next_id <= ids.back())
    c.fail("boundary", "attribute next_id = " + std::to_string(b.next_id) + ", allowed: > the largest id, " +
                           std::to_string(ids.back()));
  set.next_id = b.next_id;
  // Walls only (no particle comes or goes): the gas is the case's particles.
  if (!sys.has_particle_actions() && (set.constants.id != setup.constants.id || set.constants.mass != setup.constants.mass))
    c.fail("", "holds " + std::to_string(s.size()) + " gas and " + std::to_string(m) +
                   " boundary particles whose ids or masses are not those of the case's " +
                   std::to_string(setup.constants.id.size()));
  try {
    sys.restore_particle_set(set);
  } catch (const std::invalid_argument& e) {
    c.fail("boundary", e.what());
  }
  r.particles = std::move(set);
}

}  // namespace

StartPoint load_restart(const Scene& scene, const std::string& file, long k) {
  const std::string head = "--restart " + file + ": ";
  io::OutputFile out;
  try {
    out = io::read_output(file);
  } catch (const std::exception& e) {
    throw CaseError(head + e.what());
  }
  if (out.snapshots.empty()) throw CaseError(head + "the file has no snapshot");
  const long count = static_cast<long>(out.snapshots.size());
  const long index = k < 0 ? count + k : k;
  if (index < 0 || index >= count)
    throw CaseError(head + "--restart-snapshot " + std::to_string(k) + ": the file has " + std::to_string(count) +
                    " snapshots (0 .. " + std::to_string(count - 1) + ", or -1 .. -" + std::to_string(count) + ")");
  InitialConditions ic = make_initial_conditions(scene);
  const Scene stored = parse_scene(out.case_text, file + ":/case");
  const InitialConditions stored_ic = make_initial_conditions(stored);
  if (const std::string d = physics_difference(scene, ic, stored, stored_ic); !d.empty())
    throw CaseError(head + "the case differs from the one stored in the file in: " + d +
                    " (a restart must continue the same physics)");
  const io::Snapshot& s = out.snapshots[static_cast<std::size_t>(index)];
  const RestartCheck check(file, static_cast<std::size_t>(index));
  check_restart_values(check, s, scene);
  StartPoint r;
  std::unique_ptr<SphSystem> sys;
  try {
    sys = make_scene_system(scene, ic);
  } catch (const std::invalid_argument& e) {
    throw CaseError(scene.name + ": " + e.what());
  }
  if (sys->has_boundaries()) {
    restore_boundary_state(check, s, scene, *sys, r);
  } else {
    const std::size_t n = ic.constants.id.size();
    if (s.size() != n || s.id != ic.constants.id || s.mass != ic.constants.mass)
      check.fail("", "holds " + std::to_string(s.size()) + " particles whose ids or masses are not those of the case's " +
                         std::to_string(n));
    const StateLayout l = sys->layout();  // with the switch's α block, if any
    r.state.resize(l.size());
    const StateView y(r.state.data(), l);
    if (l.n_alpha) {
      if (s.alpha.size() != n)
        check.fail("alpha", "the viscosity switch's alpha is missing or has " + std::to_string(s.alpha.size()) +
                                " values, expected " + std::to_string(n) + " (the case has sph.viscosity_switch)");
      std::copy(s.alpha.begin(), s.alpha.end(), y.alphas().begin());
    }
    const std::vector<double> x = gas_positions(check, s, scene.dimension);
    std::copy(x.begin(), x.end(), y.positions().begin());
    std::copy(s.velocity.begin(), s.velocity.end(), y.velocities().begin());
    std::copy(s.density.begin(), s.density.end(), y.densities().begin());
    std::copy(s.internal_energy.begin(), s.internal_energy.end(), y.energies().begin());
  }
  r.time = s.time;
  r.step = static_cast<long>(s.step);
  r.snapshot = static_cast<std::size_t>(index);
  // Rhs evaluations so far: from the diagnostics row of that step (0 for the initial one).
  for (std::size_t i = 0; i < out.diagnostics.size(); ++i)
    if (out.diagnostics.step[i] == s.step) r.rhs_evaluations = static_cast<long>(out.diagnostics.rhs_evals[i]);
  return r;
}

RunSummary run(const Scene& scene, const RunOptions& opt) {
  const parallel::Communicator& comm = opt.communicator;
  const bool root = comm.is_root(), many = comm.size() > 1;
  const auto wall0 = Clock::now();
  RunSummary summary;
  summary.output = !opt.output.empty() ? opt.output : !scene.output.file.empty() ? scene.output.file : scene.name + ".h5";
  // Neither output file may be one of the inputs, not even with overwrite.
  for (const std::string& written : {summary.output, io::xdmf_path_for(summary.output)}) {
    std::error_code ec;
    if (!opt.restart.empty() && std::filesystem::equivalent(written, opt.restart, ec))
      throw CaseError("--restart " + opt.restart + ": the output must be another file (-o FILE; it writes " +
                      written + ")");
    if (!opt.case_file.empty() && std::filesystem::equivalent(written, opt.case_file, ec))
      throw CaseError(written + ": is the case file; the output " + summary.output +
                      " (and its .xmf) must be another file (-o FILE)");
  }
  // The output is opened (both paths checked, the lock taken, the temporary created) before
  // the restart is read and the particles are made, so a path that cannot be written fails
  // first; until the first snapshot an existing output is left as it is.
  // On several ranks every rank writes its rows of the one file (parallel HDF5); every rank
  // stops if it cannot be created.
  std::optional<io::SnapshotWriter> out;
  parallel::on_every_rank(
      comm, [&] { out.emplace(summary.output, scene.dimension, scene.gamma, scene.case_text, opt.overwrite, comm); });
  std::optional<StartPoint> start;
  std::size_t restart_index = 0;
  if (!opt.restart.empty()) {
    start = load_restart(scene, opt.restart, opt.restart_snapshot);
    restart_index = start->snapshot;
  }
  const double start_time = start ? start->time : 0.0;
  const long step0 = start ? start->step : 0;
  Simulation sim(scene, opt.threads, std::move(start), opt.communicator);
  const SphSystem& system = sim.system();
  summary.start_time = start_time;
  summary.start_step = step0;
  summary.particles = sim.gas_count();
  summary.spacing = sim.initial_conditions().spacing;
  summary.h = system.h();

  std::ostream* log = opt.verbosity == Verbosity::quiet || !root ? nullptr : opt.log;
  const std::size_t boundary_particles =
      many ? 0 : system.particle_count() - summary.particles + system.halo().size();
  if (log)
    *log << "sphark: " << scene.name << ": " << summary.particles << " particles"
         << (boundary_particles > 0 ? " (+" + std::to_string(boundary_particles) + " boundary)" : std::string())
         << ", D = " << scene.dimension << ", spacing " << summary.spacing << ", h " << system.h() << ", "
         << sim.integrator().description() << ", to t = " << scene.end_time() << " -> " << summary.output
         << (!opt.communicator.is_mpi() ? std::string()
             : many ? ", MPI: " + std::to_string(comm.size()) + " ranks (slabs along " + "xyz"[system.domain()->axis()] +
                          ", the state an MPIPlusX vector)"
                    : std::string(", MPI: 1 rank (the state an MPIPlusX vector)"))
         << "\n";
  if (log && !sim.start_warning().empty()) *log << "sphark: warning: " << sim.start_warning() << "\n";
  if (log && !opt.restart.empty())
    *log << "sphark: restart from " << opt.restart << " snapshot " << restart_index << ": t = " << start_time
         << ", step " << step0 << "\n";

  summary.initial = sim.totals();
  summary.has_walls = has_walls(scene);
  RunObservers observers(&*out, opt, summary, log, wall0);
  sim.add_observer(observers);
  bool stop_snapshot = false;  // interrupted, and the state written
  try {
    if (auto failure = sim.run()) {
      summary.failed = true;
      summary.error = *failure;
      // Keep the state the failing step started from (the last accepted one), as a last snapshot.
      observers.snapshot(sim);
    }
  } catch (const Interrupted& stop) {
    summary.interrupted = stop.signal;
    // The state the last step reached, as the last snapshot: a restart point.
    if (!stop.before_first_step) observers.snapshot(sim);
    stop_snapshot = !stop.before_first_step;
  }
  if (log && opt.progress) *log << "\r" << std::string(100, ' ') << "\r";
  parallel::on_every_rank(comm, [&] {
    if (!out) return;
    // Stopped before it wrote a snapshot: an existing output stays as it was.
    if (summary.interrupted && !stop_snapshot) out->abandon();
    else out->close();
  });

  summary.end_time = sim.time();
  summary.counters = sim.integrator().counters();
  summary.final = sim.totals();
  summary.wall_seconds = std::chrono::duration<double>(Clock::now() - wall0).count();
  const double imbalance = many ? system.domain()->imbalance(double(system.particle_count())) : 1.0;
  const double work_imbalance = many ? system.domain()->imbalance(system.domain()->stats().work_seconds) : 1.0;
  // Peak resident memory of each rank's process (getrusage: KiB on Linux), the largest, and the
  // largest per particle a rank holds at the end (collective).
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const double peak = 1024.0 * double(usage.ru_maxrss);
  const double peak_max = many ? sim.communicator().max(peak) : peak;
  const double peak_per_particle =
      many ? sim.communicator().max(peak / double(std::max<std::size_t>(system.particle_count(), 1))) : 0.0;
  // --quiet silences progress and the summary, never an error.
  if (!log && opt.log && root && summary.failed) *opt.log << "sphark: FAILED: " << summary.error << "\n";
  // What an interrupted run kept, and how to go on: with --quiet too (it asked for no summary,
  // but the run did not do what the command said).
  if (opt.log && root && summary.interrupted) {
    const char* name = summary.interrupted < NSIG ? sigabbrev_np(summary.interrupted) : nullptr;
    *opt.log << "sphark: interrupted" << (name ? std::string(" (SIG") + name + ")" : std::string()) << " at t = "
             << std::setprecision(10) << summary.end_time << ", step " << sim.step() << ": ";
    if (!stop_snapshot)
      *opt.log << "before the first step; nothing written\n";
    else
      *opt.log << summary.output << " ends with that state (snapshot " << summary.snapshots - 1
               << "); continue with: sphark run CASE --restart " << summary.output << " -o NEW.h5\n";
  }
  if (log) {
    double dp = 0.0;  // the largest change of a momentum component
    for (int d = 0; d < 3; ++d) dp = std::max(dp, std::abs(summary.final.momentum[d] - summary.initial.momentum[d]));
    *log << "sphark: "
         << (summary.failed ? "FAILED: " + summary.error + "\n        " : summary.interrupted ? "stopped: " : "done: ")
         << summary.counters.steps
         << " steps, " << summary.counters.rhs_evaluations << " Rhs evaluations, " << std::setprecision(3)
         << summary.wall_seconds << " s wall; mass error "
         << std::abs(summary.final.mass - summary.initial.mass) / summary.initial.mass << ", momentum change " << dp
         << ", energy drift " << (summary.final.energy - summary.initial.energy) / summary.initial.energy;
    if (summary.has_walls)
      *log << "; gas beyond a wall line: " << summary.beyond_walls_max << " at most at one step, "
           << summary.beyond_walls_particle_steps << " particle-steps";
    *log << "\n";
    if (opt.verbosity == Verbosity::verbose) {
      const RhsTimings t = system.timings();
      const VectorTimes& v = sim.vector_times();
      *log << "sphark: time (pair loop built for " << hydro::pair_loop_isa() << "): Rhs " << t.total_seconds << " s (neighbour build and gather " << t.build_seconds
           << " s, pair loop " << t.pair_seconds << " s, scatter " << t.scatter_seconds << " s, the rest of it "
           << t.total_seconds - t.build_seconds - t.pair_seconds - t.scatter_seconds << " s), vector operations "
           << v.seconds << " s (" << v.calls << " calls), output " << summary.output_seconds << " s ("
           << summary.snapshots << " snapshots" << (many ? ", every rank writing its rows" : "") << "), the rest "
           << summary.wall_seconds - t.total_seconds - v.seconds - summary.output_seconds << " s (integrator, set-up)\n";
      if (many) {
        const parallel::ExchangeStats& x = system.domain()->stats();
        const double per = x.evaluations > 0 ? 1.0 / double(x.evaluations) : 0.0;
        *log << "sphark: ranks (rank 0's figures): halo copies received " << double(x.halo_particles) * per
             << " and bytes sent " << double(x.bytes_sent) * per << " per Rhs evaluation; " << x.seconds
             << " s in communication (the halo exchange, the Morris walls' fields, the migration; with the waits for the other ranks), " << x.work_seconds
             << " s of Rhs work; " << x.migrated_particles << " particles migrated in " << x.migrations << " steps, "
             << x.rebalances << " re-balancings; the largest rank's Rhs work " << work_imbalance
             << " x the mean, its particles at the end " << imbalance << " x the mean; peak memory of the largest rank "
             << peak_max / double(1 << 30) << " GiB, at most " << peak_per_particle
             << " B per particle a rank holds (the set-up is whole on every rank)\n";
      }
    }
  }
  return summary;
}

}  // namespace sphark
