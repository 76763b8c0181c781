// Work–precision and stability benchmarks of the integrators (issue 5): programs that measure
// and report, behind `sphark bench accuracy` and `sphark bench stability`.
//
// Accuracy: a grid of integrator settings × particle counts on a shock-tube case. Each run
// reports its cost (wall time, steps, rejected attempts, Rhs evaluations, and for ARKODE
// adaptive / CVODE how many steps were limited by the CFL step and how many by the error
// test) and two errors at the end time:
//   - the total error: L1 of ρ, p, u against the exact Riemann solution (analysis/riemann.hpp)
//     over the particles in the window (default |x| < 0.5, as `sphark compare`);
//   - the time-stepping error alone: mean over the same particles of |ρ_i − ρ_i^ref| (and of
//     |u_i − u_i^ref|, |x_i − x_i^ref|) against a reference run of the same N, particle by
//     particle (same set-up, same ids), integrated with a much smaller step. The spatial
//     (SPH) error is identical in both, so it cancels.
// Reference (default): ARKODE Dormand–Prince 5(4) in fixed-step mode at K = 0.3/16. Its own
// time-stepping error is estimated against the same method at K = 0.3/32 and reported
// (reference_error) so that a time-stepping error at or below it reads as "at the floor".
#pragma once

#include <cstddef>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "sphark/analysis/riemann.hpp"
#include "sphark/integrate/integrator.hpp"
#include "sphark/scene.hpp"
#include "sphark/simulation.hpp"
#include "sphark/state.hpp"

namespace sphark::bench {

// One integrator setting: a label and the [integrator] overrides it stands for.
struct IntegratorSetting {
  std::string label;                   // "arkode-adaptive DORMAND_PRINCE_7_4_5 rtol=1e-06"
  std::vector<std::string> overrides;  // "integrator.method=arkode", ...
};

// "method=arkode,mode=adaptive,table=DORMAND_PRINCE_7_4_5,rtol=1e-6,courant=0.3": keys of the
// case's [integrator] table, comma-separated; validated by the case reader when the setting
// is used (an unknown method or table lists the valid ones). The label is the spec itself.
IntegratorSetting parse_setting(const std::string& spec);
// rk2 and ARKODE fixed midpoint / Heun–Euler at K = 0.3, 0.15, 0.075; ARKODE adaptive
// Heun–Euler, Bogacki–Shampine, Zonneveld, Dormand–Prince and CVODE over rtol 1e-3 … 1e-8
// (Heun–Euler to 1e-6: its first-order estimate needs ~rtol^-1/2 steps), atol = rtol/100,
// all capped by the CFL step at K = 0.3.
std::vector<IntegratorSetting> default_accuracy_settings();

struct AccuracyOptions {
  std::string case_file;  // a shock tube (two regions along x)
  std::vector<std::size_t> counts{200, 1000, 5000};
  std::vector<IntegratorSetting> settings;  // empty: default_accuracy_settings()
  IntegratorSetting reference = parse_setting("method=arkode,mode=fixed,table=DORMAND_PRINCE_7_4_5,courant=0.01875");
  IntegratorSetting reference_check = parse_setting("method=arkode,mode=fixed,table=DORMAND_PRINCE_7_4_5,courant=0.009375");
  bool check_reference = true;
  std::optional<double> end_time;  // default: the case's
  double window_min = -0.5, window_max = 0.5;
  int threads = 1;
  std::ostream* progress = nullptr;  // one line per run (stderr in the CLI)
};

struct AccuracyResult {
  std::string case_name, label;
  std::size_t n = 0;  // particles
  IntegratorSettings integrator;
  bool failed = false;
  std::string error;  // time, step, particle, reason
  double end_time = 0.0, wall_seconds = 0.0;
  IntegratorCounters counters;
  analysis::L1Errors l1{};  // against the exact Riemann solution
  double dt_error_density = 0.0, dt_error_velocity = 0.0, dt_error_position = 0.0;  // against the reference
  double reference_error = 0.0;  // the reference's own dt_error_density (NaN if not checked)
};

std::vector<AccuracyResult> run_accuracy(const AccuracyOptions& options);

std::string accuracy_csv(const std::vector<AccuracyResult>& rs);
std::string accuracy_json(const std::vector<AccuracyResult>& rs);

// ---- stability -------------------------------------------------------------------------

struct StabilityOptions {
  std::string cases_dir = "cases";
  std::vector<std::string> parts{"courant", "strong", "sedov", "noh", "long"};
  std::size_t count = 1000;         // shock-tube particles (Courant sweep, strong shocks)
  std::vector<double> courants;     // empty: 0.05, 0.1, 0.2, …, 2
  std::vector<std::string> methods; // fixed-step methods of the sweep; empty: rk2 + every ERK table
  long long_steps = 100000;         // (e) steps of the sound wave
  // Settings of parts (b)–(e), each as parse_setting() reads it; empty: rk2, ARKODE midpoint and
  // Heun–Euler at K = 0.3, ARKODE adaptive Bogacki–Shampine and Dormand–Prince and CVODE at
  // rtol 1e-4 (CFL cap K = 0.3).
  std::vector<std::string> survey;
  // Extra case overrides ("particles.count=40000") for the sedov and noh cases.
  std::vector<std::string> sedov_overrides, noh_overrides;
  int threads = 0;
  std::ostream* progress = nullptr;
};

// One row of the stability table.
struct StabilityResult {
  std::string part, label, setting;  // e.g. "courant", "rk2 K=0.6"
  bool completed = false;            // reached the end time with a physical state
  std::string error;                 // the documented error when not
  double end_time = 0.0, wall_seconds = 0.0;
  long steps = 0, rhs_evaluations = 0;
  double courant = 0.0;
  // What each part measures (NaN when not applicable):
  double l1_density = 0.0;   // courant, strong
  double measured = 0.0;     // sedov: shock radius; noh: post-shock density; long: energy drift
  double expected = 0.0;     // similarity radius; 16; 0
  double relative_error = 0.0;
  bool pass = false;         // within the tolerance (2× L1 of K = 0.1; 5%; 10%)
  std::string note;
};

// Reads every case file and setting the options name (the case files of the parts chosen, with
// --survey, --sedov-set, --noh-set applied) and throws the case reader's CaseError for the first
// bad one: so a bad value stops the bench before it runs, not after the parts before it.
void check_stability_options(const StabilityOptions& options);
std::vector<StabilityResult> run_stability(const StabilityOptions& options);
std::string stability_csv(const std::vector<StabilityResult>& rs);
std::string stability_json(const std::vector<StabilityResult>& rs);

// Shared pieces (also used by tests).
// A run of `scene` to its end time through the simulation loop (the whole scene, boundaries
// included); its gas at the end (or at the failure: the last accepted state).
struct CaseRun {
  bool failed = false;
  std::string error;
  double time = 0.0, wall_seconds = 0.0;
  IntegratorCounters counters;
  std::vector<double> state;  // the gas, StateLayout order (layout)
  std::vector<double> mass;
  StateLayout layout;
  double h = 0.0, spacing = 0.0;
};
CaseRun run_case(const Scene& scene, int threads = 1);
// The CaseRun of a simulation stopped after wall_seconds, with its failure text if any.
CaseRun finish_case(const Simulation& sim, double wall_seconds, std::optional<std::string> failure);
// True if every value of the state is finite and every density and energy positive.
bool physical_state(const CaseRun& r);

}  // namespace sphark::bench
