#include "options.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <tuple>
#include <utility>

#include "sphark/run.hpp"

namespace sphark::cli {
namespace {

// The whole of s as a number (strtod: also nan, inf, 1e3), or nothing.
std::optional<double> parse_number(const std::string& s) {
  if (s.empty() || std::isspace(static_cast<unsigned char>(s.front()))) return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size()) return std::nullopt;
  return v;  // out of range of double: ±inf (ERANGE), refused by the range check
}

std::string in_quotes(const std::string& s) { return "'" + s + "'"; }

std::string list(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& s : items) out += (out.empty() ? "" : ", ") + s;
  return out;
}

}  // namespace

std::string readable(double v) {
  std::ostringstream o;
  o.precision(6);
  o << v;
  std::string s = o.str();
  // 1e+08 -> 1e8, 1e-05 -> 1e-5
  if (const auto e = s.find('e'); e != std::string::npos) {
    std::string exponent = s.substr(e + 1);
    const bool negative = exponent.front() == '-';
    if (exponent.front() == '+' || negative) exponent.erase(0, 1);
    exponent.erase(0, std::min(exponent.find_first_not_of('0'), exponent.size() - 1));
    s = s.substr(0, e) + "e" + (negative ? "-" : "") + exponent;
  }
  return s;
}

CLI::Validator whole_number(double lo, double hi) {
  const std::string allowed = "a whole number from " + readable(lo) + " to " + readable(hi);
  return CLI::Validator(
      [lo, hi, allowed](std::string& s) -> std::string {
        const auto v = parse_number(s);
        if (!v || !std::isfinite(*v) || *v != std::floor(*v) || *v < lo || *v > hi)
          return in_quotes(s) + " is not " + allowed;
        s = std::to_string(static_cast<long long>(*v));
        return {};
      },
      readable(lo) + ".." + readable(hi));
}

CLI::Validator real_number(double lo, double hi, bool lo_open) {
  const std::string allowed =
      std::string("a number ") + (lo_open ? "above " : "from ") + readable(lo) + (lo_open ? " and up to " : " to ") +
      readable(hi);
  return CLI::Validator(
      [lo, hi, lo_open, allowed](std::string& s) -> std::string {
        const auto v = parse_number(s);
        // NaN fails every comparison: !(v > lo) refuses it too.
        if (!v || !std::isfinite(*v) || (lo_open ? !(*v > lo) : !(*v >= lo)) || !(*v <= hi))
          return in_quotes(s) + " is not " + allowed;
        return {};
      },
      std::string(lo_open ? "(" : "[") + readable(lo) + ", " + readable(hi) + "]");
}

CLI::Validator finite_number() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        const auto v = parse_number(s);
        if (!v || !std::isfinite(*v)) return in_quotes(s) + " is not a finite number";
        return {};
      },
      "FINITE");
}

CLI::Validator one_of(const std::vector<std::string>& choices) {
  return CLI::Validator(
      [choices](std::string& s) -> std::string {
        for (const auto& c : choices)
          if (s == c) return {};
        return in_quotes(s) + " is not one of " + list(choices);
      },
      "{" + list(choices) + "}");
}

CLI::Validator non_empty(const std::string& what) {
  return CLI::Validator(
      [what](std::string& s) -> std::string { return s.empty() ? "empty; a " + what + " is required" : std::string(); },
      "");
}

std::string failure_message(const CLI::App* app, const CLI::Error& e) {
  // The subcommand the error belongs to: the deepest one the parser entered.
  const CLI::App* at = app;
  std::string name = "sphark";
  for (auto subs = at->get_subcommands(); !subs.empty(); subs = at->get_subcommands()) {
    at = subs.front();
    name += " " + at->get_name();
  }
  const auto children = at->get_subcommands([](const CLI::App*) { return true; });
  if (!children.empty() && at->get_subcommands().empty()) {
    // A command that needs a subcommand got none, or one it does not know ("sphark fly").
    std::vector<std::string> names;
    for (const auto* c : children) names.push_back(c->get_name());
    const auto rest = at->remaining();
    if (!rest.empty()) {
      const bool option = !rest.front().empty() && rest.front().front() == '-';
      return name + ": " + in_quotes(rest.front()) + (option ? " is not an option of " + name : " is not a command") +
             "; commands: " + list(names) + "\n";
    }
    if (dynamic_cast<const CLI::RequiredError*>(&e))
      return name + ": a command is required: " + list(names) + " (" + name + " --help)\n";
  }
  std::string what = e.what();
  for (char& c : what)
    if (c == '\n') c = ' ';
  // CLI11's words for an option of one value given twice ("--csv a --csv b").
  const std::string twice = "At Most 1 required but received ";
  if (const auto at_most = what.find(twice); at_most != std::string::npos)
    what = what.substr(0, at_most) + "given " + what.substr(at_most + twice.size()) + " times; it takes one value";
  return name + ": " + what + " (" + name + " --help)\n";
}

std::string default_case(const std::string& name) {
  namespace fs = std::filesystem;
  std::vector<fs::path> places{fs::path("cases")};
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);  // PREFIX/bin/sphark
  if (!ec) places.push_back(exe.parent_path().parent_path() / SPHARK_INSTALLED_CASES);
  places.push_back(fs::path(SPHARK_SOURCE_CASES));
  std::string looked;
  for (const fs::path& dir : places) {
    const fs::path p = dir / name;
    if (fs::is_regular_file(p, ec)) return p.string();
    looked += (looked.empty() ? "" : ", ") + dir.string();
  }
  throw std::runtime_error("the default case " + name + " is in none of " + looked + "; give a case file");
}

std::optional<std::string> output_file_problem(const std::string& path, bool force) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const auto status = fs::status(path, ec);
  if (fs::is_directory(status)) return std::string("is a directory");
  if (fs::exists(status)) {
    if (!force) return std::string("already exists (-f/--force overwrites it)");
    const int fd = ::open(path.c_str(), O_WRONLY);  // no O_TRUNC: the old results stay until the end
    if (fd < 0) return std::string("cannot be written: ") + std::strerror(errno);
    ::close(fd);
    return std::nullopt;
  }
  // A real probe rather than access(): it also sees a read-only file system, and root.
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0644);
  if (fd < 0) return std::string("cannot be created: ") + std::strerror(errno);
  ::close(fd);
  ::unlink(path.c_str());
  return std::nullopt;
}

int OutputFiles::check() const {
  namespace fs = std::filesystem;
  if (!csv.empty() && !json.empty() && fs::absolute(csv).lexically_normal() == fs::absolute(json).lexically_normal()) {
    std::cerr << command << ": --json " << json << ": the same file as --csv\n";
    return ::sphark::exit_bad_input;
  }
  for (const auto& [option, path] : {std::pair<const char*, const std::string&>{"--csv", csv}, {"--json", json}}) {
    if (path.empty()) continue;
    if (const auto problem = output_file_problem(path, force)) {
      std::cerr << command << ": " << option << " " << path << ": " << *problem << "\n";
      return ::sphark::exit_io_error;
    }
  }
  return 0;
}

bool OutputFiles::write(const std::string& csv_text, const std::string& json_text) const {
  bool ok = true;
  for (const auto& [option, path, text] : {std::tuple<const char*, const std::string&, const std::string&>{"--csv", csv, csv_text},
                                           {"--json", json, json_text}}) {
    if (path.empty()) continue;
    std::ofstream f(path);
    f << text;
    f.close();
    if (!f) {
      std::cerr << command << ": " << option << " " << path << ": writing failed: " << std::strerror(errno) << "\n";
      ok = false;
    }
  }
  return ok;
}

void add_output_files(CLI::App& cmd, OutputFiles& files) {
  files.command = "sphark bench " + cmd.get_name();
  cmd.add_option("--csv", files.csv, "Write the results as CSV to FILE (refused before the run if it cannot be written)")
            ->type_name("FILE")
      ->check(non_empty("file path"));
  cmd.add_option("--json", files.json, "Write the results as JSON to FILE (likewise)")
      ->type_name("FILE")
      ->check(non_empty("file path"));
  cmd.add_flag("-f,--force", files.force, "Overwrite an existing --csv / --json file (else refused, as by run)");
}

}  // namespace sphark::cli
