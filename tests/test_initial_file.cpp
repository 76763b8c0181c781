// Tests of [initial] file (initial_file.hpp, io/initial_file_reader.hpp): the minimal layout
// read into the initial state, and every error of the reader naming the file and the dataset.
#include <boost/test/unit_test.hpp>

#include <hdf5.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "sphark/config.hpp"
#include "sphark/setup.hpp"

namespace fs = std::filesystem;

namespace {

// A 2D case in [-0.5, 0.5]^2 reading `file`.
std::string case_text(const std::string& file, const std::string& boundary = "free") {
  return "dimension = 2\n[domain]\nmin = [-0.5, -0.5]\nmax = [0.5, 0.5]\n[boundary]\nx = \"" + boundary +
         "\"\ny = \"" + boundary + "\"\n[initial]\nfile = \"" + file + "\"\n[output]\ntimes = [0.1]\n";
}

// The datasets of a minimal-layout file: 4 particles unless changed.
struct Minimal {
  std::vector<double> position{-0.25, -0.25, 0.25, -0.25, -0.25, 0.25, 0.25, 0.25};
  std::vector<hsize_t> position_shape{4, 2};
  std::vector<double> velocity{0, 0, 0.5, 0, 0, 0, 0, -0.5};
  std::vector<double> mass{0.25, 0.25, 0.25, 0.25};
  std::vector<double> density{1, 1, 1, 1};
  std::vector<double> pressure{1, 2, 3, 4};
  std::vector<std::int64_t> id{10, 11, 12, 13};
  bool with_velocity = true, with_pressure = true, integer_mass = false;
};

void put(hid_t f, const char* name, hid_t type, std::vector<hsize_t> dims, const void* data) {
  const hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
  const hid_t d = H5Dcreate2(f, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  BOOST_REQUIRE(d >= 0);
  BOOST_REQUIRE(H5Dwrite(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) >= 0);
  H5Dclose(d);
  H5Sclose(space);
}

std::string write_minimal(const std::string& name, const Minimal& m) {
  const std::string path = (fs::temp_directory_path() / ("sphark-ics-" + std::to_string(::getpid()) + "-" + name)).string();
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  BOOST_REQUIRE(f >= 0);
  const hsize_t n = m.mass.size();
  put(f, "position", H5T_NATIVE_DOUBLE, m.position_shape, m.position.data());
  if (m.with_velocity) put(f, "velocity", H5T_NATIVE_DOUBLE, {m.velocity.size() / 2, 2}, m.velocity.data());
  if (m.integer_mass) {
    const std::vector<std::int64_t> im(n, 1);
    put(f, "mass", H5T_NATIVE_INT64, {n}, im.data());
  } else {
    put(f, "mass", H5T_NATIVE_DOUBLE, {n}, m.mass.data());
  }
  put(f, "density", H5T_NATIVE_DOUBLE, {m.density.size()}, m.density.data());
  if (m.with_pressure) put(f, "pressure", H5T_NATIVE_DOUBLE, {m.pressure.size()}, m.pressure.data());
  put(f, "id", H5T_NATIVE_INT64, {m.id.size()}, m.id.data());
  H5Fclose(f);
  return path;
}

sphark::InitialConditions set_up(const std::string& file, const std::string& boundary = "free") {
  return sphark::make_initial_conditions(sphark::parse_scene(case_text(file, boundary), "ics.toml"));
}

// The set-up of `file` fails with a CaseError whose message holds every one of `words`.
void refused(const std::string& file, const std::vector<std::string>& words) {
  bool thrown = false;
  try {
    set_up(file);
  } catch (const sphark::CaseError& e) {
    thrown = true;
    const std::string msg = e.what();
    BOOST_TEST_CONTEXT(msg) {
      BOOST_TEST(msg.find("ics.toml:") == 0);
      BOOST_TEST(msg.find(fs::path(file).filename().string()) != std::string::npos);
      for (const auto& w : words) BOOST_TEST(msg.find(w) != std::string::npos, "says '" << w << "'");
    }
  }
  BOOST_TEST(thrown, file << " was accepted");
  fs::remove(file);
}

}  // namespace

BOOST_AUTO_TEST_SUITE(initial_file)

BOOST_AUTO_TEST_CASE(minimal_layout_is_the_state) {
  Minimal m;
  const std::string f = write_minimal("good.h5", m);
  const sphark::InitialConditions ic = set_up(f);
  fs::remove(f);
  BOOST_TEST(ic.constants.id == m.id);
  BOOST_TEST(ic.constants.mass == m.mass);
  // h = h_factor (V/n)^(1/D) = 1.3 (1/4)^(1/2)
  BOOST_TEST(ic.parameters.h == 1.3 * 0.5);
  const std::size_t n = 4;
  for (std::size_t k = 0; k < 2 * n; ++k) {
    BOOST_TEST(ic.state[k] == m.position[k]);
    BOOST_TEST(ic.state[2 * n + k] == m.velocity[k]);
  }
  for (std::size_t i = 0; i < n; ++i) {
    BOOST_TEST(ic.state[4 * n + i] == m.density[i]);
    BOOST_TEST(ic.state[5 * n + i] == m.pressure[i] / ((5.0 / 3.0 - 1.0) * m.density[i]));  // (10)
  }
}

BOOST_AUTO_TEST_CASE(periodic_positions_are_wrapped) {
  Minimal m;
  m.position[0] = 0.75;  // = -0.25 across the seam
  const std::string f = write_minimal("wrap.h5", m);
  const sphark::InitialConditions ic = set_up(f, "periodic");
  fs::remove(f);
  BOOST_TEST(ic.state[0] == -0.25);
}

BOOST_AUTO_TEST_CASE(bad_files_are_refused) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Bad {
    const char* name;
    std::function<void(Minimal&)> edit;
    std::vector<std::string> words;
  };
  const std::vector<Bad> bad{
      {"no_velocity.h5", [](Minimal& m) { m.with_velocity = false; }, {"/velocity", "missing"}},
      {"short_mass.h5", [](Minimal& m) { m.mass.pop_back(); }, {"/mass", "shape (3)", "expected (4)"}},
      {"int_mass.h5", [](Minimal& m) { m.integer_mass = true; }, {"/mass", "floating-point"}},
      {"three_d.h5", [](Minimal& m) { m.position_shape = {2, 3}; m.position.resize(6); }, {"/position", "3D", "dimension = 2"}},
      {"nan.h5", [nan](Minimal& m) { m.velocity[5] = nan; }, {"/velocity", "particle 2", "nan"}},
      {"neg_mass.h5", [](Minimal& m) { m.mass[1] = -0.5; }, {"/mass", "particle 1", "-0.5", "> 0"}},
      {"zero_rho.h5", [](Minimal& m) { m.density[3] = 0; }, {"/density", "particle 3", "> 0"}},
      {"neg_p.h5", [](Minimal& m) { m.pressure[0] = -1; }, {"/pressure", "particle 0", ">= 0"}},
      {"outside.h5", [](Minimal& m) { m.position[3] = -0.6; }, {"/position", "particle 1", "-0.6", "outside"}},
      {"dup_id.h5", [](Minimal& m) { m.id[3] = 10; }, {"/id", "particle 3", "= 10", "unique"}},
      {"no_p.h5", [](Minimal& m) { m.with_pressure = false; }, {"/pressure", "internal_energy"}},
  };
  for (const Bad& b : bad) {
    Minimal m;
    b.edit(m);
    refused(write_minimal(b.name, m), b.words);
  }
  const std::string text = (fs::temp_directory_path() / "sphark-ics-text.h5").string();
  std::ofstream(text) << "not hdf5\n";
  refused(text, {"not an HDF5 file"});
  refused((fs::temp_directory_path() / "sphark-ics-absent.h5").string(), {"no such file"});
}

BOOST_AUTO_TEST_SUITE_END()
