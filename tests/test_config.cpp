// Case files: parsing, defaults, overrides, re-serialisation and error messages (config.hpp).
#include <boost/test/unit_test.hpp>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "sphark/config.hpp"

namespace {

using sphark::BoundaryKind;
using sphark::CaseError;
using sphark::IntegratorMethod;
using sphark::Scene;
using sphark::StepMode;

// The 2D Riemann problem of SPEC §3 with only the required keys (and one boundary shorthand).
const std::string base_case = R"(dimension = 2

[domain]
min = [-1.0, 0.0]
max = [1.0, 0.1]

[boundary]
y = "periodic"

[[regions]]
name = "left"
min = [-1.0, 0.0]
max = [0.0, 0.1]
density = 1.0
pressure = 1.0

[[regions]]
name = "right"
min = [0.0, 0.0]
max = [1.0, 0.1]
density = 1.0
pressure = 0.1

[particles]
count = 1000

[output]
times = [0.3]
)";

// Every key given, none at its default.
const std::string full_case = R"(# a full case
dimension = 3
gamma = 1.4

[domain]
min = [0.0, -1.0, -2.0]
max = [4, 1.0, 2.0]

[boundary]
x_min = "free"
x_max = "free"
y = "periodic"
z_min = "periodic"
z_max = "periodic"

[[regions]]
name = "hot"
min = [0.0, -1.0, -2.0]
max = [1.0, 1.0, 2.0]
density = 2.5
pressure = 3
velocity = [0.5, -0.25, 0.125]

[[regions]]
min = [1.0, -1.0, -2.0]
max = [4.0, 1.0, 2.0]
density = 0.125
pressure = 0.0

[particles]
count = 30000
h_factor = 1.5

[viscosity]
enabled = false
alpha = 0.5
beta = 1.0
epsilon = 0.1

[integrator]
method = "arkode"
courant = 1.75
mode = "adaptive"
table = "ARKODE_DORMAND_PRINCE_7_4_5"
rtol = 1e-6
atol = 1e-10
max_steps = 5000

[output]
times = [0.5, 1.0, 1.6, 2.2]
file = "free.h5"
initial_snapshot = false
)";

// Exact equality of every field (reparsing must reproduce the values bit for bit).
void check_same(const Scene& a, const Scene& b) {
  BOOST_TEST(a.name == b.name);
  BOOST_TEST(a.dimension == b.dimension);
  BOOST_TEST(a.gamma == b.gamma);
  BOOST_TEST(a.domain_min == b.domain_min);
  BOOST_TEST(a.domain_max == b.domain_max);
  BOOST_TEST((a.boundary == b.boundary));
  BOOST_TEST_REQUIRE(a.regions.size() == b.regions.size());
  for (std::size_t i = 0; i < a.regions.size(); ++i) {
    BOOST_TEST(a.regions[i].name == b.regions[i].name);
    BOOST_TEST(a.regions[i].min == b.regions[i].min);
    BOOST_TEST(a.regions[i].max == b.regions[i].max);
    BOOST_TEST(a.regions[i].state.density == b.regions[i].state.density);
    BOOST_TEST(a.regions[i].state.pressure == b.regions[i].state.pressure);
    BOOST_TEST(a.regions[i].state.velocity == b.regions[i].state.velocity);
  }
  BOOST_TEST(a.particle_count == b.particle_count);
  BOOST_TEST(a.h_factor == b.h_factor);
  BOOST_TEST(a.viscosity.enabled == b.viscosity.enabled);
  BOOST_TEST(a.viscosity.alpha == b.viscosity.alpha);
  BOOST_TEST(a.viscosity.beta == b.viscosity.beta);
  BOOST_TEST(a.viscosity.epsilon == b.viscosity.epsilon);
  BOOST_TEST((a.integrator.method == b.integrator.method));
  BOOST_TEST((a.integrator.mode == b.integrator.mode));
  BOOST_TEST(a.integrator.table == b.integrator.table);
  BOOST_TEST(a.integrator.rtol == b.integrator.rtol);
  BOOST_TEST(a.integrator.atol == b.integrator.atol);
  BOOST_TEST(a.integrator.courant_number == b.integrator.courant_number);
  BOOST_TEST(a.integrator.max_steps == b.integrator.max_steps);
  BOOST_TEST(a.output.times == b.output.times, boost::test_tools::per_element());
  BOOST_TEST(a.output.file == b.output.file);
  BOOST_TEST(a.output.initial_snapshot == b.output.initial_snapshot);
}

void check_reparses(const Scene& s, const std::string& source) {
  const Scene again = sphark::parse_scene(s.case_text, source);
  check_same(s, again);
  BOOST_TEST(again.case_text == s.case_text);
}

// The message of the CaseError thrown by parsing `text` with `overrides` ("" if none is thrown).
std::string error_of(const std::string& text, const std::vector<std::string>& overrides = {}) {
  try {
    sphark::parse_scene(text, "case.toml", overrides);
  } catch (const CaseError& e) {
    return e.what();
  }
  return "";
}

// `text` with the first occurrence of `from` replaced by `to`.
std::string edit(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  if (at == std::string::npos) throw std::logic_error("test_config: '" + from + "' not in the case");
  return text.replace(at, from.size(), to);
}

// `text` without the first line that contains `what`.
std::string drop_line(const std::string& text, const std::string& what) {
  const auto at = text.find(what);
  if (at == std::string::npos) throw std::logic_error("test_config: '" + what + "' not in the case");
  const auto begin = text.rfind('\n', at) + 1;  // npos + 1 == 0
  const auto end = text.find('\n', at);
  return text.substr(0, begin) + text.substr(end + 1);
}

// `text` without the part from `from` up to (not including) `to`.
std::string cut(const std::string& text, const std::string& from, const std::string& to) {
  const auto begin = text.find(from);
  const auto end = text.find(to, begin);
  if (begin == std::string::npos || end == std::string::npos)
    throw std::logic_error("test_config: '" + from + "' ... '" + to + "' not in the case");
  return text.substr(0, begin) + text.substr(end);
}

struct BadCase {
  std::string label;
  std::string text;
  std::vector<std::string> overrides;
  std::vector<std::string> needles;  // all must appear in the message
};

std::vector<BadCase> bad_cases() {
  const std::string& b = base_case;
  std::vector<BadCase> cases = {
      // TOML syntax: file, line, column, description.
      {"syntax error", edit(b, "count = 1000", "count = = 1000"), {}, {"case.toml:25:", "TOML syntax error"}},
      {"syntax error via unterminated array",
       edit(b, "times = [0.3]", "times = [0.3"),
       {},
       {"case.toml:", "TOML syntax error"}},
      // Unknown keys: key path, line, suggestion.
      {"unknown key in table",
       edit(b, "count = 1000", "cuont = 1000"),
       {},
       {"case.toml:25:", "particles.cuont = 1000", "unknown key", "did you mean 'particles.count'",
        "valid keys in [particles]: count, h_factor"}},
      {"unknown top-level key",
       edit(b, "dimension = 2", "dimension = 2\ngama = 1.4"),
       {},
       {"case.toml:2:", "gama = 1.4", "did you mean 'gamma'"}},
      {"unknown table",
       edit(b, "[particles]", "[partciles]"),
       {},
       {"case.toml:24:", "partciles", "did you mean 'particles'"}},
      {"unknown key in a region",
       edit(b, "pressure = 0.1", "presure = 0.1"),
       {},
       {"case.toml:22:", "regions.1.presure = 0.1", "did you mean 'regions.1.pressure'"}},
      {"unknown boundary key",
       edit(b, "y = \"periodic\"", "y_mn = \"periodic\""),
       {},
       {"case.toml:8:", "boundary.y_mn", "did you mean 'boundary.y_min'"}},
      {"unknown key by override",
       b,
       {"integrator.metod=arkode"},
       {"override 'integrator.metod=arkode'", "integrator.metod", "did you mean 'integrator.method'"}},
      {"unknown table by override", b, {"viscosty.alpha=1"}, {"viscosty", "did you mean 'viscosity'"}},
      {"unknown region key by override",
       b,
       {"regions.0.densty=2"},
       {"regions.0.densty", "did you mean 'regions.0.density'"}},
      {"path below a value by override", b, {"gamma.x=1"}, {"gamma", "single value"}},
      {"region index out of range", b, {"regions.5.density=2"}, {"regions.5", "out of range", "2 elements"}},
      {"malformed override", b, {"particles.count"}, {"override 'particles.count'", "KEY=VALUE"}},
      // Wrong types.
      {"string for a number", b, {"gamma=fast"}, {"gamma = \"fast\"", "expected a number", "got a string"}},
      {"float for an integer",
       edit(b, "count = 1000", "count = 1000.5"),
       {},
       {"case.toml:25:", "particles.count = 1000.5", "expected an integer", "got a float"}},
      {"string for a boolean",
       b,
       {"viscosity.enabled=yes"},
       {"viscosity.enabled = \"yes\"", "expected a boolean"}},
      {"number for an array",
       edit(b, "max = [1.0, 0.1]", "max = 1.0"),
       {},
       {"case.toml:5:", "domain.max = 1.0", "expected an array of numbers"}},
      {"string element in an array",
       b,
       {"output.times=[0.1, \"end\"]"},
       {"output.times = [0.1, \"end\"]", "element 1 is a string"}},
      {"number for a table", b, {"particles=5"}, {"particles = 5", "expected a table [particles]"}},
      {"regions as a plain table",
       edit(cut(b, "[[regions]]\nname = \"right\"", "[particles]"), "[[regions]]", "[regions]"),
       {},
       {"case.toml:10: regions: expected an array of tables [[regions]], got a table"}},
      {"number for a string", b, {"integrator.method=2"}, {"integrator.method = 2", "expected a string"}},
      {"override value that is not TOML", b, {"particles.count=99999999999999999999"},
       {"particles.count = \"99999999999999999999\"", "expected an integer", "not valid TOML"}},
      {"not finite", b, {"gamma=inf"}, {"gamma = inf", "finite"}},
      // Out of range.
      {"gamma = 1", b, {"gamma=1.0"}, {"gamma = 1.0", "must be > 1"}},
      {"gamma < 1",
       edit(b, "dimension = 2", "dimension = 2\ngamma = 0.5"),
       {},
       {"case.toml:2: gamma = 0.5: must be > 1"}},
      {"h_factor = 0", b, {"particles.h_factor=0"}, {"particles.h_factor = 0", "must be > 0"}},
      {"courant = 0", b, {"integrator.courant=0"}, {"integrator.courant = 0", "(0, 2)"}},
      {"courant = 2", b, {"integrator.courant=2.0"}, {"integrator.courant = 2.0", "(0, 2)"}},
      {"density = 0",
       edit(b, "density = 1.0", "density = 0"),
       {},
       {"case.toml:14:", "regions.0.density = 0", "must be > 0"}},
      {"pressure < 0", b, {"regions.1.pressure=-0.1"}, {"regions.1.pressure = -0.1", "must be >= 0"}},
      {"dimension 4", b, {"dimension=4"}, {"dimension = 4", "must be 1, 2 or 3"}},
      {"dimension 0",
       edit(b, "dimension = 2", "dimension = 0"),
       {},
       {"case.toml:1: dimension = 0: must be 1, 2 or 3"}},
      {"count 0", b, {"particles.count=0"}, {"particles.count = 0", "must be >= 1"}},
      {"max_steps 0", b, {"integrator.max_steps=0"}, {"integrator.max_steps = 0", "must be >= 1"}},
      {"alpha < 0", b, {"viscosity.alpha=-1"}, {"viscosity.alpha = -1", "must be >= 0"}},
      {"beta < 0", b, {"viscosity.beta=-0.5"}, {"viscosity.beta = -0.5", "must be >= 0"}},
      {"epsilon < 0", b, {"viscosity.epsilon=-0.01"}, {"viscosity.epsilon = -0.01", "must be >= 0"}},
      {"rtol = 0", b, {"integrator.rtol=0"}, {"integrator.rtol = 0", "must be > 0"}},
      {"atol < 0", b, {"integrator.atol=-1e-8"}, {"integrator.atol = -1e-08", "must be > 0"}},
      // Geometry.
      {"region outside the domain (max)",
       edit(b, "max = [1.0, 0.1]\ndensity", "max = [2.0, 0.1]\ndensity"),
       {},
       {"case.toml:20:", "regions.1.max = [2.0, 0.1]", "inside the domain", "axis x",
        "domain.max = [1.0, 0.1]"}},
      {"region outside the domain (min)",
       b,
       {"regions.0.min=[-1.0, -0.1]"},
       {"regions.0.min = [-1.0, -0.1]", "inside the domain", "axis y"}},
      {"region with max <= min",
       b,
       {"regions.0.max=[-1.0, 0.1]"},
       {"regions.0.max = [-1.0, 0.1]", "greater than regions.0.min"}},
      {"overlapping regions",
       b,
       {"regions.1.min=[-0.5, 0.0]"},
       {"regions.1", "\"right\"", "overlaps regions.0", "\"left\"", "[-0.5, 0.0]"}},
      {"no region (missing)",
       cut(b, "[[regions]]", "[particles]"),
       {},
       {"case.toml: regions: missing required key", "at least one [[regions]] table is required"}},
      {"no region (empty)", b, {"regions=[]"}, {"regions = []", "at least one region"}},
      {"vector length (domain)",
       b,
       {"domain.min=[-1.0]"},
       {"domain.min = [-1.0]", "must have 2 components", "dimension = 2"}},
      {"vector length (velocity)",
       b,
       {"regions.0.velocity=[0, 0, 0]"},
       {"regions.0.velocity = [0, 0, 0]", "must have 2 components"}},
      {"domain max <= min",
       edit(b, "max = [1.0, 0.1]", "max = [1.0, 0.0]"),
       {},
       {"case.toml:5:", "domain.max = [1.0, 0.0]", "greater than domain.min", "axis y"}},
      // Output times.
      {"times empty", b, {"output.times=[]"}, {"output.times = []", "at least one"}},
      {"times not increasing",
       b,
       {"output.times=[0.3, 0.1]"},
       {"output.times = [0.3, 0.1]", "strictly increasing"}},
      {"times repeated",
       b,
       {"output.times=[0.3, 0.3]"},
       {"output.times = [0.3, 0.3]", "strictly increasing"}},
      {"times negative",
       edit(b, "times = [0.3]", "times = [-0.1, 0.3]"),
       {},
       {"case.toml:28:", "output.times = [-0.1, 0.3]", "must be > 0"}},
      {"empty output file", b, {"output.file=\"\""}, {"output.file = \"\"", "must not be empty"}},
      // Names.
      {"unknown method",
       b,
       {"integrator.method=rk4"},
       {"integrator.method = \"rk4\"", "unknown integrator method", "\"rk2\", \"arkode\""}},
      {"unknown mode",
       b,
       {"integrator.mode=implicit"},
       {"integrator.mode = \"implicit\"", "\"fixed\", \"adaptive\""}},
      {"unknown table",
       b,
       {"integrator.table=dormand_prince"},
       {"integrator.table = \"dormand_prince\"", "unknown Butcher table", "ARKODE_HEUN_EULER_2_1_2",
        "did you mean 'ARKODE_DORMAND_PRINCE_7_4_5'"}},
      {"midpoint with adaptive",
       b,
       {"integrator.mode=adaptive", "integrator.table=midpoint"},
       {"integrator.table = \"midpoint\"", "no embedded error estimate", "mode = \"fixed\""}},
      {"table without embedding with adaptive",
       b,
       {"integrator.mode=adaptive", "integrator.table=knoth_wolke_3_3"},
       {"integrator.table = \"knoth_wolke_3_3\"", "ARKODE_KNOTH_WOLKE_3_3 has no embedded"}},
      {"unknown boundary kind",
       edit(b, "y = \"periodic\"", "y = \"wall\""),
       {},
       {"case.toml:8:", "boundary.y = \"wall\"", "unknown boundary kind", "\"free\", \"periodic\""}},
      {"periodic on one side",
       b,
       {"boundary.x_min=periodic"},
       {"boundary.x_min = \"periodic\"", "both sides of axis x", "boundary.x_max"}},
      {"shorthand and per side",
       edit(b, "y = \"periodic\"", "y = \"periodic\"\ny_min = \"periodic\""),
       {},
       {"case.toml:8:", "boundary.y = \"periodic\"", "not both", "boundary.y_min"}},
      {"axis beyond the dimension",
       b,
       {"boundary.z=periodic"},
       {"boundary.z = \"periodic\"", "axis z does not exist"}},
      // Missing required keys.
      {"missing dimension",
       drop_line(b, "dimension = 2"),
       {},
       {"case.toml: dimension: missing required key (an integer: 1, 2 or 3)"}},
      {"missing count",
       drop_line(b, "count = 1000"),
       {},
       {"particles.count: missing required key", "(an integer >= 1)"}},
      {"missing particles table",
       drop_line(drop_line(b, "count = 1000"), "[particles]"),
       {},
       {"case.toml: particles.count: missing required key"}},
      {"missing density",
       drop_line(b, "density = 1.0"),
       {},
       {"case.toml:10: regions.0.density: missing required key (a number > 0)"}},
      {"missing domain.max", drop_line(b, "max = [1.0, 0.1]"), {}, {"domain.max: missing required key"}},
      {"missing output.times", drop_line(b, "times = [0.3]"), {}, {"output.times: missing required key"}},
  };
  return cases;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(config)

BOOST_AUTO_TEST_CASE(full_case_values) {
  const Scene s = sphark::parse_scene(full_case, "cases/sod3d.toml");
  BOOST_TEST(s.name == "sod3d");
  BOOST_TEST(s.dimension == 3);
  BOOST_TEST(s.gamma == 1.4);
  BOOST_TEST((s.domain_min == std::array<double, 3>{0.0, -1.0, -2.0}));
  BOOST_TEST((s.domain_max == std::array<double, 3>{4.0, 1.0, 2.0}));
  BOOST_TEST((s.boundary[0] == std::array{BoundaryKind::free, BoundaryKind::free}));
  BOOST_TEST((s.boundary[1] == std::array{BoundaryKind::periodic, BoundaryKind::periodic}));
  BOOST_TEST((s.boundary[2] == std::array{BoundaryKind::periodic, BoundaryKind::periodic}));
  BOOST_TEST(!s.periodic(0));
  BOOST_TEST(s.periodic(1));
  BOOST_TEST_REQUIRE(s.regions.size() == 2u);
  BOOST_TEST(s.regions[0].name == "hot");
  BOOST_TEST((s.regions[0].min == std::array<double, 3>{0.0, -1.0, -2.0}));
  BOOST_TEST((s.regions[0].max == std::array<double, 3>{1.0, 1.0, 2.0}));
  BOOST_TEST(s.regions[0].state.density == 2.5);
  BOOST_TEST(s.regions[0].state.pressure == 3.0);
  BOOST_TEST((s.regions[0].state.velocity == std::array<double, 3>{0.5, -0.25, 0.125}));
  BOOST_TEST(s.regions[1].name == "1");  // default: the index
  BOOST_TEST(s.regions[1].state.density == 0.125);
  BOOST_TEST(s.regions[1].state.pressure == 0.0);
  BOOST_TEST((s.regions[1].state.velocity == std::array<double, 3>{0.0, 0.0, 0.0}));
  BOOST_TEST(s.particle_count == 30000u);
  BOOST_TEST(s.h_factor == 1.5);
  BOOST_TEST(!s.viscosity.enabled);
  BOOST_TEST(s.viscosity.alpha == 0.5);
  BOOST_TEST(s.viscosity.beta == 1.0);
  BOOST_TEST(s.viscosity.epsilon == 0.1);
  BOOST_TEST((s.integrator.method == IntegratorMethod::arkode));
  BOOST_TEST((s.integrator.mode == StepMode::adaptive));
  BOOST_TEST(s.integrator.table == "ARKODE_DORMAND_PRINCE_7_4_5");
  BOOST_TEST(s.integrator.courant_number == 1.75);
  BOOST_TEST(s.integrator.rtol == 1e-6);
  BOOST_TEST(s.integrator.atol == 1e-10);
  BOOST_TEST(s.integrator.max_steps == 5000);
  BOOST_TEST(s.output.times == (std::vector<double>{0.5, 1.0, 1.6, 2.2}), boost::test_tools::per_element());
  BOOST_TEST(s.end_time() == 2.2);
  BOOST_TEST(s.output.file == "free.h5");
  BOOST_TEST(!s.output.initial_snapshot);
  check_reparses(s, "cases/sod3d.toml");
}

BOOST_AUTO_TEST_CASE(defaults_and_shorthand) {
  const Scene s = sphark::parse_scene(base_case, "riemann.toml");
  const Scene defaults;
  BOOST_TEST(s.name == "riemann");
  BOOST_TEST(s.dimension == 2);
  BOOST_TEST(s.gamma == 5.0 / 3.0);
  BOOST_TEST((s.domain_min == std::array<double, 3>{-1.0, 0.0, 0.0}));
  BOOST_TEST((s.domain_max == std::array<double, 3>{1.0, 0.1, 0.0}));
  BOOST_TEST((s.boundary[0] == std::array{BoundaryKind::free, BoundaryKind::free}));
  BOOST_TEST((s.boundary[1] == std::array{BoundaryKind::periodic, BoundaryKind::periodic}));
  BOOST_TEST((s.boundary[2] == std::array{BoundaryKind::free, BoundaryKind::free}));
  BOOST_TEST_REQUIRE(s.regions.size() == 2u);
  BOOST_TEST(s.regions[1].name == "right");
  BOOST_TEST((s.regions[1].max == std::array<double, 3>{1.0, 0.1, 0.0}));
  BOOST_TEST(s.regions[1].state.pressure == 0.1);
  BOOST_TEST((s.regions[0].state.velocity == std::array<double, 3>{0.0, 0.0, 0.0}));
  BOOST_TEST(s.particle_count == 1000u);
  BOOST_TEST(s.h_factor == 1.3);
  BOOST_TEST(s.viscosity.enabled);
  BOOST_TEST(s.viscosity.alpha == defaults.viscosity.alpha);
  BOOST_TEST(s.viscosity.beta == defaults.viscosity.beta);
  BOOST_TEST(s.viscosity.epsilon == defaults.viscosity.epsilon);
  BOOST_TEST((s.integrator.method == IntegratorMethod::rk2));
  BOOST_TEST((s.integrator.mode == StepMode::fixed));
  BOOST_TEST(s.integrator.table == "midpoint");  // the default for fixed steps
  BOOST_TEST(s.integrator.courant_number == 0.3);
  BOOST_TEST(s.integrator.rtol == 1e-4);
  BOOST_TEST(s.integrator.atol == 1e-8);
  BOOST_TEST(s.integrator.max_steps == 10'000'000);
  BOOST_TEST(s.output.times == std::vector<double>{0.3}, boost::test_tools::per_element());
  BOOST_TEST(s.output.file == "riemann.h5");
  BOOST_TEST(s.output.initial_snapshot);
  check_reparses(s, "riemann.toml");
}

BOOST_AUTO_TEST_CASE(one_dimensional_case) {
  const std::string text = R"(dimension = 1
gamma = 1.4
domain = { min = [-1], max = [1] }
boundary = { x = "periodic" }
regions = [ { min = [-1], max = [0], density = 1, pressure = 1 },
            { min = [0], max = [1], density = 0.125, pressure = 0.1, velocity = [0.75] } ]
particles.count = 200
output.times = [0.2]
)";
  const Scene s = sphark::parse_scene(text, "sod.toml");
  BOOST_TEST(s.dimension == 1);
  BOOST_TEST(s.periodic(0));
  BOOST_TEST((s.boundary[1] == std::array{BoundaryKind::free, BoundaryKind::free}));
  BOOST_TEST(s.regions[0].name == "0");
  BOOST_TEST((s.regions[1].state.velocity == std::array<double, 3>{0.75, 0.0, 0.0}));
  BOOST_TEST(s.particle_count == 200u);
  check_reparses(s, "sod.toml");
}

BOOST_AUTO_TEST_CASE(adaptive_default_table_and_aliases) {
  Scene s =
      sphark::parse_scene(base_case, "c.toml", {"integrator.method=arkode", "integrator.mode=adaptive"});
  BOOST_TEST(s.integrator.table == "ARKODE_HEUN_EULER_2_1_2");
  s = sphark::parse_scene(
      base_case, "c.toml",
      {"integrator.method=arkode", "integrator.mode=adaptive", "integrator.table=heun_euler_2_1_2"});
  BOOST_TEST(s.integrator.table == "ARKODE_HEUN_EULER_2_1_2");
  s = sphark::parse_scene(base_case, "c.toml", {"integrator.table=arkode_ark548l2sab_erk_8_4_5"});
  BOOST_TEST(s.integrator.table == "ARKODE_ARK548L2SAb_ERK_8_4_5");
  s = sphark::parse_scene(base_case, "c.toml", {"integrator.table=MidPoint", "integrator.method=ARKODE"});
  BOOST_TEST(s.integrator.table == "midpoint");
  BOOST_TEST((s.integrator.method == IntegratorMethod::arkode));
  // A table without an embedding is fine with fixed steps.
  s = sphark::parse_scene(base_case, "c.toml", {"integrator.table=KNOTH_WOLKE_3_3"});
  BOOST_TEST(s.integrator.table == "ARKODE_KNOTH_WOLKE_3_3");
}

BOOST_AUTO_TEST_CASE(overrides_applied) {
  const std::vector<std::string> overrides = {
      "particles.count=200",           // integer
      "gamma = 1.4",                   // float, spaces around '='
      "integrator.method=arkode",      // bare string
      "integrator.mode=\"adaptive\"",  // quoted string
      "integrator.table=dormand_prince_7_4_5",
      "output.times=[0.1,0.3]",       // array
      "output.file=run.h5",           // bare string with a dot
      "regions.0.density=2.5",        // region field
      "regions.1.velocity=[0.5, 0]",  // region array field
      "regions.1.name='hot'",         // literal string
      "domain.max.1=0.2",             // one component of an array
      "viscosity.alpha=0.5",          // a table the case does not have
      "boundary.y=free",              // replace the shorthand
      "boundary.x_min=periodic",
      "boundary.x_max=periodic",
      "output.initial_snapshot=false",  // boolean
      "particles.count=300",            // the last one wins
  };
  const Scene s = sphark::parse_scene(base_case, "riemann.toml", overrides);
  BOOST_TEST(s.particle_count == 300u);
  BOOST_TEST(s.gamma == 1.4);
  BOOST_TEST((s.integrator.method == IntegratorMethod::arkode));
  BOOST_TEST((s.integrator.mode == StepMode::adaptive));
  BOOST_TEST(s.integrator.table == "ARKODE_DORMAND_PRINCE_7_4_5");
  BOOST_TEST(s.output.times == (std::vector<double>{0.1, 0.3}), boost::test_tools::per_element());
  BOOST_TEST(s.output.file == "run.h5");
  BOOST_TEST(s.regions[0].state.density == 2.5);
  BOOST_TEST(s.regions[1].state.density == 1.0);
  BOOST_TEST((s.regions[1].state.velocity == std::array<double, 3>{0.5, 0.0, 0.0}));
  BOOST_TEST(s.regions[1].name == "hot");
  BOOST_TEST((s.domain_max == std::array<double, 3>{1.0, 0.2, 0.0}));
  BOOST_TEST(s.viscosity.alpha == 0.5);
  BOOST_TEST(s.viscosity.beta == 2.0);
  BOOST_TEST(s.periodic(0));
  BOOST_TEST(!s.periodic(1));
  BOOST_TEST(!s.output.initial_snapshot);

  // The stored case is the table after the overrides: it reparses to the same Scene without them.
  BOOST_TEST(s.case_text.find("arkode") != std::string::npos);
  BOOST_TEST(s.case_text.find("x_min") != std::string::npos);
  check_reparses(s, "riemann.toml");
}

BOOST_AUTO_TEST_CASE(override_replaces_regions) {
  const Scene s = sphark::parse_scene(
      base_case, "c.toml", {"regions=[{min=[-1.0,0.0], max=[1.0,0.1], density=1, pressure=1, name='all'}]"});
  BOOST_TEST_REQUIRE(s.regions.size() == 1u);
  BOOST_TEST(s.regions[0].name == "all");
  check_reparses(s, "c.toml");
}

BOOST_AUTO_TEST_CASE(load_from_file) {
  const auto dir = std::filesystem::temp_directory_path() / "sphark_test_config";
  std::filesystem::create_directories(dir);
  const auto path = dir / "shock_tube.toml";
  {
    std::ofstream out(path);
    out << base_case;
  }
  const Scene s = sphark::load_scene(path.string(), {"particles.count=50"});
  BOOST_TEST(s.name == "shock_tube");
  BOOST_TEST(s.output.file == "shock_tube.h5");
  BOOST_TEST(s.particle_count == 50u);

  // Messages name the file as given.
  try {
    sphark::load_scene(path.string(), {"particles.count=0"});
    BOOST_FAIL("no CaseError");
  } catch (const CaseError& e) {
    BOOST_TEST(std::string(e.what()).find(path.string() + " (override): particles.count = 0") == 0u);
  }

  const std::string missing = (dir / "no_such_case.toml").string();
  try {
    sphark::load_scene(missing);
    BOOST_FAIL("no CaseError");
  } catch (const CaseError& e) {
    const std::string what = e.what();
    BOOST_TEST(what.find(missing) != std::string::npos);
    BOOST_TEST(what.find("cannot read") != std::string::npos);
  }
  std::filesystem::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(bad_inputs) {
  const auto cases = bad_cases();
  BOOST_TEST(cases.size() >= 20u);
  for (const BadCase& c : cases) {
    BOOST_TEST_CONTEXT(c.label) {
      const std::string message = error_of(c.text, c.overrides);
      BOOST_TEST_INFO("message: " << message);
      BOOST_TEST(!message.empty());
      BOOST_TEST_MESSAGE(c.label << ": " << message);
      for (const std::string& needle : c.needles) {
        BOOST_TEST_INFO("message: " << message);
        BOOST_TEST(message.find(needle) != std::string::npos, "'" << needle << "' missing");
      }
    }
  }
}

BOOST_AUTO_TEST_CASE(base_case_is_valid) {
  // The bad inputs above are edits of this case: it must be accepted as it stands.
  BOOST_CHECK_NO_THROW(sphark::parse_scene(base_case, "case.toml"));
}

BOOST_AUTO_TEST_SUITE_END()
