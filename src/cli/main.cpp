// The `sphark` command: run a case, compare an output with the exact Riemann solution,
// benchmarks. Subcommands live in their own files (commands.hpp).
#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "sphark/run.hpp"

int main(int argc, char** argv) {
  CLI::App app{"sphark " SPHARK_VERSION
               ": Smoothed Particle Hydrodynamics for compressible gas, on SUNDIALS.\n\n"
               "Example:\n"
               "  sphark run cases/shock_tube_1d.toml --set particles.count=200 --set integrator.method=arkode -o st.h5\n"
               "  sphark compare st.h5\n"};
  app.set_version_flag("--version", std::string("sphark ") + SPHARK_VERSION);
  app.require_subcommand(1);
  auto* bench = app.add_subcommand("bench", "Benchmarks that measure and report.");
  bench->require_subcommand(1);
  const std::vector<sphark::cli::Command> commands = {
      sphark::cli::add_run(app),
      sphark::cli::add_compare(app),
      sphark::cli::add_bench_rhs(*bench),
      sphark::cli::add_bench_kernels(*bench),
      sphark::cli::add_bench_accuracy(*bench), sphark::cli::add_bench_stability(*bench),
  };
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
