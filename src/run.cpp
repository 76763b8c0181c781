#include "sphark/run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <ostream>
#include <sstream>

#include "sphark/boundary/registry.hpp"
#include "sphark/config.hpp"
#include "sphark/io/hdf5_output.hpp"
#include "sphark/setup.hpp"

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

// The observers of `sphark run`: snapshots at the output times (and at the start), a
// diagnostics row and the wall check after every step, the verbose line and the progress line.
class RunObservers final : public Observer {
 public:
  RunObservers(io::SnapshotWriter& out, const RunOptions& opt, RunSummary& summary, std::ostream* log,
               Clock::time_point wall0)
      : out_(out), opt_(opt), summary_(summary), log_(log), wall0_(wall0), last_progress_(Clock::now()) {}

  void at_start(const Simulation& sim) override {
    if (sim.scene().output.initial_snapshot)
      write_state_snapshot(out_, sim.system(), sim.state(), sim.time(), sim.step());
  }

  void after_step(const Simulation& sim) override {
    if (summary_.has_walls) {
      const std::size_t beyond = beyond_walls(sim.scene(), sim.system(), sim.state());
      summary_.beyond_walls_max = std::max(summary_.beyond_walls_max, beyond);
      summary_.beyond_walls_particle_steps += static_cast<long>(beyond);
    }
    const Totals tot = totals(sim.system(), sim.state());
    out_.append_diagnostics({sim.time(), sim.integrator().last_step(), sim.step(), sim.rhs_evaluations(), tot.mass,
                             tot.momentum, tot.energy});
    if (log_ && opt_.verbosity == Verbosity::verbose)
      *log_ << "step " << sim.step() << " t = " << sim.time() << " dt = " << sim.integrator().last_step() << "\n";
    if (log_ && opt_.progress && Clock::now() - last_progress_ > std::chrono::milliseconds(500)) {
      last_progress_ = Clock::now();
      const double elapsed = std::chrono::duration<double>(last_progress_ - wall0_).count();
      const double t_end = sim.scene().end_time();
      const double frac = (sim.time() - sim.start_time()) / (t_end - sim.start_time());
      *log_ << "\r  t = " << std::setprecision(4) << sim.time() << " / " << t_end << "  step " << sim.step()
            << "  dt = " << std::setprecision(3) << sim.integrator().last_step() << "  n = " << summary_.particles
            << "  left ~" << format_duration(frac > 0 ? elapsed * (1 - frac) / frac : 0.0) << "    " << std::flush;
    }
  }

  void at_output(const Simulation& sim, std::size_t) override {
    write_state_snapshot(out_, sim.system(), sim.state(), sim.time(), sim.step());
  }

 private:
  io::SnapshotWriter& out_;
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
void write_state_snapshot(io::SnapshotWriter& out, const SphSystem& sys, std::span<const double> y, double t, long step) {
  const ConstStateView v(y.data(), sys.layout());
  const auto& p = sys.parameters();
  const int D = v.dimension();
  // Gas particles only (boundary particles are machinery, not part of the solution).
  std::vector<std::size_t> gas;
  gas.reserve(v.count());
  for (std::size_t i = 0; i < v.count(); ++i)
    if (sys.is_gas(i)) gas.push_back(i);
  const std::size_t n = gas.size();
  std::vector<double> pos(D * n), vel(D * n), rho(n), ene(n), pressure(n), mass(n);
  std::vector<std::int64_t> id(n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = gas[k];
    for (int d = 0; d < D; ++d) {
      double x = v.x(i, d);
      if (p.wraps[d]) {
        const double L = p.domain_max[d] - p.domain_min[d];
        x -= L * std::floor((x - p.domain_min[d]) / L);
      }
      pos[k * D + d] = x;
      vel[k * D + d] = v.u(i, d);
    }
    rho[k] = v.rho(i);
    ene[k] = v.e(i);
    pressure[k] = sys.pressure(rho[k], ene[k]);
    mass[k] = sys.particles().mass[i];
    id[k] = sys.particles().id[i];
  }
  io::SnapshotData s;
  s.dimension = D;
  s.time = t;
  s.step = step;
  s.n = n;
  s.position = pos;
  s.velocity = vel;
  s.density = rho;
  s.internal_energy = ene;
  s.pressure = pressure;
  s.mass = mass;
  s.id = id;
  out.write_snapshot(s);
}

StartPoint load_restart(const Scene& scene, const std::string& file, long k) {
  const std::string head = "--restart " + file + ": ";
  // Snapshots hold the gas only; boundary particles (walls, inflow zone, outflow buffer) and
  // the re-entry ids are not in them, so such a scene cannot be continued from one yet.
  for (int a = 0; a < scene.dimension; ++a)
    for (int side = 0; side < 2; ++side)
      if (!boundary_info(scene.boundary[a][side]).restartable)
        throw CaseError(head + "restart of a scene with walls, inflow, outflow or re-entry boundaries is not "
                               "supported yet (a snapshot holds the gas particles only)");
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
  const InitialConditions ic = make_initial_conditions(scene);
  const Scene stored = parse_scene(out.case_text, file + ":/case");
  const InitialConditions stored_ic = make_initial_conditions(stored);
  if (const std::string d = physics_difference(scene, ic, stored, stored_ic); !d.empty())
    throw CaseError(head + "the case differs from the one stored in the file in: " + d +
                    " (a restart must continue the same physics)");
  const io::Snapshot& s = out.snapshots[static_cast<std::size_t>(index)];
  const std::size_t n = ic.constants.id.size();
  if (s.size() != n || s.id != ic.constants.id || s.mass != ic.constants.mass)
    throw CaseError(head + "snapshot " + std::to_string(index) + " holds " + std::to_string(s.size()) +
                    " particles whose ids or masses are not those of the case's " + std::to_string(n));
  const StateLayout l{scene.dimension, n, 0};
  StartPoint r;
  r.state.resize(l.size());
  const StateView y(r.state.data(), l);
  std::copy(s.position.begin(), s.position.end(), y.positions().begin());
  std::copy(s.velocity.begin(), s.velocity.end(), y.velocities().begin());
  std::copy(s.density.begin(), s.density.end(), y.densities().begin());
  std::copy(s.internal_energy.begin(), s.internal_energy.end(), y.energies().begin());
  r.time = s.time;
  r.step = static_cast<long>(s.step);
  r.snapshot = static_cast<std::size_t>(index);
  // Rhs evaluations so far: from the diagnostics row of that step (0 for the initial one).
  for (std::size_t i = 0; i < out.diagnostics.size(); ++i)
    if (out.diagnostics.step[i] == s.step) r.rhs_evaluations = static_cast<long>(out.diagnostics.rhs_evals[i]);
  return r;
}

RunSummary run(const Scene& scene, const RunOptions& opt) {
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
  io::SnapshotWriter out(summary.output, scene.dimension, scene.gamma, scene.case_text, opt.overwrite);
  std::optional<StartPoint> start;
  std::size_t restart_index = 0;
  if (!opt.restart.empty()) {
    start = load_restart(scene, opt.restart, opt.restart_snapshot);
    restart_index = start->snapshot;
  }
  const double start_time = start ? start->time : 0.0;
  const long step0 = start ? start->step : 0;
  Simulation sim(scene, opt.threads, std::move(start));
  const SphSystem& system = sim.system();
  summary.start_time = start_time;
  summary.start_step = step0;
  summary.particles = system.gas_count();
  summary.spacing = sim.initial_conditions().spacing;
  summary.h = system.h();

  std::ostream* log = opt.verbosity == Verbosity::quiet ? nullptr : opt.log;
  const std::size_t boundary_particles = system.particle_count() - summary.particles + system.halo().size();
  if (log)
    *log << "sphark: " << scene.name << ": " << summary.particles << " particles"
         << (boundary_particles > 0 ? " (+" + std::to_string(boundary_particles) + " boundary)" : std::string())
         << ", D = " << scene.dimension << ", spacing " << summary.spacing << ", h " << system.h() << ", "
         << sim.integrator().description() << ", to t = " << scene.end_time() << " -> " << summary.output << "\n";
  if (log && !opt.restart.empty())
    *log << "sphark: restart from " << opt.restart << " snapshot " << restart_index << ": t = " << start_time
         << ", step " << step0 << "\n";

  summary.initial = totals(system, sim.state());
  summary.has_walls = has_walls(scene);
  RunObservers observers(out, opt, summary, log, wall0);
  sim.add_observer(observers);
  if (auto failure = sim.run()) {
    summary.failed = true;
    summary.error = *failure;
    // Keep the state the failing step started from (the last accepted one), as a last snapshot.
    write_state_snapshot(out, system, sim.state(), sim.time(), sim.step());
  }
  if (log && opt.progress) *log << "\r" << std::string(100, ' ') << "\r";
  out.close();

  summary.end_time = sim.time();
  summary.counters = sim.integrator().counters();
  summary.final = totals(system, sim.state());
  summary.wall_seconds = std::chrono::duration<double>(Clock::now() - wall0).count();
  // --quiet silences progress and the summary, never an error.
  if (!log && opt.log && summary.failed) *opt.log << "sphark: FAILED: " << summary.error << "\n";
  if (log) {
    double p0 = 0.0, dp = 0.0;
    for (int d = 0; d < 3; ++d) {
      p0 += std::abs(summary.initial.momentum[d]);
      dp = std::max(dp, std::abs(summary.final.momentum[d] - summary.initial.momentum[d]));
    }
    *log << "sphark: " << (summary.failed ? "FAILED: " + summary.error + "\n        " : "done: ") << summary.counters.steps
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
           << v.seconds << " s (" << v.calls << " calls), the rest " << summary.wall_seconds - t.total_seconds - v.seconds
           << " s (integrator, output, set-up)\n";
    }
  }
  return summary;
}

}  // namespace sphark
