// The checks of the `sphark` command-line values, shared by every subcommand (issue 15): each
// option declares its range with one of these validators, so a bad value is refused by the
// parser (exit 2) before anything runs, with one line naming the option, the value found and
// what is allowed ("sphark bench rhs: --dims: '4' is not one of 1, 2, 3").
#pragma once

#include <CLI/CLI.hpp>

#include <optional>
#include <string>
#include <vector>

namespace sphark::cli {

// Exit status when an exception no check anticipated reaches main (out of memory, a bug):
// main prints it on one line instead of letting the program abort (docs/command.md).
constexpr int exit_unexpected = 4;

// The largest particle count an option accepts: 1e8 (the 2D `bench rhs --large` case of 1e7
// takes about 4 GB; ten times that is the most a large node holds).
constexpr double max_particle_count = 1e8;
// The largest thread count an option accepts (more than any machine this runs on).
constexpr double max_threads = 1024;

// v as a person writes it: 1000, 0.5, 1e8 (not 1.000000e+08 or 309 digits).
std::string readable(double v);

// A whole number (also written 1e3) from lo to hi; the value is rewritten as digits, so that
// integer options accept "1e3" too.
CLI::Validator whole_number(double lo, double hi);
// A finite number; above lo (lo_open) or from lo, up to hi.
CLI::Validator real_number(double lo, double hi, bool lo_open);
// A finite number (no range: e.g. a coordinate).
CLI::Validator finite_number();
// One of `choices`, listed in the message.
CLI::Validator one_of(const std::vector<std::string>& choices);
// A non-empty string (an empty path would silently mean "no file").
CLI::Validator non_empty(const std::string& what);

// The parser's messages on one line, prefixed with the subcommand ("sphark bench rhs: ..."),
// and for a missing or unknown subcommand the list of the valid ones.
std::string failure_message(const CLI::App* app, const CLI::Error& e);

// The path of cases/NAME, a case a bench defaults to: in the working directory's cases/, else
// the installed copy (PREFIX/share/sphark/cases beside the executable's PREFIX/bin), else the
// source tree's the command was built from. std::runtime_error naming the places looked in if
// none has it.
std::string default_case(const std::string& name);

// An output file of a bench (--csv, --json), checked before the bench runs as `run` checks its
// output: not a directory, not an existing file unless force, and creatable (probed by creating
// and removing it). The problem, or nothing.
std::optional<std::string> output_file_problem(const std::string& path, bool force);

// The --csv / --json files of a bench: check() before the bench runs (prints the message and
// returns the exit status, or 0), write() at the end (false, with the message printed, if a file
// could not be written).
struct OutputFiles {
  std::string command;  // "sphark bench rhs"
  std::string csv, json;
  bool force = false;
  int check() const;
  bool write(const std::string& csv_text, const std::string& json_text) const;
};
// Declares --csv FILE, --json FILE and -f/--force on `cmd`.
void add_output_files(CLI::App& cmd, OutputFiles& files);

}  // namespace sphark::cli
