// `sphark bench stability` (bench_accuracy.hpp): where the integrators stop being stable, and
// what the solver does then. Every run either reaches its end time with a physical state
// (finite, ρ > 0, E ≥ 0) or stops with the documented IntegrationError (time, step, particle,
// reason); run_case() also checks the final state, so nothing passes as silent NaN.
//
//   courant  (a) the paper's shock tube (N = count, t = 0.3) for every fixed-step method and
//            K = 0.05 … 2: the largest K that completes physically with L1(ρ) ≤ 2 × L1(ρ) at K = 0.1.
//   strong   (b) the same set-up with p_L/p_R = 1e2, 1e4, 1e6 (cases/strong_shock_1d.toml), run to
//            the time the exact shock reaches x = 0.4 (so it stays in the |x| < 0.5 window).
//   sedov    (c) 2D Sedov–Taylor blast (cases/sedov_2d.toml, γ = 1.4): shock radius against
//            R(t) = ξ0 (E t² / ρ0)^(1/4), ξ0 = 1.004 for γ = 1.4 in 2D (cylindrical), i.e.
//            E = α ρ0 R⁴/t² with α = 0.984 (Kamm & Timmes 2007, LA-UR-07-2849, Table 4).
//            R is measured on the azimuthally averaged density ρ̄(r) (bins of one lattice
//            spacing) as the radius outside the peak where ρ̄ falls to (ρ̄_peak + ρ0)/2 — the
//            middle of the smeared jump; the radius of the peak itself is reported too.
//   noh      (d) 2D Noh implosion (cases/noh_2d.toml, γ = 5/3, u = −r̂): the post-shock density
//            (mean over 0.25 R_s < r < 0.75 R_s, R_s = t/3 the exact shock radius) against the
//            exact ρ0 ((γ+1)/(γ−1))² = 16.
//   long     (e) a periodic sound wave (cases/sound_wave_1d.toml) for `long_steps` steps: the
//            relative drift of the total energy Σ m (½u² + E) (exactly conserved by the Rhs in
//            continuous time, viscosity included, so the drift is the time-stepping's).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <ostream>
#include <sstream>

#include "sphark/analysis/shock_tube.hpp"
#include "accuracy.hpp"
#include "sphark/config.hpp"
#include "sphark/setup.hpp"
#include "sphark/simulation.hpp"

namespace sphark::bench {
namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

std::string fmt(double v, int digits = 6) {
  std::ostringstream o;
  o << std::setprecision(digits) << v;
  return o.str();
}

IntegratorSettings fixed_method(const std::string& name, double K) {
  IntegratorSettings s;
  s.courant_number = K;
  if (name == "rk2") {
    s.method = IntegratorMethod::rk2;
  } else {
    s.method = IntegratorMethod::arkode;
    s.mode = StepMode::fixed;
    s.table = name;
  }
  return s;
}

IntegratorSettings adaptive_method(IntegratorMethod m, const std::string& table, double rtol, double K = 0.3) {
  IntegratorSettings s;
  s.method = m;
  s.mode = StepMode::adaptive;
  s.table = table;
  s.rtol = rtol;
  s.atol = rtol * 1e-2;
  s.courant_number = K;
  return s;
}

std::string describe(const IntegratorSettings& s) {
  std::ostringstream o;
  if (s.method == IntegratorMethod::rk2) o << "rk2";
  else if (s.method == IntegratorMethod::cvode) o << "cvode rtol=" << s.rtol;
  else if (s.mode == StepMode::fixed) o << "arkode fixed " << s.table;
  else o << "arkode adaptive " << s.table << " rtol=" << s.rtol;
  o << " K=" << s.courant_number;
  return o.str();
}

// The standard settings the physical stress cases (b)–(e) are run with.
std::vector<IntegratorSettings> survey_settings() {
  return {fixed_method("rk2", 0.3), fixed_method("midpoint", 0.3), fixed_method("ARKODE_HEUN_EULER_2_1_2", 0.3),
          adaptive_method(IntegratorMethod::arkode, "ARKODE_BOGACKI_SHAMPINE_4_2_3", 1e-4),
          adaptive_method(IntegratorMethod::arkode, "ARKODE_DORMAND_PRINCE_7_4_5", 1e-4),
          adaptive_method(IntegratorMethod::cvode, "", 1e-4)};
}

double l1_density(const Scene& scene, const CaseRun& r) {
  return analysis::l1_errors_of_state(analysis::shock_tube_of(scene), r.layout, r.state, r.time, -0.5, 0.5).density;
}

StabilityResult row(const std::string& part, const std::string& label, const IntegratorSettings& s, const CaseRun& r) {
  StabilityResult o;
  o.part = part;
  o.label = label;
  o.setting = describe(s);
  o.courant = s.courant_number;
  o.completed = !r.failed;
  o.error = r.error;
  o.end_time = r.time;
  o.wall_seconds = r.wall_seconds;
  o.steps = r.counters.steps;
  o.rhs_evaluations = r.counters.rhs_evaluations;
  o.l1_density = o.measured = o.expected = o.relative_error = nan;
  return o;
}

void report(std::ostream* log, const StabilityResult& r) {
  if (!log) return;
  *log << "bench stability: " << r.part << " " << r.label << " [" << r.setting << "]: ";
  if (!r.completed) *log << "STOPPED: " << r.error;
  else *log << "completed, " << r.steps << " steps, " << fmt(r.wall_seconds, 3) << " s";
  if (std::isfinite(r.l1_density)) *log << ", L1(rho) " << fmt(r.l1_density, 4);
  if (std::isfinite(r.measured)) {
    *log << ", measured " << fmt(r.measured, 5);  // against an expected value where there is one
    if (std::isfinite(r.expected))
      *log << " vs " << fmt(r.expected, 5) << " (" << fmt(100 * r.relative_error, 3) << "%)";
  }
  *log << (r.pass ? "  PASS" : "  FAIL") << (r.note.empty() ? "" : "  (" + r.note + ")") << "\n";
}

// Azimuthally averaged density about the origin of a 2D state, in bins of width dr.
std::vector<double> radial_density(const CaseRun& r, const std::array<double, 2>& c, double dr, std::size_t bins) {
  std::vector<double> sum(bins, 0.0), count(bins, 0.0);
  const ConstStateView v(r.state.data(), r.layout);
  for (std::size_t i = 0; i < v.count(); ++i) {
    const double x = v.x(i, 0) - c[0], y = v.x(i, 1) - c[1];
    const auto b = static_cast<std::size_t>(std::sqrt(x * x + y * y) / dr);
    if (b >= bins) continue;
    sum[b] += v.rho(i);
    count[b] += 1.0;
  }
  for (std::size_t b = 0; b < bins; ++b) sum[b] = count[b] > 0 ? sum[b] / count[b] : nan;
  return sum;
}

}  // namespace

void check_stability_options(const StabilityOptions& o) {
  const auto path = [&](const char* f) { return (std::filesystem::path(o.cases_dir) / f).string(); };
  const auto want = [&](const char* part) { return std::find(o.parts.begin(), o.parts.end(), part) != o.parts.end(); };
  struct Part {
    const char* name;
    const char* case_file;
    const std::vector<std::string>* overrides;  // the part's own, if any
  };
  const std::vector<std::string> none;
  const Part parts[] = {{"courant", "shock_tube_1d.toml", &none},
                        {"strong", "strong_shock_1d.toml", &none},
                        {"sedov", "sedov_2d.toml", &o.sedov_overrides},
                        {"noh", "noh_2d.toml", &o.noh_overrides},
                        {"long", "sound_wave_1d.toml", &none}};
  for (const auto& p : parts) {
    if (!want(p.name)) continue;
    load_scene(path(p.case_file), *p.overrides);
    if (std::string(p.name) == "courant") continue;  // the sweep uses --methods, not --survey
    for (const auto& spec : o.survey) {
      auto overrides = *p.overrides;
      const auto setting = parse_setting(spec).overrides;
      overrides.insert(overrides.end(), setting.begin(), setting.end());
      load_scene(path(p.case_file), overrides);
    }
  }
}

std::vector<StabilityResult> run_stability(const StabilityOptions& o) {
  std::vector<StabilityResult> out;
  // Settings of (b)–(e): the defaults, or the given specs read through the case reader.
  const auto surveyed = [&](const std::string& case_file) {
    if (o.survey.empty()) return survey_settings();
    std::vector<IntegratorSettings> v;
    for (const auto& spec : o.survey) v.push_back(load_scene(case_file, parse_setting(spec).overrides).integrator);
    return v;
  };
  const auto path = [&](const char* f) { return (std::filesystem::path(o.cases_dir) / f).string(); };
  auto want = [&](const char* part) {
    for (const auto& p : o.parts)
      if (p == part) return true;
    return false;
  };
  auto emit = [&](StabilityResult r) {
    report(o.progress, r);
    out.push_back(std::move(r));
  };

  // (a) Courant sweep ------------------------------------------------------------------
  if (want("courant")) {
    const Scene base = load_scene(path("shock_tube_1d.toml"),
                                  {"particles.count=" + std::to_string(o.count), "output.times=[0.3]"});
    std::vector<double> Ks = o.courants;
    if (Ks.empty()) Ks = {0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0};
    std::vector<std::string> methods = o.methods;
    if (methods.empty()) {
      methods.push_back("rk2");
      for (const auto& t : erk_table_names()) methods.push_back(t);
    }
    for (const auto& m : methods) {
      Scene s0 = base;
      s0.integrator = fixed_method(m, 0.1);
      const double l1_ref = [&] {
        const CaseRun r = run_case(s0, o.threads);
        return r.failed ? nan : l1_density(s0, r);
      }();
      double largest = 0.0;
      bool stopped = false;  // once a K fails, larger ones are still run (non-monotone cases are reported)
      for (double K : Ks) {
        Scene s = base;
        s.integrator = fixed_method(m, K);
        const CaseRun r = run_case(s, o.threads);
        StabilityResult res = row("courant", m + " K=" + fmt(K, 3), s.integrator, r);
        if (!r.failed) res.l1_density = l1_density(s, r);
        res.expected = 2.0 * l1_ref;
        res.pass = !r.failed && std::isfinite(l1_ref) && res.l1_density <= 2.0 * l1_ref;
        if (r.failed) res.note = "stopped with the documented error";
        else if (!res.pass) res.note = "completed but L1 > 2x L1(K=0.1) = " + fmt(2 * l1_ref, 4);
        if (res.pass && !stopped) largest = K;
        if (!res.pass) stopped = true;
        emit(res);
      }
      StabilityResult summary;
      summary.part = "courant-summary";
      summary.label = m;
      summary.setting = "largest stable K (all K up to it pass)";
      summary.courant = largest;
      summary.completed = largest > 0;
      summary.pass = largest > 0;
      summary.l1_density = l1_ref;
      summary.measured = largest;
      summary.expected = summary.relative_error = nan;
      summary.note = "L1(rho) at K=0.1 = " + fmt(l1_ref, 4);
      emit(summary);
    }
  }

  // (b) strong shocks --------------------------------------------------------------------
  if (want("strong")) {
    for (double ratio : {1e2, 1e4, 1e6}) {
      const std::string pr = fmt(1.0 / ratio, 3);
      Scene probe = load_scene(path("strong_shock_1d.toml"), {"regions.1.pressure=" + pr});
      const auto tube = analysis::shock_tube_of(probe);
      const double t_end = 0.4 / tube.solution.right_head_speed;  // exact shock at x = 0.4
      for (const auto& s : surveyed(path("strong_shock_1d.toml"))) {
        Scene scene = load_scene(path("strong_shock_1d.toml"),
                                 {"regions.1.pressure=" + pr, "particles.count=" + std::to_string(o.count),
                                  "output.times=[" + fmt(t_end, 10) + "]"});
        scene.integrator = s;
        const CaseRun r = run_case(scene, o.threads);
        StabilityResult res = row("strong", "p_L/p_R=" + fmt(ratio, 2), s, r);
        if (!r.failed) res.l1_density = l1_density(scene, r);
        res.pass = !r.failed;
        res.note = "t_end=" + fmt(t_end, 4) + ", exact rho*R=" + fmt(tube.solution.rho_star_right, 4);
        emit(res);
      }
      {  // The same without particles.smooth_interfaces: the documented blow-up (the case file).
        Scene scene = load_scene(path("strong_shock_1d.toml"),
                                 {"regions.1.pressure=" + pr, "particles.count=" + std::to_string(o.count),
                                  "output.times=[" + fmt(t_end, 10) + "]", "particles.smooth_interfaces=false"});
        const CaseRun r = run_case(scene, o.threads);
        StabilityResult res = row("strong-raw-step", "p_L/p_R=" + fmt(ratio, 2), scene.integrator, r);
        if (!r.failed) res.l1_density = l1_density(scene, r);
        res.pass = !r.failed;
        res.note = "smooth_interfaces = false";
        emit(res);
      }
    }
  }

  // (c) Sedov–Taylor ----------------------------------------------------------------------
  if (want("sedov")) {
    const Scene base = load_scene(path("sedov_2d.toml"), o.sedov_overrides);
    const double xi0 = 1.004;  // γ = 1.4, 2D (see top)
    const double E = base.blast ? base.blast->energy : 0.0, rho0 = base.regions.at(0).state.density;
    for (const auto& s : surveyed(path("sedov_2d.toml"))) {
      Scene scene = base;
      scene.integrator = s;
      const CaseRun r = run_case(scene, o.threads);
      StabilityResult res = row("sedov", "R_shock", s, r);
      res.expected = xi0 * std::pow(E * r.time * r.time / rho0, 0.25);
      if (!r.failed) {
        const double dr = r.spacing;
        const auto bins = static_cast<std::size_t>(0.5 * (base.domain_max[0] - base.domain_min[0]) / dr);
        const auto rho = radial_density(r, {scene.blast->centre[0], scene.blast->centre[1]}, dr, bins);
        std::size_t peak = 0;
        for (std::size_t b = 1; b < bins; ++b)
          if (std::isfinite(rho[b]) && (!std::isfinite(rho[peak]) || rho[b] > rho[peak])) peak = b;
        const double half = 0.5 * (rho[peak] + rho0);
        double radius = nan;
        for (std::size_t b = peak; b + 1 < bins; ++b)
          if (rho[b] >= half && rho[b + 1] < half) {  // linear interpolation between bin centres
            const double f = (rho[b] - half) / (rho[b] - rho[b + 1]);
            radius = (double(b) + 0.5 + f) * dr;
            break;
          }
        res.measured = radius;
        res.relative_error = (radius - res.expected) / res.expected;
        res.pass = std::abs(res.relative_error) <= 0.05;
        res.note = "peak rho " + fmt(rho[peak], 4) + " at r=" + fmt((double(peak) + 0.5) * dr, 4) + ", t=" + fmt(r.time, 4) +
                   ", xi0=1.004";
      }
      emit(res);
    }
  }

  // (d) Noh --------------------------------------------------------------------------------
  if (want("noh")) {
    const Scene base = load_scene(path("noh_2d.toml"), o.noh_overrides);
    const double g = base.gamma, rho0 = base.regions.at(0).state.density;
    const double exact = rho0 * std::pow((g + 1.0) / (g - 1.0), 2.0);
    for (const auto& s : surveyed(path("noh_2d.toml"))) {
      Scene scene = base;
      scene.integrator = s;
      const CaseRun r = run_case(scene, o.threads);
      StabilityResult res = row("noh", "rho_post", s, r);
      res.expected = exact;
      if (!r.failed) {
        const double Rs = 0.5 * (g - 1.0) * r.time;  // shock speed (γ−1)/2 |u0|
        const std::array<double, 2> c{0.5 * (base.domain_min[0] + base.domain_max[0]),
                                      0.5 * (base.domain_min[1] + base.domain_max[1])};
        double sum = 0.0, centre_min = std::numeric_limits<double>::infinity();
        std::size_t count = 0;
        const ConstStateView v(r.state.data(), r.layout);
        for (std::size_t i = 0; i < v.count(); ++i) {
          const double x = v.x(i, 0) - c[0], y = v.x(i, 1) - c[1];
          const double rad = std::sqrt(x * x + y * y);
          if (rad < 0.25 * Rs) centre_min = std::min(centre_min, v.rho(i));
          if (rad < 0.25 * Rs || rad > 0.75 * Rs) continue;
          sum += v.rho(i);
          ++count;
        }
        res.measured = count ? sum / double(count) : nan;
        res.relative_error = (res.measured - exact) / exact;
        res.pass = std::abs(res.relative_error) <= 0.10;
        res.note = std::to_string(count) + " particles in 0.25-0.75 R_s (R_s=" + fmt(Rs, 3) +
                   "); min rho inside 0.25 R_s " + fmt(centre_min, 4) + " (wall heating)";
      }
      emit(res);
    }
  }

  // (e) long run ---------------------------------------------------------------------------
  if (want("long")) {
    const Scene base = load_scene(path("sound_wave_1d.toml"));
    for (const auto& s : surveyed(path("sound_wave_1d.toml"))) {
      using Clock = std::chrono::steady_clock;
      Scene scene = base;
      scene.integrator = s;
      Simulation sim(scene, 1);
      const double e0 = totals(sim.system(), sim.state()).energy;
      const auto t0 = Clock::now();
      std::optional<std::string> failure;
      try {
        while (sim.integrator().counters().steps < o.long_steps) sim.step(1e30);
      } catch (const IntegrationError& e) {
        failure = describe_failure(e, 0);
      }
      const CaseRun r = finish_case(sim, std::chrono::duration<double>(Clock::now() - t0).count(), failure);
      StabilityResult res = row("long", "energy drift", s, r);
      res.expected = 0.0;
      if (!r.failed) {
        res.measured = (totals(sim.system(), sim.state()).energy - e0) / e0;
        res.relative_error = res.measured;
        res.pass = std::abs(res.measured) < 1e-3;
        res.note = std::to_string(r.counters.steps) + " steps to t=" + fmt(r.time, 5);
      }
      emit(res);
    }
  }
  return out;
}

std::string stability_csv(const std::vector<StabilityResult>& rs) {
  std::ostringstream o;
  o << "part,label,setting,courant,completed,pass,end_time,steps,rhs_evaluations,wall_s,l1_density,measured,expected,"
       "relative_error,note,error\n";
  for (const auto& r : rs)
    o << r.part << ",\"" << r.label << "\",\"" << r.setting << "\"," << fmt(r.courant) << "," << r.completed << ","
      << r.pass << "," << fmt(r.end_time) << "," << r.steps << "," << r.rhs_evaluations << "," << fmt(r.wall_seconds)
      << "," << fmt(r.l1_density) << "," << fmt(r.measured) << "," << fmt(r.expected) << "," << fmt(r.relative_error)
      << ",\"" << r.note << "\",\"" << r.error << "\"\n";
  return o.str();
}

std::string stability_json(const std::vector<StabilityResult>& rs) {
  auto num = [](double v) { return std::isfinite(v) ? fmt(v) : std::string("null"); };
  auto str = [](const std::string& s) {
    std::string q = "\"";
    for (char c : s) {
      if (c == '"' || c == '\\') q += '\\';
      q += c;
    }
    return q + "\"";
  };
  std::ostringstream o;
  o << "[\n";
  for (std::size_t k = 0; k < rs.size(); ++k) {
    const auto& r = rs[k];
    o << "  {\"part\": " << str(r.part) << ", \"label\": " << str(r.label) << ", \"setting\": " << str(r.setting)
      << ", \"courant\": " << num(r.courant) << ", \"completed\": " << (r.completed ? "true" : "false")
      << ", \"pass\": " << (r.pass ? "true" : "false") << ", \"end_time\": " << num(r.end_time)
      << ", \"steps\": " << r.steps << ", \"rhs_evaluations\": " << r.rhs_evaluations
      << ", \"wall_s\": " << num(r.wall_seconds) << ", \"l1_density\": " << num(r.l1_density)
      << ", \"measured\": " << num(r.measured) << ", \"expected\": " << num(r.expected)
      << ", \"relative_error\": " << num(r.relative_error) << ", \"note\": " << str(r.note)
      << ", \"error\": " << str(r.error) << "}" << (k + 1 < rs.size() ? "," : "") << "\n";
  }
  o << "]\n";
  return o.str();
}

}  // namespace sphark::bench
