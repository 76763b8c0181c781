// Running a scene end to end: set-up, the integrator, the output schedule, diagnostics,
// progress and failures (DESIGN.md data flow). The CLI's `sphark run` is a thin shell over it.
#pragma once

#include <array>
#include <iosfwd>
#include <optional>
#include <string>

#include "sphark/integrate/integrator.hpp"
#include "sphark/scene.hpp"

namespace sphark {

enum class Verbosity { quiet, normal, verbose };

struct RunOptions {
  std::string output;          // overrides scene.output.file when not empty
  bool overwrite = false;      // replace an existing output file
  int threads = 0;             // 0: OpenMP's default (OMP_NUM_THREADS)
  Verbosity verbosity = Verbosity::normal;
  bool progress = false;       // a live progress line (the CLI sets it when stderr is a terminal)
  std::ostream* log = nullptr; // messages (stderr in the CLI); nullptr: silent
};

// Conserved totals of a state: Σ m, Σ m u, Σ m (½|u|² + E).
struct Totals {
  double mass = 0.0;
  std::array<double, 3> momentum{0.0, 0.0, 0.0};
  double energy = 0.0;
};

struct RunSummary {
  std::string output;          // the HDF5 file written
  std::size_t particles = 0;
  double spacing = 0.0, h = 0.0;
  double end_time = 0.0;       // reached (== scene end time unless failed)
  IntegratorCounters counters;
  double wall_seconds = 0.0;
  Totals initial, final;
  bool failed = false;
  std::string error;           // time, step, particle and reason when failed
};

// Runs the scene. Returns normally also when the integration fails (summary.failed, with the
// last state written as a final snapshot); throws CaseError for a scene that cannot be set up
// and std::runtime_error for an output that cannot be written (before any step is taken).
RunSummary run(const Scene& scene, const RunOptions& options);

// Exit statuses of `sphark run` (documented in the README).
enum ExitStatus : int {
  exit_ok = 0,
  exit_run_failed = 1,  // the integration stopped: non-physical state or SUNDIALS failure
  exit_bad_input = 2,   // bad command line or case file; no output written
  exit_io_error = 3,    // output cannot be written
};

}  // namespace sphark
