// Running a scene end to end with its output (DESIGN.md data flow): the simulation loop
// (simulation.hpp) with the observers that write snapshots and diagnostics, check the walls and
// show progress; restart and failures. The CLI's `sphark run` is a thin shell over it.
#pragma once

#include <array>
#include <atomic>
#include <iosfwd>
#include <optional>
#include <span>
#include <string>

#include "sphark/integrate/integrator.hpp"
#include "sphark/scene.hpp"
#include "sphark/simulation.hpp"

namespace sphark {

namespace io {
class SnapshotWriter;
}

enum class Verbosity { quiet, normal, verbose };

struct RunOptions {
  std::string output;          // overrides scene.output.file when not empty
  bool overwrite = false;      // replace an existing output file
  std::string case_file;       // the case file read, when there is one: never an output, even with overwrite
  int threads = 0;             // 0: OpenMP's default (OMP_NUM_THREADS)
  Verbosity verbosity = Verbosity::normal;
  bool progress = false;       // a live progress line (the CLI sets it when stderr is a terminal)
  // Without the live line (a log file, a batch job's output), at normal verbosity: a progress
  // line every this many seconds of wall time (0: none). The CLI's --progress-every.
  double progress_every = 60.0;
  std::ostream* log = nullptr; // messages (stderr in the CLI); nullptr: silent
  // Restart: continue from snapshot `restart_snapshot` of the earlier output `restart`
  // (negative: counted from the end, −1 = the last). The state, time, step and ids come from
  // the snapshot; everything else from `scene` (so output.times may extend the run), whose
  // physics (dimension, γ, h, viscosity, boundaries, domain, particle ids and masses) must be
  // that of the case stored in the file, else CaseError. Output times ≤ the restart time are
  // skipped; the restart state is the new file's first snapshot (if initial_snapshot).
  std::string restart;
  long restart_snapshot = -1;
  // The ranks of the run (the CLI: parallel::Communicator::world()); the serial one by default.
  // An MPI communicator makes the state an MPI vector; more than one rank is not supported yet
  // (domain decomposition, issue 13): run() refuses it with std::invalid_argument, before it
  // touches any file.
  parallel::Communicator communicator;
  // A request to stop: the number of the signal that asks it (the message names it; any
  // nonzero value stops), stored by the caller — the CLI's handlers of SIGINT, SIGTERM, SIGHUP
  // and SIGXCPU (docs/restart-and-failures.md "Interrupted runs"). run() looks at it after every step (on several ranks: every rank at
  // the same step, a collective maximum, so one rank's request stops all); once it is nonzero
  // it writes the state that step reached as a last snapshot (a restart point) and returns,
  // summary.interrupted = the value. A request before the first step writes nothing new.
  // nullptr: runs are never interrupted.
  const std::atomic<int>* interrupt = nullptr;
};

struct RunSummary {
  std::string output;          // the HDF5 file written
  std::size_t particles = 0;
  double spacing = 0.0, h = 0.0;
  double end_time = 0.0;       // reached (== scene end time unless failed or interrupted)
  IntegratorCounters counters;
  double wall_seconds = 0.0;
  // Snapshots written, and the time in them (on several ranks: the exchange into key blocks and
  // the collective write; `sphark run -v`).
  std::size_t snapshots = 0;
  double output_seconds = 0.0;
  Totals initial, final;
  double start_time = 0.0;     // 0, or the restart time
  long start_step = 0;         // 0, or the step of the restart snapshot
  bool failed = false;
  std::string error;           // time, step, particle and reason when failed
  int interrupted = 0;         // the value of RunOptions::interrupt that stopped the run; 0: not stopped
  // Scenes with walls (monaghan or morris sides): gas particles beyond a wall line, checked
  // after every step — the largest count at one step, and the sum over all steps.
  bool has_walls = false;
  std::size_t beyond_walls_max = 0;
  long beyond_walls_particle_steps = 0;
};

// Runs the scene. Returns normally also when the integration fails (summary.failed, with the
// last state written as a final snapshot); throws CaseError for a scene that cannot be set up
// and std::runtime_error for an output that cannot be written (before any step is taken).
RunSummary run(const Scene& scene, const RunOptions& options);

// Writes the state y of `system` at time t as one snapshot of `out` (what run() writes;
// periodic coordinates wrapped into the domain). For users driving their own integrator.
// A decomposed system: collective — every rank passes its own state and its writer of the one
// file, opened on the system's communicator; each writes the rows of its key block.
void write_state_snapshot(io::SnapshotWriter& out, const SphSystem& system, std::span<const double> y, double t,
                          long step);

// Reads snapshot k (negative: from the end) of an earlier output as the start of a run of
// `scene`, whose physics must be that of the case stored in the file (CaseError otherwise).
StartPoint load_restart(const Scene& scene, const std::string& file, long k);

// Exit statuses of `sphark run` (docs/restart-and-failures.md).
enum ExitStatus : int {
  exit_ok = 0,
  exit_run_failed = 1,  // the integration stopped: non-physical state or SUNDIALS failure
  exit_bad_input = 2,   // bad command line or case file; no output written
  exit_io_error = 3,    // output cannot be written
  // 4: an error no check anticipated (the CLI's last resort). A run stopped by signal S
  // (RunOptions::interrupt) exits with 128 + S, as a shell reports a process killed by S.
  exit_interrupted_base = 128,
};

}  // namespace sphark
