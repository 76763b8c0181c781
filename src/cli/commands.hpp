// The `sphark` command's subcommands. Each file registers one with CLI11 and returns what to
// run when it was chosen; main.cpp only dispatches.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>

namespace sphark::cli {

using Command = std::function<int()>;

Command add_run(CLI::App& app);
Command add_compare(CLI::App& app);
// Subcommands of `sphark bench` (created in main.cpp).
Command add_bench_rhs(CLI::App& bench);
Command add_bench_kernels(CLI::App& bench);  // bench_command.cpp
Command add_bench_accuracy(CLI::App& bench);   // bench_accuracy_command.cpp
Command add_bench_stability(CLI::App& bench);  // bench_stability_command.cpp

}  // namespace sphark::cli
