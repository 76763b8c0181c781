// Case files: TOML -> validated Scene (config.hpp).
//
// Layout of this file:
//   1. the schema: every valid key, its type, whether it is required and its allowed range;
//      unknown-key checks, suggestions and most type/range messages are derived from it;
//   2. the lists of names (boundary kinds, integrator methods and modes, Butcher tables);
//   3. message helpers (locations, value display, edit distance);
//   4. overrides;
//   5. the reader that turns the checked TOML tree into a Scene.
#include "sphark/config.hpp"

#include "sphark/boundary/registry.hpp"
#include "sphark/expressions.hpp"

// Debian's libtomlplusplus is a compiled shared library (its CMake/pkg-config files add these
// two definitions; repeat them here so that a plain compile line links too).
#ifndef TOML_HEADER_ONLY
#define TOML_HEADER_ONLY 0
#endif
#ifndef TOML_SHARED_LIB
#define TOML_SHARED_LIB 1
#endif
#include <toml++/toml.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace sphark {
namespace {

// ============================================================================ 1. schema

enum class Type { integer, number, boolean, string, number_array, table, table_array };

struct Bound {
  double value;
  bool inclusive;
};

struct TableSchema;

struct KeySchema {
  std::string_view name;
  Type type;
  bool required = false;
  std::optional<Bound> lo = std::nullopt;  // numbers: allowed range
  std::optional<Bound> hi = std::nullopt;
  std::string_view allowed = {};       // replaces the text derived from the range ("1, 2 or 3")
  const TableSchema* table = nullptr;  // Type::table / Type::table_array: its keys
  bool expression = false;             // a number (array) whose values may also be expression strings
};

struct TableSchema {
  std::string_view title;  // how messages name the table
  std::vector<KeySchema> keys;

  const KeySchema* find(std::string_view name) const {
    for (const KeySchema& k : keys)
      if (k.name == name) return &k;
    return nullptr;
  }
  const KeySchema& at(std::string_view name) const {
    if (const KeySchema* k = find(name)) return *k;
    throw std::logic_error("config.cpp: key '" + std::string(name) + "' missing from schema " +
                           std::string(title));
  }
};

constexpr Bound above(double v) { return {v, false}; }
constexpr Bound at_least(double v) { return {v, true}; }
constexpr Bound below(double v) { return {v, false}; }
constexpr Bound at_most(double v) { return {v, true}; }

const TableSchema domain_schema{"[domain]",
                                {
                                    {.name = "min", .type = Type::number_array, .required = true},
                                    {.name = "max", .type = Type::number_array, .required = true},
                                }};

// [boundary.inflow]: the prescribed state of inflow sides (SPEC §2.3).
const TableSchema inflow_schema{
    "[boundary.inflow]",
    {
        {.name = "density", .type = Type::number, .required = true, .lo = above(0.0)},
        {.name = "pressure", .type = Type::number, .required = true, .lo = at_least(0.0)},
        {.name = "velocity", .type = Type::number_array, .required = true},
    }};

// [boundary.outflow]: plain (the paper's) or with a buffer zone.
const TableSchema outflow_schema{"[boundary.outflow]",
                                 {
                                     {.name = "buffer", .type = Type::boolean},
                                 }};

// [boundary.monaghan]: the repulsive force (25) of Monaghan wall particles.
const TableSchema monaghan_schema{"[boundary.monaghan]",
                                  {
                                      {.name = "D", .type = Type::number, .lo = above(0.0)},
                                      {.name = "r0", .type = Type::number, .lo = above(0.0)},
                                  }};

// [boundary.morris]: how Morris wall particles enter the sums (src/boundary/morris.cpp, docs/boundaries.md).
const TableSchema morris_schema{"[boundary.morris]",
                                {
                                    {.name = "mirror", .type = Type::boolean},
                                }};

// Per side (x_min ...) or per axis (x = both sides). Kinds: the registry (boundary/registry.hpp).
const TableSchema boundary_schema{"[boundary]",
                                  {
                                      {.name = "inflow", .type = Type::table, .table = &inflow_schema},
                                      {.name = "outflow", .type = Type::table, .table = &outflow_schema},
                                      {.name = "monaghan", .type = Type::table, .table = &monaghan_schema},
                                      {.name = "morris", .type = Type::table, .table = &morris_schema},
                                      {.name = "x_min", .type = Type::string},
                                      {.name = "x_max", .type = Type::string},
                                      {.name = "y_min", .type = Type::string},
                                      {.name = "y_max", .type = Type::string},
                                      {.name = "z_min", .type = Type::string},
                                      {.name = "z_max", .type = Type::string},
                                      {.name = "x", .type = Type::string},
                                      {.name = "y", .type = Type::string},
                                      {.name = "z", .type = Type::string},
                                  }};

const TableSchema region_schema{
    "[[regions]]",
    {
        {.name = "name", .type = Type::string},
        {.name = "min", .type = Type::number_array, .required = true},
        {.name = "max", .type = Type::number_array, .required = true},
        // density, pressure, velocity components: numbers or expressions (expressions.hpp)
        {.name = "density", .type = Type::number, .required = true, .lo = above(0.0), .expression = true},
        {.name = "pressure", .type = Type::number, .required = true, .lo = at_least(0.0), .expression = true},
        {.name = "velocity", .type = Type::number_array, .expression = true},
        {.name = "velocity_radial", .type = Type::number},  // scene.hpp Region
        {.name = "centre", .type = Type::number_array},     // the origin of r in expressions
    }};

// [blast] and [perturbation] (scene.hpp Blast, Perturbation): set-ups of the stability cases.
const TableSchema blast_schema{"[blast]",
                               {
                                   {.name = "energy", .type = Type::number, .required = true, .lo = above(0.0)},
                                   {.name = "radius", .type = Type::number, .required = true, .lo = above(0.0)},
                                   {.name = "centre", .type = Type::number_array},
                               }};
const TableSchema perturbation_schema{
    "[perturbation]",
    {
        {.name = "velocity", .type = Type::number, .required = true},
        {.name = "wavelengths", .type = Type::integer, .lo = at_least(1.0)},
    }};

const TableSchema particles_schema{
    "[particles]",
    {
        {.name = "count", .type = Type::integer, .required = true, .lo = at_least(1.0)},
        {.name = "h_factor", .type = Type::number, .lo = above(0.0)},
        {.name = "smooth_interfaces", .type = Type::boolean},
        {.name = "h", .type = Type::number, .lo = above(0.0)},  // with initial.file only
    }};

// [initial] (user_initial.hpp): the particles from an HDF5 file instead of [[regions]] / [disk].
const TableSchema initial_schema{"[initial]",
                                 {
                                     {.name = "file", .type = Type::string, .required = true},
                                     {.name = "snapshot", .type = Type::integer},
                                 }};

const TableSchema viscosity_schema{"[viscosity]",
                                   {
                                       {.name = "enabled", .type = Type::boolean},
                                       {.name = "alpha", .type = Type::number, .lo = at_least(0.0)},
                                       {.name = "beta", .type = Type::number, .lo = at_least(0.0)},
                                       {.name = "epsilon", .type = Type::number, .lo = at_least(0.0)},
                                   }};

const TableSchema integrator_schema{
    "[integrator]",
    {
        {.name = "method", .type = Type::string},
        {.name = "courant", .type = Type::number, .lo = above(0.0), .hi = below(2.0)},
        {.name = "mode", .type = Type::string},
        {.name = "table", .type = Type::string},
        {.name = "rtol", .type = Type::number, .lo = above(0.0)},
        {.name = "atol", .type = Type::number, .lo = above(0.0)},
        {.name = "max_steps", .type = Type::integer, .lo = at_least(1.0)},
    }};

const TableSchema output_schema{"[output]",
                                {
                                    {.name = "times", .type = Type::number_array, .required = true},
                                    {.name = "file", .type = Type::string},
                                    {.name = "initial_snapshot", .type = Type::boolean},
                                }};

// [external] (external_force.hpp): absent means no external force.
const TableSchema halo_schema{"[external.halo]",
                              {
                                  {.name = "rho0", .type = Type::number, .required = true, .lo = at_least(0.0)},
                                  {.name = "a", .type = Type::number, .required = true, .lo = above(0.0)},
                                  {.name = "G", .type = Type::number, .lo = above(0.0)},
                                  {.name = "centre", .type = Type::number_array},
                              }};

const TableSchema external_schema{"[external]",
                                  {
                                      {.name = "uniform", .type = Type::number_array},
                                      {.name = "halo", .type = Type::table, .table = &halo_schema},
                                  }};

// [disk] (scene.hpp Disk, setup.hpp make_disk): the alternative to [[regions]].
const TableSchema disk_schema{"[disk]",
                              {
                                  {.name = "centre", .type = Type::number_array},
                                  {.name = "rho0", .type = Type::number, .required = true, .lo = above(0.0)},
                                  {.name = "scale", .type = Type::number, .required = true, .lo = above(0.0)},
                                  {.name = "radius", .type = Type::number, .required = true, .lo = above(0.0)},
                                  {.name = "initial_pressure", .type = Type::string, .required = true},
                                  {.name = "eos", .type = Type::string},  // renamed: a message says so
                                  {.name = "sound_speed", .type = Type::number, .lo = above(0.0)},
                                  {.name = "K", .type = Type::number, .lo = above(0.0)},
                              }};

// [eos] (eos.hpp): the equation of state of the run.
const TableSchema eos_schema{"[eos]",
                             {
                                 {.name = "kind", .type = Type::string},
                                 {.name = "sound_speed", .type = Type::number, .lo = above(0.0)},
                             }};

// [sph]: the scheme's choices (kernels/kernels.hpp; scene.hpp SchemeOptions).
const TableSchema sph_schema{"[sph]",
                             {
                                 {.name = "kernel", .type = Type::string},
                                 {.name = "scheme", .type = Type::string},
                                 {.name = "smoothing_length", .type = Type::string},
                                 {.name = "conductivity", .type = Type::number, .lo = at_least(0.0), .hi = at_most(10.0)},
                                 {.name = "conductivity_signal", .type = Type::string},
                                 {.name = "conductivity_threshold", .type = Type::number, .lo = at_least(0.0), .hi = at_most(0.1)},
                                 {.name = "viscosity_switch", .type = Type::string},
                                 {.name = "alpha_min", .type = Type::number, .lo = at_least(0.0)},
                                 {.name = "balsara", .type = Type::boolean},
                             }};

// Tables are not required as such: a missing table reads as empty, and its required keys then report
// themselves missing ("particles.count: missing required key").
const TableSchema root_schema{
    "the top level",
    {
        {.name = "dimension",
         .type = Type::integer,
         .required = true,
         .lo = at_least(1.0),
         .hi = at_most(3.0),
         .allowed = "1, 2 or 3"},
        {.name = "gamma", .type = Type::number, .lo = above(1.0)},
        {.name = "eos", .type = Type::table, .table = &eos_schema},
        {.name = "sph", .type = Type::table, .table = &sph_schema},
        {.name = "domain", .type = Type::table, .table = &domain_schema},
        {.name = "boundary", .type = Type::table, .table = &boundary_schema},
        {.name = "regions", .type = Type::table_array, .required = true, .table = &region_schema},
        {.name = "particles", .type = Type::table, .table = &particles_schema},
        {.name = "viscosity", .type = Type::table, .table = &viscosity_schema},
        {.name = "integrator", .type = Type::table, .table = &integrator_schema},
        {.name = "output", .type = Type::table, .table = &output_schema},
        {.name = "disk", .type = Type::table, .table = &disk_schema},
        {.name = "initial", .type = Type::table, .table = &initial_schema},
        {.name = "external", .type = Type::table, .table = &external_schema},
        {.name = "blast", .type = Type::table, .table = &blast_schema},
        {.name = "perturbation", .type = Type::table, .table = &perturbation_schema},
    }};

// ============================================================================ 2. names

template <class E>
struct Named {
  std::string_view name;
  E value;
};

// Boundary kinds (SPEC §2): the registry's names (boundary/registry.hpp).
const std::vector<Named<BoundaryKind>>& boundary_kind_names() {
  static const std::vector<Named<BoundaryKind>> names = [] {
    std::vector<Named<BoundaryKind>> v;
    for (const BoundaryKindInfo& k : boundary_kinds()) v.push_back({k.name, k.kind});
    return v;
  }();
  return names;
}

const std::vector<Named<KernelKind>>& kernel_names() {
  static const std::vector<Named<KernelKind>> names = [] {
    std::vector<Named<KernelKind>> v;
    for (const KernelInfo& k : kernel_kinds) v.push_back({k.name, k.kind});
    return v;
  }();
  return names;
}

constexpr std::array eos_kinds{
    Named<EquationOfState::Kind>{"ideal_gas", EquationOfState::Kind::ideal_gas},
    Named<EquationOfState::Kind>{"isothermal", EquationOfState::Kind::isothermal},
};

constexpr std::array integrator_methods{
    Named<IntegratorMethod>{"rk2", IntegratorMethod::rk2},
    Named<IntegratorMethod>{"arkode", IntegratorMethod::arkode},
    Named<IntegratorMethod>{"cvode", IntegratorMethod::cvode},  // CVODE Adams; uses rtol, atol, courant
};

constexpr std::array step_modes{
    Named<StepMode>{"fixed", StepMode::fixed},
    Named<StepMode>{"adaptive", StepMode::adaptive},
};

// Explicit Butcher tables accepted for integrator.table; `embedded`: has an error estimate
// (needed by mode = "adaptive").
struct ButcherName {
  std::string_view name;
  bool embedded;
};
constexpr std::string_view arkode_prefix = "ARKODE_";
constexpr std::string_view fixed_default_table = "midpoint";
constexpr std::string_view adaptive_default_table = "ARKODE_HEUN_EULER_2_1_2";
constexpr std::array butcher_tables{
    ButcherName{"midpoint", false},
    ButcherName{"ARKODE_HEUN_EULER_2_1_2", true},
    ButcherName{"ARKODE_BOGACKI_SHAMPINE_4_2_3", true},
    ButcherName{"ARKODE_ARK324L2SA_ERK_4_2_3", true},
    ButcherName{"ARKODE_ZONNEVELD_5_3_4", true},
    ButcherName{"ARKODE_ARK436L2SA_ERK_6_3_4", true},
    ButcherName{"ARKODE_SAYFY_ABURUB_6_3_4", true},
    ButcherName{"ARKODE_CASH_KARP_6_4_5", true},
    ButcherName{"ARKODE_FEHLBERG_6_4_5", true},
    ButcherName{"ARKODE_DORMAND_PRINCE_7_4_5", true},
    ButcherName{"ARKODE_ARK548L2SA_ERK_8_4_5", true},
    ButcherName{"ARKODE_VERNER_8_5_6", true},
    ButcherName{"ARKODE_FEHLBERG_13_7_8", true},
    ButcherName{"ARKODE_KNOTH_WOLKE_3_3", false},
    ButcherName{"ARKODE_ARK437L2SA_ERK_7_3_4", true},
    ButcherName{"ARKODE_ARK548L2SAb_ERK_8_4_5", true},
};

constexpr std::array disk_pressure_names{
    Named<DiskPressure>{"isothermal", DiskPressure::isothermal},
    Named<DiskPressure>{"polytropic", DiskPressure::polytropic},
};

constexpr std::array<std::string_view, 3> axis_names{"x", "y", "z"};

// ============================================================================ 3. helpers

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

bool iequal(std::string_view a, std::string_view b) { return lower(a) == lower(b); }

std::string trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t\r\n");
  return std::string(s.substr(first, last - first + 1));
}

// Levenshtein distance, case-insensitive.
std::size_t edit_distance(std::string_view a_in, std::string_view b_in) {
  const std::string a = lower(a_in), b = lower(b_in);
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

template <class Range, class NameOf>
std::string_view nearest(std::string_view word, const Range& candidates, NameOf name_of) {
  std::string_view best;
  std::size_t best_distance = std::numeric_limits<std::size_t>::max();
  for (const auto& c : candidates) {
    const std::string_view n = name_of(c);
    const std::size_t d = edit_distance(word, n);
    if (d < best_distance) {
      best_distance = d;
      best = n;
    }
  }
  return best;
}

// "1 element", "2 elements"
std::string elements(std::size_t n) { return std::to_string(n) + (n == 1 ? " element" : " elements"); }

std::string join_path(std::string_view prefix, std::string_view key) {
  return prefix.empty() ? std::string(key) : std::string(prefix) + "." + std::string(key);
}

// Shortest text that reads back as v ("0.1", "2", "1e-08").
std::string shortest(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  const auto result = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, result.ptr);
}

// A float as TOML writes it: always with a '.' or exponent ("2.0", "0.1", "1e-08").
std::string format_double(double v) {
  std::string s = shortest(v);
  if (std::isfinite(v) && s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

std::string quote(std::string_view s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        out += c;
    }
  }
  return out + "\"";
}

// A value as it would appear in the case (tables abbreviated).
std::string show(const toml::node& n) {
  if (const auto* s = n.as_string()) return quote(s->get());
  if (const auto* i = n.as_integer()) return std::to_string(i->get());
  if (const auto* f = n.as_floating_point()) return format_double(f->get());
  if (const auto* b = n.as_boolean()) return b->get() ? "true" : "false";
  if (const auto* a = n.as_array()) {
    std::string out = "[";
    for (std::size_t i = 0; i < a->size(); ++i) out += (i ? ", " : "") + show(*a->get(i));
    return out + "]";
  }
  if (const auto* t = n.as_table()) return t->empty() ? "{}" : "{...}";
  std::ostringstream os;
  os << toml::node_view<const toml::node>{n};
  return os.str();
}

std::string show_vector(const std::array<double, 3>& v, int dim) {
  std::string out = "[";
  for (int d = 0; d < dim; ++d) out += (d ? ", " : "") + format_double(v[d]);
  return out + "]";
}

std::string kind_of(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a float";
    case toml::node_type::boolean:
      return "a boolean";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::table:
      return "a table";
    case toml::node_type::date:
      return "a date";
    case toml::node_type::time:
      return "a time";
    case toml::node_type::date_time:
      return "a date-time";
    default:
      return "nothing";
  }
}

// The allowed values of a number key: "> 0", "in (0, 2)", "1, 2 or 3"; "" if unrestricted.
std::string range_text(const KeySchema& k) {
  if (!k.allowed.empty()) return std::string(k.allowed);
  if (k.lo && k.hi)
    return "in " + std::string(k.lo->inclusive ? "[" : "(") + shortest(k.lo->value) + ", " +
           shortest(k.hi->value) + (k.hi->inclusive ? "]" : ")");
  if (k.lo) return (k.lo->inclusive ? ">= " : "> ") + shortest(k.lo->value);
  if (k.hi) return (k.hi->inclusive ? "<= " : "< ") + shortest(k.hi->value);
  return {};
}

std::string type_text(const KeySchema& k) {
  switch (k.type) {
    case Type::integer:
      return "an integer";
    case Type::number:
      return "a number";
    case Type::boolean:
      return "a boolean (true or false)";
    case Type::string:
      return "a string";
    case Type::number_array:
      return "an array of numbers";
    case Type::table:
      return "a table " + std::string(k.table->title);
    case Type::table_array:
      return "an array of tables " + std::string(k.table->title);
  }
  return {};
}

// "valid keys in [particles]: count, h_factor"
std::string valid_keys_text(const TableSchema& s) {
  std::string out = "valid keys in " + std::string(s.title) + ": ";
  for (std::size_t i = 0; i < s.keys.size(); ++i) out += (i ? ", " : "") + std::string(s.keys[i].name);
  return out;
}

// The message part for an unknown key `name` of table `s` whose path prefix is `prefix`.
std::string unknown_key_text(std::string_view name, const TableSchema& s, std::string_view prefix) {
  const std::string_view best = nearest(name, s.keys, [](const KeySchema& k) { return k.name; });
  return "unknown key; did you mean '" + join_path(prefix, best) + "'? (" + valid_keys_text(s) + ")";
}

template <class Names>
std::string names_text(const Names& names) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) out += (i ? ", " : "") + quote(names[i].name);
  return out;
}

// ============================================================================ messages / locations

class Messages {
 public:
  explicit Messages(std::string file) : file_(std::move(file)) {}

  const std::string& file() const { return file_; }

  // "FILE:LINE" for a node of the file, "FILE (override)" for one made by an override.
  std::string where(const toml::node* n) const {
    if (n) {
      const toml::source_region& src = n->source();
      if (src.path && *src.path == file_ && src.begin.line > 0)
        return file_ + ":" + std::to_string(src.begin.line);
      return file_ + " (override)";
    }
    return file_;
  }
  std::string where(const toml::key& k, const toml::node& n) const {
    const toml::source_region& src = k.source();
    if (src.path && *src.path == file_ && src.begin.line > 0)
      return file_ + ":" + std::to_string(src.begin.line);
    return where(&n);
  }

  // FILE:LINE: PATH = VALUE: WHAT
  [[noreturn]] void fail(const toml::node* n, std::string_view path, std::string_view what) const {
    std::string msg = where(n) + ": " + std::string(path);
    if (n && !n->is_table() && !n->is_array_of_tables()) msg += " = " + show(*n);
    throw CaseError(msg + ": " + std::string(what));
  }

 private:
  std::string file_;
};

// ============================================================================ 4. overrides

constexpr std::string_view override_source = "(override)";

// VALUE as TOML, or as a string if it is not a TOML value.
toml::table parse_override_value(const std::string& value) {
  try {
    toml::table parsed = toml::parse("v = " + value, override_source);
    if (parsed.size() == 1 && parsed.contains("v")) return parsed;
  } catch (const toml::parse_error&) {
  }
  toml::table fallback;
  fallback.insert("v", value);
  return fallback;
}

bool parse_index(std::string_view s, std::size_t& out) {
  if (s.empty()) return false;
  const auto result = std::from_chars(s.data(), s.data() + s.size(), out);
  return result.ec == std::errc{} && result.ptr == s.data() + s.size();
}

void apply_override(toml::table& root, const std::string& spec, const Messages& msg) {
  const std::string head = msg.file() + ": override '" + spec + "': ";
  const auto eq = spec.find('=');
  if (eq == std::string::npos) throw CaseError(head + "expected KEY=VALUE, e.g. particles.count=200");
  const std::string key = trim(std::string_view(spec).substr(0, eq));
  const std::string value = trim(std::string_view(spec).substr(eq + 1));

  std::vector<std::string> parts;
  for (std::size_t start = 0;;) {
    const auto dot = key.find('.', start);
    parts.push_back(key.substr(start, dot == std::string::npos ? std::string::npos : dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  for (const std::string& p : parts)
    if (p.empty()) throw CaseError(head + "KEY must be a dotted path such as particles.count");

  toml::table parsed = parse_override_value(value);
  toml::node& new_value = *parsed.get("v");

  toml::table* table = &root;
  const TableSchema* schema = &root_schema;
  std::string prefix;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const std::string& part = parts[i];
    const std::string path = join_path(prefix, part);
    const KeySchema* k = schema->find(part);
    if (!k) throw CaseError(head + path + ": " + unknown_key_text(part, *schema, prefix));
    const bool last = i + 1 == parts.size();
    if (last) {
      new_value.visit([&](auto& v) { table->insert_or_assign(part, std::move(v)); });
      return;
    }
    toml::node* existing = table->get(part);
    switch (k->type) {
      case Type::table: {
        if (!existing) existing = &table->insert_or_assign(part, toml::table{}).first->second;
        if (!existing->is_table())
          throw CaseError(head + path + " is " + kind_of(*existing) + " in the case, not a table");
        table = existing->as_table();
        schema = k->table;
        prefix = path;
        break;
      }
      case Type::table_array:
      case Type::number_array: {
        toml::array* array = existing ? existing->as_array() : nullptr;
        if (!array)
          throw CaseError(head + path + (existing ? " is " + kind_of(*existing) : " is not in the case") +
                          "; cannot set " + path + "." + parts[i + 1]);
        std::size_t index = 0;
        if (!parse_index(parts[i + 1], index))
          throw CaseError(head + path + "." + parts[i + 1] + ": expected an index after '" + path + "' (" +
                          path + " has " + elements(array->size()) + ", counted from 0)");
        if (index >= array->size())
          throw CaseError(head + path + "." + parts[i + 1] + ": index out of range; " + path + " has " +
                          elements(array->size()) + ", counted from 0");
        ++i;
        const std::string element_path = path + "." + parts[i];
        if (i + 1 == parts.size()) {  // replace the whole element
          new_value.visit([&](auto& v) {
            array->replace(array->cbegin() + static_cast<std::ptrdiff_t>(index), std::move(v));
          });
          return;
        }
        toml::node* element = array->get(index);
        if (k->type == Type::number_array || !element->is_table())
          throw CaseError(head + element_path + " is " + kind_of(*element) + ", not a table; " +
                          join_path(element_path, parts[i + 1]) + " does not exist");
        table = element->as_table();
        schema = k->table;
        prefix = element_path;
        break;
      }
      default:
        throw CaseError(head + path + " is a single value, not a table; " + join_path(path, parts[i + 1]) +
                        " does not exist");
    }
  }
}

// ============================================================================ unknown keys

void check_unknown_keys(const toml::table& table, const TableSchema& schema, const std::string& prefix,
                        const Messages& msg) {
  for (const auto& [key, node] : table) {
    const std::string path = join_path(prefix, key.str());
    const KeySchema* k = schema.find(key.str());
    if (!k) {
      std::string text = msg.where(key, node) + ": " + path;
      if (!node.is_table() && !node.is_array_of_tables()) text += " = " + show(node);
      throw CaseError(text + ": " + unknown_key_text(key.str(), schema, prefix));
    }
    if (k->type == Type::table && node.is_table()) {
      check_unknown_keys(*node.as_table(), *k->table, path, msg);
    } else if (k->type == Type::table_array && node.is_array()) {
      const toml::array& array = *node.as_array();
      for (std::size_t i = 0; i < array.size(); ++i)
        if (const toml::table* element = array.get(i)->as_table())
          check_unknown_keys(*element, *k->table, path + "." + std::to_string(i), msg);
    }
  }
}

// ============================================================================ 5. reader

// One table of the case while reading: the TOML table (null when absent), its path, its schema.
struct Scope {
  const toml::table* table;
  std::string prefix;
  const TableSchema* schema;
  bool is_root = false;

  std::string path(std::string_view key) const { return join_path(prefix, key); }
  const toml::node* get(std::string_view key) const { return table ? table->get(key) : nullptr; }
};

class Reader {
 public:
  explicit Reader(const Messages& msg) : msg_(msg) {}

  // The node of `key`, or null if absent (CaseError if absent and required).
  const toml::node* fetch(const Scope& s, std::string_view key) const {
    const KeySchema& k = s.schema->at(key);
    const toml::node* n = s.get(key);
    if (!n && k.required) {
      const std::string loc = s.is_root || !s.table ? msg_.file() : msg_.where(s.table);
      std::string need = type_text(k);
      if (k.type == Type::table_array)
        need = "at least one " + std::string(k.table->title) + " table is required";
      if (const std::string r = range_text(k); !r.empty()) need += (k.allowed.empty() ? " " : ": ") + r;
      throw CaseError(loc + ": " + s.path(key) + ": missing required key (" + need + ")");
    }
    return n;
  }

  [[noreturn]] void wrong_type(const Scope& s, std::string_view key, const toml::node& n) const {
    const KeySchema& k = s.schema->at(key);
    std::string what = "expected " + type_text(k);
    if (k.expression) what += k.type == Type::number ? " or an expression string" : " (or expression strings)";
    what += ", got " + kind_of(n);
    if (n.is_string() && !n.source().path)  // made by parse_override_value's fallback
      what += " (the override value is not valid TOML, so it was taken as a string)";
    msg_.fail(&n, s.path(key), what);
  }

  Scope table(const Scope& s, std::string_view key) const {
    // A missing table is read as empty: its required keys then report themselves as missing.
    const KeySchema& k = s.schema->at(key);
    const toml::node* n = s.get(key);
    if (n && !n->is_table()) wrong_type(s, key, *n);
    return Scope{n ? n->as_table() : nullptr, s.path(key), k.table};
  }

  void check_range(const Scope& s, std::string_view key, const toml::node& n, double v) const {
    const KeySchema& k = s.schema->at(key);
    const bool low_ok = !k.lo || (k.lo->inclusive ? v >= k.lo->value : v > k.lo->value);
    const bool high_ok = !k.hi || (k.hi->inclusive ? v <= k.hi->value : v < k.hi->value);
    if (!low_ok || !high_ok) msg_.fail(&n, s.path(key), "must be " + range_text(k));
  }

  // The numeric value of a node that must be a finite number (integer or float).
  double as_number(const toml::node& n, std::string_view path, const Scope& s, std::string_view key) const {
    double v = 0.0;
    if (const auto* i = n.as_integer())
      v = static_cast<double>(i->get());
    else if (const auto* f = n.as_floating_point())
      v = f->get();
    else
      wrong_type(s, key, n);
    if (!std::isfinite(v)) msg_.fail(&n, path, "must be a finite number");
    return v;
  }

  bool number(const Scope& s, std::string_view key, double& out) const {
    const toml::node* n = fetch(s, key);
    if (!n) return false;
    const double v = as_number(*n, s.path(key), s, key);
    check_range(s, key, *n, v);
    out = v;
    return true;
  }

  bool integer(const Scope& s, std::string_view key, std::int64_t& out) const {
    const toml::node* n = fetch(s, key);
    if (!n) return false;
    const auto* i = n->as_integer();
    if (!i) wrong_type(s, key, *n);
    check_range(s, key, *n, static_cast<double>(i->get()));
    out = i->get();
    return true;
  }

  bool boolean(const Scope& s, std::string_view key, bool& out) const {
    const toml::node* n = fetch(s, key);
    if (!n) return false;
    const auto* b = n->as_boolean();
    if (!b) wrong_type(s, key, *n);
    out = b->get();
    return true;
  }

  bool string(const Scope& s, std::string_view key, std::string& out) const {
    const toml::node* n = fetch(s, key);
    if (!n) return false;
    const auto* str = n->as_string();
    if (!str) wrong_type(s, key, *n);
    out = str->get();
    return true;
  }

  // A string naming one of `names` (case-insensitive).
  template <class E, class Names>
  bool choice(const Scope& s, std::string_view key, const Names& names, std::string_view what, E& out) const {
    std::string text;
    if (!string(s, key, text)) return false;
    for (const Named<E>& n : names) {
      if (iequal(n.name, text)) {
        out = n.value;
        return true;
      }
    }
    msg_.fail(s.get(key), s.path(key), "unknown " + std::string(what) + "; valid: " + names_text(names));
  }

  std::vector<double> numbers(const Scope& s, std::string_view key, const toml::node& n) const {
    const toml::array* a = n.as_array();
    if (!a) wrong_type(s, key, n);
    std::vector<double> out;
    for (std::size_t i = 0; i < a->size(); ++i) {
      const toml::node& e = *a->get(i);
      if (!e.is_integer() && !e.is_floating_point())
        msg_.fail(&n, s.path(key),
                  "expected " + type_text(s.schema->at(key)) + ", but element " + std::to_string(i) + " is " +
                      kind_of(e));
      out.push_back(as_number(e, s.path(key), s, key));
    }
    return out;
  }

  // An array of exactly `dim` numbers; unused components of `out` are set to 0.
  bool vector(const Scope& s, std::string_view key, int dim, std::array<double, 3>& out) const {
    const toml::node* n = fetch(s, key);
    if (!n) return false;
    const std::vector<double> v = numbers(s, key, *n);
    if (v.size() != static_cast<std::size_t>(dim))
      msg_.fail(n, s.path(key),
                "must have " + std::to_string(dim) + (dim == 1 ? " component" : " components") +
                    " (dimension = " + std::to_string(dim) + "), not " + std::to_string(v.size()));
    out = {0.0, 0.0, 0.0};
    std::copy(v.begin(), v.end(), out.begin());
    return true;
  }

  const Messages& msg() const { return msg_; }

 private:
  const Messages& msg_;
};

// ---------------------------------------------------------------------------- sections

void read_domain(const Reader& r, const Scope& root, Scene& scene) {
  const Scope s = r.table(root, "domain");
  r.vector(s, "min", scene.dimension, scene.domain_min);
  r.vector(s, "max", scene.dimension, scene.domain_max);
  for (int d = 0; d < scene.dimension; ++d)
    if (!(scene.domain_max[d] > scene.domain_min[d]))
      r.msg().fail(s.get("max"), s.path("max"),
                   "must be greater than domain.min = " + show_vector(scene.domain_min, scene.dimension) +
                       " on every axis (axis " + std::string(axis_names[d]) + ")");
}

void read_boundary(const Reader& r, const Scope& root, Scene& scene) {
  const Scope s = r.table(root, "boundary");
  for (int axis = 0; axis < 3; ++axis) {
    const std::string both(axis_names[axis]);
    const std::string low = both + "_min", high = both + "_max";
    const toml::node* n_both = s.get(both);
    const toml::node* n_low = s.get(low);
    const toml::node* n_high = s.get(high);
    if (axis >= scene.dimension) {
      const std::array<std::pair<const std::string*, const toml::node*>, 3> given{
          {{&both, n_both}, {&low, n_low}, {&high, n_high}}};
      for (const auto& [name, node] : given)
        if (node)
          r.msg().fail(node, s.path(*name),
                       "the case has dimension = " + std::to_string(scene.dimension) + ", so axis " + both +
                           " does not exist");
      scene.boundary[axis] = {BoundaryKind::free, BoundaryKind::free};
      continue;
    }
    if (n_both && (n_low || n_high))
      r.msg().fail(n_both, s.path(both),
                   "give either " + s.path(both) + " (both sides) or " + s.path(low) + "/" + s.path(high) +
                       ", not both (" + s.path(n_low ? low : high) + " is also set)");
    std::array<BoundaryKind, 2> kinds{BoundaryKind::free, BoundaryKind::free};
    if (n_both) {
      r.choice(s, both, boundary_kind_names(), "boundary kind", kinds[0]);
      kinds[1] = kinds[0];
    } else {
      r.choice(s, low, boundary_kind_names(), "boundary kind", kinds[0]);
      r.choice(s, high, boundary_kind_names(), "boundary kind", kinds[1]);
    }
    // Kinds that pair the two sides of an axis (periodic; re-entry, SPEC §2.4) on both or neither.
    for (int side = 0; side < 2; ++side) {
      const BoundaryKindInfo& k = boundary_info(kinds[side]);
      if (!k.both_sides || kinds[1 - side] == kinds[side]) continue;
      const std::string& name = side == 0 ? low : high;
      const std::string& other = side == 0 ? high : low;
      r.msg().fail(s.get(name), s.path(name),
                   std::string(k.name) + " must be set on both sides of axis " + both + ", but " + s.path(other) +
                       " is " + quote(boundary_info(kinds[1 - side]).name) + "; set both, or use " + s.path(both) +
                       " = " + quote(k.name));
    }
    scene.boundary[axis] = kinds;
  }
  bool any_inflow = false;
  for (int axis = 0; axis < scene.dimension; ++axis)
    for (int side = 0; side < 2; ++side) any_inflow = any_inflow || scene.boundary[axis][side] == BoundaryKind::inflow;
  if (any_inflow) {
    const Scope in = r.table(s, "inflow");
    if (!in.table)
      r.msg().fail(s.table, s.path("inflow"),
                   "an inflow boundary needs its state: a [boundary.inflow] table with density, pressure, velocity");
    r.number(in, "density", scene.inflow.density);
    r.number(in, "pressure", scene.inflow.pressure);
    r.vector(in, "velocity", scene.dimension, scene.inflow.velocity);
  } else if (s.get("inflow")) {
    r.msg().fail(s.get("inflow"), s.path("inflow"), "[boundary.inflow] is given but no side is \"inflow\"");
  }
  const Scope out = r.table(s, "outflow");
  r.boolean(out, "buffer", scene.outflow_buffer);
  const Scope mon = r.table(s, "monaghan");
  r.number(mon, "D", scene.monaghan.D);
  r.number(mon, "r0", scene.monaghan.r0);
  const Scope mor = r.table(s, "morris");
  r.boolean(mor, "mirror", scene.morris_mirror);
}

// [[regions]] density, pressure: a number, or a string, an expression (expressions.hpp).
void read_field(const Reader& r, const Scope& s, std::string_view key, double& value,
                std::optional<FieldExpression>& expression) {
  if (const toml::node* n = s.get(key); n && n->is_string()) {
    expression = FieldExpression{n->as_string()->get(), r.msg().where(n) + ": " + s.path(key)};
    return;
  }
  r.number(s, key, value);
}

// [[regions]] velocity: numbers, or with some components expressions.
void read_velocity(const Reader& r, const Scope& s, int dim, Region& region) {
  const toml::node* n = s.get("velocity");
  const toml::array* a = n ? n->as_array() : nullptr;
  if (!a || std::none_of(a->begin(), a->end(), [](const toml::node& e) { return e.is_string(); })) {
    r.vector(s, "velocity", dim, region.state.velocity);
    return;
  }
  if (a->size() != static_cast<std::size_t>(dim))
    r.msg().fail(n, s.path("velocity"),
                 "must have " + std::to_string(dim) + " components (dimension = " + std::to_string(dim) + "), not " +
                     std::to_string(a->size()));
  for (int d = 0; d < dim; ++d) {
    const toml::node& e = *a->get(static_cast<std::size_t>(d));
    if (const auto* text = e.as_string())
      region.expressions.velocity[d] =
          FieldExpression{text->get(), r.msg().where(n) + ": " + s.path("velocity") + "." + std::to_string(d)};
    else
      region.state.velocity[d] = r.as_number(e, s.path("velocity"), s, "velocity");
  }
}

void read_regions(const Reader& r, const Scope& root, Scene& scene) {
  const toml::node* n = r.fetch(root, "regions");
  if (!n->is_array()) r.wrong_type(root, "regions", *n);
  const toml::array& array = *n->as_array();
  if (array.empty())
    r.msg().fail(n, "regions",
                 "at least one region is required (a [[regions]] table with min, max, "
                 "density, pressure)");
  const int dim = scene.dimension;
  for (std::size_t i = 0; i < array.size(); ++i) {
    const std::string prefix = "regions." + std::to_string(i);
    const toml::node& element = *array.get(i);
    if (!element.is_table())
      r.msg().fail(&element, prefix,
                   "expected a table " + std::string(region_schema.title) + ", got " + kind_of(element));
    const Scope s{element.as_table(), prefix, &region_schema};
    Region region;
    region.name = std::to_string(i);
    r.string(s, "name", region.name);
    r.vector(s, "min", dim, region.min);
    r.vector(s, "max", dim, region.max);
    read_field(r, s, "density", region.state.density, region.expressions.density);
    read_field(r, s, "pressure", region.state.pressure, region.expressions.pressure);
    // Where density and pressure are given, for the start check's message (setup.hpp).
    for (auto [key, source] : {std::pair{"density", &region.density_source}, std::pair{"pressure", &region.pressure_source}})
      if (const toml::node* f = s.get(key)) *source = r.msg().where(f) + ": " + s.path(key) + " = " + show(*f);
    read_velocity(r, s, dim, region);
    r.number(s, "velocity_radial", region.velocity_radial);
    if (r.vector(s, "centre", dim, region.expressions.centre) && !region.expressions.any())
      r.msg().fail(s.get("centre"), s.path("centre"),
                   "only for fields given as expressions (it is the origin of r); no field of this region is one");
    for (int d = 0; d < dim; ++d) {
      const std::string axis(axis_names[d]);
      if (!(region.max[d] > region.min[d]))
        r.msg().fail(s.get("max"), s.path("max"),
                     "must be greater than " + s.path("min") + " = " + show_vector(region.min, dim) +
                         " on every axis (axis " + axis + ")");
      if (region.min[d] < scene.domain_min[d])
        r.msg().fail(s.get("min"), s.path("min"),
                     "the region must lie inside the domain, but on axis " + axis +
                         " it starts below domain.min = " + show_vector(scene.domain_min, dim));
      if (region.max[d] > scene.domain_max[d])
        r.msg().fail(s.get("max"), s.path("max"),
                     "the region must lie inside the domain, but on axis " + axis +
                         " it ends above domain.max = " + show_vector(scene.domain_max, dim));
    }
    set_nominal_state(region, dim);  // after the box checks: the means are taken over the box
    for (std::size_t j = 0; j < scene.regions.size(); ++j) {
      const Region& other = scene.regions[j];
      bool overlap = true;
      for (int d = 0; d < dim; ++d)
        overlap = overlap && std::min(region.max[d], other.max[d]) > std::max(region.min[d], other.min[d]);
      if (overlap)
        throw CaseError(r.msg().where(&element) + ": " + prefix + " (" + quote(region.name) + ", min = " +
                        show_vector(region.min, dim) + ", max = " + show_vector(region.max, dim) +
                        "): overlaps regions." + std::to_string(j) + " (" + quote(other.name) +
                        ", min = " + show_vector(other.min, dim) + ", max = " + show_vector(other.max, dim) +
                        "); regions must not overlap (they may share faces)");
    }
    scene.regions.push_back(std::move(region));
  }
}

// [disk] instead of [[regions]]: false if the case has no [disk].
bool read_disk(const Reader& r, const Scope& root, Scene& scene) {
  const toml::node* n = root.get("disk");
  if (!n) return false;
  const Scope s = r.table(root, "disk");
  if (const toml::node* regions = root.get("regions"))
    r.msg().fail(regions, "regions", "give either [[regions]] or [disk], not both (the case also has a [disk] table)");
  if (scene.dimension != 2)
    r.msg().fail(n, "disk", "a [disk] needs dimension = 2 (the case has dimension = " +
                                std::to_string(scene.dimension) + ")");
  for (int axis = 0; axis < 2; ++axis)
    if (scene.periodic(axis))
      r.msg().fail(n, "disk",
                   "the disk's edge is a free (matter-vacuum) boundary, but boundary " +
                       std::string(axis_names[axis]) + " is periodic; use \"free\"");
  Disk d;
  r.vector(s, "centre", 2, d.centre);
  r.number(s, "rho0", d.rho0);
  r.number(s, "scale", d.scale);
  r.number(s, "radius", d.radius);
  if (const toml::node* old = s.get("eos"))
    r.msg().fail(old, s.path("eos"),
                 "renamed disk.initial_pressure: it sets the initial pressure profile only (\"isothermal\" "
                 "p = c_s^2 rho or \"polytropic\" p = K rho^gamma); the equation of state of the run is [eos] kind");
  r.choice(s, "initial_pressure", disk_pressure_names, "initial pressure profile", d.initial_pressure);
  const bool iso = d.initial_pressure == DiskPressure::isothermal;
  const std::string_view needed = iso ? "sound_speed" : "K", other = iso ? "K" : "sound_speed";
  if (!r.number(s, needed, iso ? d.sound_speed : d.K))
    r.msg().fail(s.get("initial_pressure"), s.path("initial_pressure"),
                 "needs " + s.path(needed) + (iso ? " (p = c_s^2 rho)" : " (p = K rho^gamma)"));
  if (const toml::node* o = s.get(other))
    r.msg().fail(o, s.path(other),
                 "only for initial_pressure = " + quote(iso ? "polytropic" : "isothermal") +
                     "; the case has initial_pressure = " + quote(iso ? "isothermal" : "polytropic") + ", which takes " +
                     s.path(needed));
  scene.disk = d;
  return true;
}

// [initial] file instead of [[regions]] / [disk] (user_initial.hpp): false if the case has none.
// What the file provides (the particles and their state) may not also be given by the case.
bool read_initial(const Reader& r, const Scope& root, Scene& scene) {
  const toml::node* n = root.get("initial");
  if (!n) return false;
  const Scope s = r.table(root, "initial");
  InitialFile f;
  r.string(s, "file", f.path);
  if (trim(f.path).empty()) r.msg().fail(s.get("file"), s.path("file"), "must name an HDF5 file");
  std::int64_t k = 0;
  r.integer(s, "snapshot", k);
  f.snapshot = static_cast<long>(k);
  f.where = r.msg().where(s.get("file")) + ": initial.file = " + quote(f.path);
  for (const char* key : {"regions", "disk", "blast", "perturbation"})
    if (const toml::node* other = root.get(key))
      r.msg().fail(other, key, "not with initial.file: the particles and their state come from " + quote(f.path));
  for (int axis = 0; axis < scene.dimension; ++axis)
    for (int side = 0; side < 2; ++side)
      if (const BoundaryKindInfo& b = boundary_info(scene.boundary[axis][side]); b.needs_object)
        r.msg().fail(s.get("file"), s.path("file"),
                     "not supported with " + quote(b.name) + " boundaries yet (boundary." +
                         std::string(axis_names[axis]) + (side == 0 ? "_min" : "_max") +
                         "; walls, inflow, outflow and re-entry set up their particles from [[regions]]); "
                         "use \"free\" or \"periodic\"");
  scene.initial = std::move(f);
  return true;
}

void read_external(const Reader& r, const Scope& root, Scene& scene) {
  const Scope s = r.table(root, "external");
  ExternalForce& f = scene.external;
  f.uniform_enabled = r.vector(s, "uniform", scene.dimension, f.uniform);
  const Scope h = r.table(s, "halo");
  if (!h.table) return;
  f.halo_enabled = true;
  r.number(h, "rho0", f.halo.rho0);
  r.number(h, "a", f.halo.a);
  r.number(h, "G", f.halo.G);
  r.vector(h, "centre", scene.dimension, f.halo.centre);
}

// [eos]: the ideal gas (10) unless kind = "isothermal", which needs sound_speed.
void read_eos(const Reader& r, const Scope& root, Scene& scene) {
  const Scope s = r.table(root, "eos");
  r.choice(s, "kind", eos_kinds, "equation of state", scene.eos_kind);
  const bool iso = scene.eos_kind == EquationOfState::Kind::isothermal;
  if (iso && !r.number(s, "sound_speed", scene.eos_sound_speed))
    r.msg().fail(s.get("kind"), s.path("kind"), "\"isothermal\" needs eos.sound_speed (p = c_s^2 rho)");
  if (!iso && s.get("sound_speed"))
    r.msg().fail(s.get("sound_speed"), s.path("sound_speed"),
                 "only for eos.kind = \"isothermal\" (the ideal gas has c = sqrt(gamma p / rho))");
}

constexpr std::array scheme_names{Named<int>{"paper", 0}, Named<int>{"modern", 1}};
constexpr std::array smoothing_names{Named<bool>{"constant", false}, Named<bool>{"adaptive", true}};
constexpr std::array conductivity_signal_names{
    Named<SchemeOptions::ConductivitySignal>{"price", SchemeOptions::ConductivitySignal::price},
    Named<SchemeOptions::ConductivitySignal>{"gated", SchemeOptions::ConductivitySignal::gated}};
constexpr std::array switch_names{Named<bool>{"none", false}, Named<bool>{"morris_monaghan", true}};

// sph.scheme = "modern" sets every part (adaptive h, conductivity 1 with the gated signal speed
// and the threshold 1e-3, the Morris–Monaghan switch, Balsara) and the quintic spline; each
// part's own key (and sph.kernel), given beside it or alone, wins.
void read_sph(const Reader& r, const Scope& root, Scene& scene) {
  const Scope s = r.table(root, "sph");
  int scheme = 0;
  r.choice(s, "scheme", scheme_names, "scheme", scheme);
  // The modern scheme's kernel: the quintic spline, whose error keeps falling with N where the
  // cubic spline's stalls (docs/validation.md "Kernels"; Toro 1 and Gresho in "Toro's tests").
  if (scheme == 1) scene.kernel = KernelKind::quintic_spline;
  r.choice(s, "kernel", kernel_names(), "kernel", scene.kernel);
  SchemeOptions& o = scene.scheme;
  if (scheme == 1) {
    o.adaptive_h = true;
    o.conductivity = 1.0;
    o.conductivity_signal = SchemeOptions::ConductivitySignal::gated;
    o.conductivity_threshold = 1e-3;
    o.viscosity_switch = true;
    o.balsara = true;
  }
  r.choice(s, "smoothing_length", smoothing_names, "smoothing length", o.adaptive_h);
  r.number(s, "conductivity", o.conductivity);
  r.choice(s, "conductivity_signal", conductivity_signal_names, "conductivity signal speed", o.conductivity_signal);
  r.number(s, "conductivity_threshold", o.conductivity_threshold);
  r.choice(s, "viscosity_switch", switch_names, "viscosity switch", o.viscosity_switch);
  r.number(s, "alpha_min", o.alpha_min);
  r.boolean(s, "balsara", o.balsara);
}

// What the modern scheme does not take yet (its pair loop has no boundary particles; the disk's
// set-up and the switch's state block are the paper scheme's), and what its parts need.
void check_scheme(const Reader& r, const Scope& root, const Scene& scene) {
  const SchemeOptions& o = scene.scheme;
  const Scope s = r.table(root, "sph");
  for (const char* k : {"conductivity_signal", "conductivity_threshold"})
    if (s.get(k) && !(o.conductivity > 0.0))
      r.msg().fail(s.get(k), s.path(k),
                   "sph." + std::string(k) + " has no effect without the conductivity (sph.conductivity = 0); set "
                   "sph.conductivity > 0 or remove the key");
  if (!o.modern()) return;
  const char* key = s.get("scheme") ? "scheme" : s.get("smoothing_length") ? "smoothing_length"
                    : s.get("conductivity")  ? "conductivity"
                    : s.get("viscosity_switch") ? "viscosity_switch"
                                                : "balsara";
  const std::string what = "the modern scheme's parts (adaptive h, conductivity, viscosity switch, Balsara)";
  for (int axis = 0; axis < scene.dimension; ++axis)
    for (int side = 0; side < 2; ++side)
      if (const BoundaryKindInfo& b = boundary_info(scene.boundary[axis][side]); b.needs_object)
        r.msg().fail(s.get(key), s.path(key),
                     what + " do not take " + quote(b.name) + " boundaries yet (boundary." +
                         std::string(axis_names[axis]) + (side == 0 ? "_min" : "_max") +
                         "); use \"free\" or \"periodic\", or the paper scheme");
  if (scene.disk) r.msg().fail(s.get(key), s.path(key), what + " do not take a [disk] yet; use the paper scheme");
  if (o.viscosity_switch && !scene.viscosity.enabled)
    r.msg().fail(s.get(key), s.path(key), "the viscosity switch needs the viscosity (viscosity.enabled = false); set "
                 "sph.viscosity_switch = \"none\" or enable the viscosity");
  if (o.viscosity_switch && !(o.alpha_min < scene.viscosity.alpha))
    r.msg().fail(s.get("alpha_min") ? s.get("alpha_min") : s.get(key), s.path("alpha_min"),
                 "sph.alpha_min = " + shortest(o.alpha_min) + " must be below viscosity.alpha = " +
                     shortest(scene.viscosity.alpha) + " (the switch's alpha_max)");
}

void read_particles(const Reader& r, const Scope& root, Scene& scene) {
  const Scope s = r.table(root, "particles");
  r.number(s, "h_factor", scene.h_factor);
  if (scene.initial) {  // the particles are the file's (read_initial)
    for (const char* key : {"count", "smooth_interfaces"})
      if (const toml::node* n = s.get(key))
        r.msg().fail(n, s.path(key), "not with initial.file: the particles come from " + quote(scene.initial->path));
    r.number(s, "h", scene.initial->h);
    return;
  }
  if (const toml::node* n = s.get("h"))
    r.msg().fail(n, s.path("h"), "only with initial.file (a lattice's h is particles.h_factor times its spacing)");
  std::int64_t count = 0;
  r.integer(s, "count", count);
  scene.particle_count = static_cast<std::size_t>(count);
  r.boolean(s, "smooth_interfaces", scene.smooth_interfaces);
  scene.smooth_interfaces_given = s.get("smooth_interfaces") != nullptr;
}

// [blast] (scene.hpp Blast): only with a table present; the centre must lie in the domain.
void read_blast(const Reader& r, const Scope& root, Scene& scene) {
  const Scope s = r.table(root, "blast");
  if (!s.table) return;
  Blast b;
  for (int d = 0; d < scene.dimension; ++d) b.centre[d] = 0.5 * (scene.domain_min[d] + scene.domain_max[d]);
  r.number(s, "energy", b.energy);
  r.number(s, "radius", b.radius);
  if (r.vector(s, "centre", scene.dimension, b.centre))
    for (int d = 0; d < scene.dimension; ++d)
      if (b.centre[d] < scene.domain_min[d] || b.centre[d] > scene.domain_max[d])
        r.msg().fail(s.get("centre"), s.path("centre"),
                     "must lie inside the domain (axis " + std::string(axis_names[d]) + ")");
  scene.blast = b;
}

void read_perturbation(const Reader& r, const Scope& root, Scene& scene) {
  const Scope s = r.table(root, "perturbation");
  if (!s.table) return;
  r.number(s, "velocity", scene.perturbation.velocity);
  std::int64_t k = 1;
  r.integer(s, "wavelengths", k);
  scene.perturbation.wavelengths = static_cast<long>(k);
}

void read_viscosity(const Reader& r, const Scope& root, Scene& scene) {
  const Scope s = r.table(root, "viscosity");
  r.boolean(s, "enabled", scene.viscosity.enabled);
  r.number(s, "alpha", scene.viscosity.alpha);
  r.number(s, "beta", scene.viscosity.beta);
  r.number(s, "epsilon", scene.viscosity.epsilon);
}

// A Butcher table name without the ARKODE_ prefix ("HEUN_EULER_2_1_2"; "midpoint" as it is).
std::string_view short_name(std::string_view name) {
  return iequal(name.substr(0, arkode_prefix.size()), arkode_prefix) ? name.substr(arkode_prefix.size())
                                                                     : name;
}

// The canonical name of a Butcher table given in any accepted spelling, or null.
const ButcherName* find_butcher_table(std::string_view given) {
  for (const ButcherName& t : butcher_tables) {
    if (iequal(t.name, given) || iequal(short_name(t.name), given)) return &t;
  }
  return nullptr;
}

void read_integrator(const Reader& r, const Scope& root, Scene& scene) {
  const Scope s = r.table(root, "integrator");
  IntegratorSettings& in = scene.integrator;
  r.choice(s, "method", integrator_methods, "integrator method", in.method);
  r.number(s, "courant", in.courant_number);
  r.choice(s, "mode", step_modes, "step mode", in.mode);
  r.number(s, "rtol", in.rtol);
  r.number(s, "atol", in.atol);
  std::int64_t max_steps = in.max_steps;
  r.integer(s, "max_steps", max_steps);
  if (max_steps > std::numeric_limits<long>::max())
    r.msg().fail(s.get("max_steps"), s.path("max_steps"), "too large");
  in.max_steps = static_cast<long>(max_steps);

  std::string table;
  r.string(s, "table", table);
  const bool adaptive = in.mode == StepMode::adaptive;
  if (trim(table).empty()) {
    in.table = std::string(adaptive ? adaptive_default_table : fixed_default_table);
    return;
  }
  const ButcherName* found = find_butcher_table(trim(table));
  if (!found) {
    std::string valid;
    for (const ButcherName& t : butcher_tables) valid += (valid.empty() ? "" : ", ") + std::string(t.name);
    const std::string given = trim(table);
    const std::string_view best_short =
        nearest(short_name(given), butcher_tables, [](const ButcherName& t) { return short_name(t.name); });
    r.msg().fail(s.get("table"), s.path("table"),
                 "unknown Butcher table; did you mean '" + std::string(find_butcher_table(best_short)->name) +
                     "'? valid: " + valid + " (the ARKODE_ prefix may be left out; case does not matter)");
  }
  if (adaptive && !found->embedded)
    r.msg().fail(s.get("table"), s.path("table"),
                 std::string(found->name) +
                     " has no embedded error estimate, so it needs integrator.mode = "
                     "\"fixed\" (the case has mode = \"adaptive\")");
  in.table = std::string(found->name);
}

void read_output(const Reader& r, const Scope& root, Scene& scene) {
  const Scope s = r.table(root, "output");
  const toml::node* n = r.fetch(s, "times");
  std::vector<double> times = r.numbers(s, "times", *n);
  if (times.empty())
    r.msg().fail(n, s.path("times"), "at least one snapshot time is required (the last is the end time)");
  for (std::size_t i = 0; i < times.size(); ++i) {
    if (!(times[i] > 0.0))
      r.msg().fail(
          n, s.path("times"),
          "times must be > 0 (element " + std::to_string(i) + " is " + format_double(times[i]) + ")");
    if (i > 0 && !(times[i] > times[i - 1]))
      r.msg().fail(n, s.path("times"),
                   "times must be strictly increasing (element " + std::to_string(i) + " = " +
                       format_double(times[i]) + " follows " + format_double(times[i - 1]) + ")");
  }
  scene.output.times = std::move(times);
  scene.output.file = scene.name + ".h5";
  if (r.string(s, "file", scene.output.file) && trim(scene.output.file).empty())
    r.msg().fail(s.get("file"), s.path("file"), "must not be empty (leave it out for " + scene.name + ".h5)");
  r.boolean(s, "initial_snapshot", scene.output.initial_snapshot);
}

Scene read_scene(const toml::table& doc, const Messages& msg, std::string name) {
  const Reader r(msg);
  const Scope root{&doc, "", &root_schema, true};
  Scene scene;
  scene.name = std::move(name);
  std::int64_t dimension = 0;
  r.integer(root, "dimension", dimension);
  scene.dimension = static_cast<int>(dimension);
  r.number(root, "gamma", scene.gamma);
  read_eos(r, root, scene);
  read_sph(r, root, scene);
  read_domain(r, root, scene);
  read_boundary(r, root, scene);
  if (!read_initial(r, root, scene) && !read_disk(r, root, scene)) read_regions(r, root, scene);
  read_external(r, root, scene);
  read_particles(r, root, scene);
  read_viscosity(r, root, scene);
  read_blast(r, root, scene);
  read_perturbation(r, root, scene);
  read_integrator(r, root, scene);
  read_output(r, root, scene);
  check_scheme(r, root, scene);
  return scene;
}

}  // namespace

Scene parse_scene(std::string_view toml_text, std::string_view source_name,
                  const std::vector<std::string>& overrides) {
  const Messages msg{std::string(source_name)};
  toml::table doc;
  try {
    doc = toml::parse(toml_text, source_name);
  } catch (const toml::parse_error& e) {
    throw CaseError(msg.file() + ":" + std::to_string(e.source().begin.line) + ":" +
                    std::to_string(e.source().begin.column) +
                    ": TOML syntax error: " + std::string(e.description()));
  }
  for (const std::string& spec : overrides) apply_override(doc, spec, msg);
  check_unknown_keys(doc, root_schema, "", msg);

  Scene scene = read_scene(doc, msg, std::filesystem::path(source_name).stem().string());
  std::ostringstream text;
  text << toml::toml_formatter{doc};
  scene.case_text = text.str() + "\n";
  return scene;
}

Scene load_scene(const std::string& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CaseError(path + ": cannot read the case file: " + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw CaseError(path + ": cannot read the case file: " + std::strerror(errno));
  return parse_scene(text.str(), path, overrides);
}

}  // namespace sphark
