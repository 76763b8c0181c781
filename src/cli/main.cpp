// The `sphark` command: run a case, compare an output with the exact Riemann solution,
// benchmarks. Subcommands live in their own files (commands.hpp); the checks of their values
// in options.hpp.
#include <CLI/CLI.hpp>

#include <iostream>
#include <new>
#include <optional>
#include <string>

#include "commands.hpp"
#include "options.hpp"
#include "sphark/io/isolated_read.hpp"
#include "sphark/parallel/communicator.hpp"
#include "sphark/run.hpp"

namespace {

int sphark_main(int argc, char** argv) {
  CLI::App app{"sphark " SPHARK_VERSION
               ": Smoothed Particle Hydrodynamics for compressible gas, on SUNDIALS.\n\n"
               "Example:\n"
               "  sphark run cases/shock_tube_1d.toml --set particles.count=200 --set integrator.method=arkode -o st.h5\n"
               "  sphark compare st.h5\n"};
  app.set_version_flag("--version", std::string("sphark ") + SPHARK_VERSION);
  app.require_subcommand(1);
  // Set before the subcommands are added: they inherit it.
  app.failure_message(sphark::cli::failure_message);
  // In this order in --help and in the message for an unknown command.
  std::vector<sphark::cli::Command> commands = {sphark::cli::add_run(app), sphark::cli::add_compare(app)};
  auto* bench = app.add_subcommand("bench", "Benchmarks that measure and report.");
  bench->require_subcommand(1);
  for (auto* add : {sphark::cli::add_bench_rhs, sphark::cli::add_bench_kernels, sphark::cli::add_bench_accuracy,
                    sphark::cli::add_bench_stability})
    commands.push_back(add(*bench));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : sphark::exit_bad_input;
  }
  for (const auto& c : commands)
    if (const int status = c(); status >= 0) return status;
  return sphark::exit_bad_input;
}

// Under mpirun (or srun), MPI lives as long as this function: initialised first, finalised on
// every return and every exception (the Session's destructor). `sphark run` runs on any number
// of ranks (domain decomposition, issue 13); every other command refuses more than one, with
// one message from rank 0 and the status of a bad input on every rank: none waits for another.
int mpi_main(int argc, char** argv) {
  std::optional<sphark::parallel::Session> mpi;
  try {
    mpi.emplace(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "sphark: cannot start MPI: " << e.what() << "\n";
    return sphark::cli::exit_unexpected;
  }
#ifndef SPHARK_HAVE_MPI
  // Built without MPI, world() is one rank whatever the launcher started: each of its ranks
  // would run the whole problem and write the same file.
  if (const auto launched = sphark::parallel::launcher_ranks(); launched.size > 1) {
    if (launched.rank == 0)
      std::cerr << "sphark: launched on " << launched.size
                << " ranks by an MPI launcher, but this sphark is built without MPI (MPI not found at configure "
                   "time, or -DSPHARK_MPI=OFF): every rank would run the whole problem. Run it without mpirun, "
                   "or build it with Open MPI (libopenmpi-dev)\n";
    return sphark::exit_bad_input;
  }
#endif
  // Only `sphark run` is decomposed (issue 13); every other command would run P times over.
  const auto world = sphark::parallel::Communicator::world();
  if (world.size() > 1 && !(argc > 1 && std::string(argv[1]) == "run")) {
    if (world.is_root()) std::cerr << "sphark: " << sphark::parallel::more_than_one_rank_message(world.size()) << "\n";
    return sphark::exit_bad_input;
  }
  return sphark_main(argc, argv);
}

}  // namespace

int main(int argc, char** argv) {
  // The last resort: every expected failure has its own message and status in its command;
  // anything else (out of memory, a bug) still ends with one line and a documented status,
  // never with std::terminate's abort.
  // A corrupt restart or initial-condition file can crash libhdf5 inside its own calls: the
  // command reads such files in a child process first (isolated_read.hpp).
  sphark::io::set_isolated_reads(true);
  try {
    return mpi_main(argc, argv);
  } catch (const std::bad_alloc&) {
    std::cerr << "sphark: out of memory\n";
  } catch (const std::exception& e) {
    std::cerr << "sphark: unexpected error: " << e.what() << "\n";
  } catch (...) {
    std::cerr << "sphark: unexpected error\n";
  }
  return sphark::cli::exit_unexpected;
}
