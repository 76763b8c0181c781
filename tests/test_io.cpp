// Tests of sphark::io: HDF5 snapshot/diagnostics output, the XDMF companion, the reader.
#include <boost/property_tree/ptree.hpp>
#include <boost/property_tree/xml_parser.hpp>
#include <boost/test/unit_test.hpp>

#include <hdf5.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <bit>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <new>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "sphark/io/hdf5_output.hpp"
#include "sphark/io/isolated_read.hpp"
#include "../src/io/isolated_read.hpp"  // the child of isolated reads, tested alone
#include "../src/io/global_heap.hpp"      // the global heap check, on the fuzzer's file
#include "../src/io/object_headers.hpp"    // the walk of object headers, on hand-made files

namespace fs = std::filesystem;
using namespace sphark::io;

namespace {

// A fresh directory under the system temporary directory, removed with its contents.
class TempDir {
 public:
  TempDir() {
    static std::atomic<unsigned> counter{0};
    std::random_device rd;
    path_ = fs::temp_directory_path() /
            ("sphark-test-io-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) +
             "-" + std::to_string(rd()));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

const std::string case_toml =
    "# shock tube\n[case]\nname = \"sod\"\n\n[gas]\ngamma = 1.4\n"
    "[output]\nnote = \"quotes \\\" and <xml> & unicode \xc3\xa9\"\n";

// Values that only a bit-exact round trip preserves.
double special_value(std::size_t k) {
  switch (k % 7) {
    case 0: return -0.0;
    case 1: return std::bit_cast<double>(std::uint64_t{0x7ff80000deadbeefULL});  // NaN payload
    case 2: return std::numeric_limits<double>::infinity();
    case 3: return std::numeric_limits<double>::denorm_min();
    case 4: return -std::numeric_limits<double>::max();
    default: return 0.1 * static_cast<double>(k) + 1.0 / 3.0;
  }
}

// Owns the arrays behind a SnapshotData.
struct ParticleArrays {
  int dim = 0;
  double time = 0.0;
  std::int64_t step = 0;
  std::size_t n = 0;
  std::vector<double> position, velocity, density, internal_energy, pressure, mass;
  std::vector<std::int64_t> id;

  ParticleArrays(int d, std::size_t count, std::size_t seed) : dim(d), n(count) {
    time = 0.125 * static_cast<double>(seed) + 1e-17;
    step = static_cast<std::int64_t>(seed) * 1000 + 7;
    const std::size_t nd = count * static_cast<std::size_t>(d);
    auto fill = [&](std::vector<double>& v, std::size_t size, std::size_t salt) {
      v.resize(size);
      for (std::size_t i = 0; i < size; ++i) v[i] = special_value(i + salt + 13 * seed);
    };
    fill(position, nd, 1);
    fill(velocity, nd, 2);
    fill(density, count, 3);
    fill(internal_energy, count, 4);
    fill(pressure, count, 5);
    fill(mass, count, 6);
    id.resize(count);
    for (std::size_t i = 0; i < count; ++i) {
      id[i] = static_cast<std::int64_t>(i * 3 + seed) - 2;
    }
    if (count > 0) id[0] = std::numeric_limits<std::int64_t>::min();
  }

  SnapshotData data() const {
    return SnapshotData{dim,      time,    step,     n,       position,       velocity,
                        density,  internal_energy, pressure, mass, id, {}, {}};
  }
};

DiagnosticsRow diagnostics_row(std::size_t i) {
  DiagnosticsRow r;
  r.time = 0.01 * static_cast<double>(i);
  r.dt = special_value(i + 5);
  r.step = static_cast<std::int64_t>(i) - 1;
  r.rhs_evals = static_cast<std::int64_t>(i * i) + (std::int64_t{1} << 40);
  r.mass = 1.0 + special_value(i);
  r.momentum = {special_value(i + 1), special_value(i + 2), special_value(i + 3)};
  r.energy = special_value(i + 4) - 2.5;
  return r;
}

std::vector<std::uint64_t> bits(const std::vector<double>& v) {
  std::vector<std::uint64_t> b(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) b[i] = std::bit_cast<std::uint64_t>(v[i]);
  return b;
}

std::uint64_t bits(double v) { return std::bit_cast<std::uint64_t>(v); }

void check_snapshot(const Snapshot& got, const ParticleArrays& want) {
  BOOST_TEST(bits(got.time) == bits(want.time));
  BOOST_TEST(got.step == want.step);
  BOOST_TEST(got.size() == want.n);
  BOOST_TEST(bits(got.position) == bits(want.position), boost::test_tools::per_element());
  BOOST_TEST(bits(got.velocity) == bits(want.velocity), boost::test_tools::per_element());
  BOOST_TEST(bits(got.density) == bits(want.density), boost::test_tools::per_element());
  BOOST_TEST(bits(got.internal_energy) == bits(want.internal_energy),
             boost::test_tools::per_element());
  BOOST_TEST(bits(got.pressure) == bits(want.pressure), boost::test_tools::per_element());
  BOOST_TEST(bits(got.mass) == bits(want.mass), boost::test_tools::per_element());
  BOOST_TEST(got.id == want.id, boost::test_tools::per_element());
}

void check_diagnostics(const Diagnostics& got, std::size_t rows, int dim) {
  BOOST_TEST_REQUIRE(got.size() == rows);
  BOOST_TEST(got.dt.size() == rows);
  BOOST_TEST(got.step.size() == rows);
  BOOST_TEST(got.rhs_evals.size() == rows);
  BOOST_TEST(got.mass.size() == rows);
  BOOST_TEST(got.energy.size() == rows);
  BOOST_TEST_REQUIRE(got.momentum.size() == rows * static_cast<std::size_t>(dim));
  for (std::size_t i = 0; i < rows; ++i) {
    BOOST_TEST_CONTEXT("diagnostics row " << i) {
      const DiagnosticsRow w = diagnostics_row(i);
      BOOST_TEST(bits(got.time[i]) == bits(w.time));
      BOOST_TEST(bits(got.dt[i]) == bits(w.dt));
      BOOST_TEST(got.step[i] == w.step);
      BOOST_TEST(got.rhs_evals[i] == w.rhs_evals);
      BOOST_TEST(bits(got.mass[i]) == bits(w.mass));
      BOOST_TEST(bits(got.energy[i]) == bits(w.energy));
      for (int c = 0; c < dim; ++c) {
        BOOST_TEST(bits(got.momentum[i * static_cast<std::size_t>(dim) + static_cast<std::size_t>(c)]) ==
                   bits(w.momentum[static_cast<std::size_t>(c)]));
      }
    }
  }
}

std::string read_text(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

template <class F>
std::string thrown_message(F&& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return {};
}

bool contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

// ---- The XDMF companion, parsed (Boost.PropertyTree's XML parser, header-only) ----------

namespace pt = boost::property_tree;

// The element children of `node` named `tag` (attributes and comments are children too).
std::vector<const pt::ptree*> children(const pt::ptree& node, const std::string& tag) {
  std::vector<const pt::ptree*> out;
  for (const auto& [name, child] : node)
    if (name == tag) out.push_back(&child);
  return out;
}

std::string attribute_of(const pt::ptree& node, const std::string& name) {
  return node.get<std::string>("<xmlattr>." + name, "<missing>");
}

// What one DataItem must say and what the HDF5 dataset it names must hold.
struct ExpectedItem {
  std::string dims;     // "n", "n D" or "n 3"
  bool integer = false;  // NumberType Int (int64) or Float (double), Precision 8 either way
  std::string dataset;  // path in the .h5
  std::vector<std::uint64_t> bits;  // the values, bit for bit (doubles as their bits)
};

std::vector<std::uint64_t> int_bits(const std::vector<std::int64_t>& v) {
  std::vector<std::uint64_t> b(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) b[i] = static_cast<std::uint64_t>(v[i]);
  return b;
}

// The only DataItem below `parent`: its markup, and the dataset it names read back from `f`.
void check_data_item_body(const pt::ptree& parent, const std::string& h5_basename, hid_t f,
                          const ExpectedItem& want) {
  const auto items = children(parent, "DataItem");
  BOOST_TEST_REQUIRE(items.size() == 1u);
  const pt::ptree& item = *items[0];
  BOOST_TEST(attribute_of(item, "Dimensions") == want.dims);
  BOOST_TEST(attribute_of(item, "NumberType") == (want.integer ? "Int" : "Float"));
  BOOST_TEST(attribute_of(item, "Precision") == "8");
  BOOST_TEST(attribute_of(item, "Format") == "HDF");
  // The reference, unescaped by the parser: the basename, ':', the dataset of this grid.
  BOOST_TEST_REQUIRE(item.data() == h5_basename + ":" + want.dataset);

  const hid_t d = H5Dopen2(f, want.dataset.c_str(), H5P_DEFAULT);
  BOOST_TEST_REQUIRE(d >= 0);
  const hid_t space = H5Dget_space(d), type = H5Dget_type(d);
  hsize_t extent[3] = {0, 0, 0};
  const int rank = H5Sget_simple_extent_ndims(space);
  std::string dims;
  if (rank >= 1 && rank <= 3) {
    H5Sget_simple_extent_dims(space, extent, nullptr);
    for (int i = 0; i < rank; ++i) {
      if (i > 0) dims += ' ';
      dims += std::to_string(extent[i]);
    }
  }
  BOOST_TEST(dims == want.dims);  // the dataset has the shape the XDMF gives
  BOOST_TEST((H5Tget_class(type) == (want.integer ? H5T_INTEGER : H5T_FLOAT)));
  BOOST_TEST(H5Tget_size(type) == 8u);
  const auto count = static_cast<std::size_t>(H5Sget_simple_extent_npoints(space));
  std::vector<std::uint64_t> got(count);
  if (count == want.bits.size() && count > 0)
    BOOST_TEST(H5Dread(d, want.integer ? H5T_NATIVE_INT64 : H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT,
                       got.data()) >= 0);
  H5Tclose(type);
  H5Sclose(space);
  H5Dclose(d);
  BOOST_TEST_REQUIRE(count == want.bits.size());
  BOOST_TEST(got == want.bits, boost::test_tools::per_element());
}

void check_data_item(const pt::ptree& parent, const std::string& h5_basename, hid_t f, const ExpectedItem& want) {
  BOOST_TEST_CONTEXT("DataItem for " << want.dataset) { check_data_item_body(parent, h5_basename, f, want); }
}

// Parses the .xmf of `h5_path` and checks it against the snapshots written, in order: one
// Uniform grid per snapshot in a Temporal collection, with the snapshot's name, time and
// step, and every DataItem naming its own dataset of its own snapshot with the right
// dimensions, whose values (read back from the .h5) are the ones written: the snapshot's
// fields, the polyvertex connectivity 0..n-1 and, in 1-D, the positions padded to (x, 0, 0).
void check_xdmf(const std::string& h5_path, int dim, const std::vector<ParticleArrays>& snaps) {
  pt::ptree doc;
  {
    std::ifstream in(xdmf_path_for(h5_path));
    BOOST_TEST_REQUIRE(in.good());
    pt::read_xml(in, doc);  // throws on malformed XML (an unescaped '&', an unclosed tag)
  }
  const std::string base = fs::path(h5_path).filename().string();
  const std::string D = std::to_string(dim);
  BOOST_TEST_REQUIRE(children(doc, "Xdmf").size() == 1u);
  const pt::ptree& xdmf = doc.get_child("Xdmf");
  BOOST_TEST(attribute_of(xdmf, "Version") == "2.0");
  BOOST_TEST_REQUIRE(children(xdmf, "Domain").size() == 1u);
  const auto collections = children(xdmf.get_child("Domain"), "Grid");
  BOOST_TEST_REQUIRE(collections.size() == 1u);
  const pt::ptree& collection = *collections[0];
  BOOST_TEST(attribute_of(collection, "GridType") == "Collection");
  BOOST_TEST(attribute_of(collection, "CollectionType") == "Temporal");
  const auto grids = children(collection, "Grid");
  BOOST_TEST_REQUIRE(grids.size() == snaps.size());

  const hid_t f = H5Fopen(h5_path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  BOOST_TEST_REQUIRE(f >= 0);
  struct CloseFile {
    hid_t f;
    ~CloseFile() { H5Fclose(f); }
  } close_file{f};
  for (std::size_t k = 0; k < snaps.size(); ++k) {
    const ParticleArrays& s = snaps[k];
    const pt::ptree& grid = *grids[k];
    char name_buf[32];
    std::snprintf(name_buf, sizeof name_buf, "%06zu", k);
    const std::string name = name_buf;
    const std::string group = "/snapshots/" + name;
    const std::string n = std::to_string(s.n);
    BOOST_TEST_CONTEXT("grid " << k << " (" << name << ", n = " << n << ")") {
      BOOST_TEST(attribute_of(grid, "Name") == name);
      BOOST_TEST(attribute_of(grid, "GridType") == "Uniform");
      const auto time = children(grid, "Time");
      BOOST_TEST_REQUIRE(time.size() == 1u);
      BOOST_TEST(bits(std::strtod(attribute_of(*time[0], "Value").c_str(), nullptr)) == bits(s.time));
      const auto info = children(grid, "Information");
      BOOST_TEST_REQUIRE(info.size() == 1u);
      BOOST_TEST(attribute_of(*info[0], "Name") == "step");
      BOOST_TEST(attribute_of(*info[0], "Value") == std::to_string(s.step));

      const auto topology = children(grid, "Topology");
      BOOST_TEST_REQUIRE(topology.size() == 1u);
      BOOST_TEST(attribute_of(*topology[0], "TopologyType") == "Polyvertex");
      BOOST_TEST(attribute_of(*topology[0], "NumberOfElements") == n);
      std::vector<std::int64_t> connectivity(s.n);
      for (std::size_t i = 0; i < s.n; ++i) connectivity[i] = static_cast<std::int64_t>(i);
      check_data_item(*topology[0], base, f, {n, true, "/xdmf/connectivity_" + n, int_bits(connectivity)});

      const auto geometry = children(grid, "Geometry");
      BOOST_TEST_REQUIRE(geometry.size() == 1u);
      BOOST_TEST(attribute_of(*geometry[0], "GeometryType") == (dim == 2 ? "XY" : "XYZ"));
      if (dim == 1) {
        // 1-D: the writer's extra n x 3 dataset, (x, +0, +0) per particle.
        std::vector<double> xyz(3 * s.n, 0.0);
        for (std::size_t i = 0; i < s.n; ++i) xyz[3 * i] = s.position[i];
        check_data_item(*geometry[0], base, f, {n + " 3", false, "/xdmf/position_xyz/" + name, bits(xyz)});
      } else {
        check_data_item(*geometry[0], base, f, {n + " " + D, false, group + "/position", bits(s.position)});
      }

      struct Field {
        const char* name;
        const char* type;
        ExpectedItem item;
      };
      const std::vector<Field> fields = {
          // n x D also in 1-D (a Scalar attribute over the n x 1 dataset).
          {"velocity", dim == 1 ? "Scalar" : "Vector", {n + " " + D, false, group + "/velocity", bits(s.velocity)}},
          {"density", "Scalar", {n, false, group + "/density", bits(s.density)}},
          {"internal_energy", "Scalar", {n, false, group + "/internal_energy", bits(s.internal_energy)}},
          {"pressure", "Scalar", {n, false, group + "/pressure", bits(s.pressure)}},
          {"mass", "Scalar", {n, false, group + "/mass", bits(s.mass)}},
          {"id", "Scalar", {n, true, group + "/id", int_bits(s.id)}},
      };
      const auto attributes = children(grid, "Attribute");
      BOOST_TEST(attributes.size() == fields.size());
      for (const Field& field : fields) {
        BOOST_TEST_CONTEXT("attribute " << field.name) {
          std::vector<const pt::ptree*> found;
          for (const pt::ptree* a : attributes)
            if (attribute_of(*a, "Name") == field.name) found.push_back(a);
          BOOST_TEST_REQUIRE(found.size() == 1u);
          BOOST_TEST(attribute_of(*found[0], "AttributeType") == field.type);
          BOOST_TEST(attribute_of(*found[0], "Center") == "Node");
          check_data_item(*found[0], base, f, field.item);
        }
      }
    }
  }
}

// Runs `body` in a forked child that ends by SIGKILL (no destructors, no buffer flushing,
// no atexit), as when a run is killed. Returns true if the child died of that SIGKILL.
template <class F>
bool run_and_kill_child(F&& body) {
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    try {
      body();
    } catch (...) {
      ::_exit(3);
    }
    ::kill(::getpid(), SIGKILL);
    ::_exit(4);  // not reached
  }
  int status = 0;
  if (::waitpid(pid, &status, 0) != pid) return false;
  return WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL;
}

// Files, groups, datasets and attributes still open anywhere in the process.
ssize_t open_hdf5_objects() { return H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL); }

// Checks at the end of every test case that nothing (writer, reader, error path) leaked an
// HDF5 identifier.
struct NoLeakedHandles {
  NoLeakedHandles() = default;
  NoLeakedHandles(const NoLeakedHandles&) = delete;
  NoLeakedHandles& operator=(const NoLeakedHandles&) = delete;
  ~NoLeakedHandles() { BOOST_TEST(open_hdf5_objects() == 0); }
};

void round_trip(int dim) {
  TempDir dir;
  const std::string path = dir.file("run.h5");
  const std::vector<ParticleArrays> snaps = {ParticleArrays(dim, 7, 0), ParticleArrays(dim, 3, 1),
                                             ParticleArrays(dim, 12, 2)};
  std::size_t rows = 0;
  {
    SnapshotWriter w(path, dim, 5.0 / 3.0, case_toml, false);
    BOOST_TEST(w.path() == path);
    BOOST_TEST(w.dimension() == dim);
    for (const ParticleArrays& s : snaps) {
      for (int r = 0; r < 4; ++r) w.append_diagnostics(diagnostics_row(rows++));
      w.write_snapshot(s.data());
    }
    BOOST_TEST(w.snapshot_count() == 3u);
    // Rows after the last snapshot are written by close() (here: the destructor).
    w.append_diagnostics(diagnostics_row(rows++));
    w.append_diagnostics(diagnostics_row(rows++));
  }

  const OutputFile out = read_output(path);
  BOOST_TEST(out.format == "sphark-1");
  BOOST_TEST(out.dimension == dim);
  BOOST_TEST(bits(out.gamma) == bits(5.0 / 3.0));
  BOOST_TEST(out.case_text == case_toml);
  BOOST_TEST_REQUIRE(out.snapshots.size() == snaps.size());
  for (std::size_t i = 0; i < snaps.size(); ++i) {
    BOOST_TEST_CONTEXT("snapshot " << i) { check_snapshot(out.snapshots[i], snaps[i]); }
  }
  check_diagnostics(out.diagnostics, rows, dim);
  check_xdmf(path, dim, snaps);

  // Group names, straight from the file.
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  BOOST_TEST_REQUIRE(f >= 0);
  for (const char* name : {"/snapshots/000000", "/snapshots/000001", "/snapshots/000002"}) {
    BOOST_TEST(H5Lexists(f, name, H5P_DEFAULT) > 0, name);
  }
  BOOST_TEST(H5Lexists(f, "/snapshots/000003", H5P_DEFAULT) == 0);
  H5G_info_t info{};
  const hid_t g = H5Gopen2(f, "/snapshots", H5P_DEFAULT);
  BOOST_TEST(H5Gget_info(g, &info) >= 0);
  BOOST_TEST(info.nlinks == 3u);
  H5Gclose(g);
  H5Fclose(f);
}


// ---- String attributes and the global heap (issue 15, tests/fuzz/findings/) ---------------

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// The signature of a global heap collection: a file without it has no variable-length data.
bool has_global_heap(const std::string& path) { return contains(file_bytes(path), "GCOL"); }

// The type of a string attribute: "fixed ascii", "fixed utf-8", "variable utf-8", ...
std::string string_type(const std::string& path, const char* object, const char* name) {
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  const hid_t attr = H5Aopen_by_name(f, object, name, H5P_DEFAULT, H5P_DEFAULT);
  const hid_t type = H5Aget_type(attr);
  std::string result = "not a string";
  if (H5Tget_class(type) == H5T_STRING)
    result = std::string(H5Tis_variable_str(type) > 0 ? "variable " : "fixed ") +
             (H5Tget_cset(type) == H5T_CSET_UTF8 ? "utf-8" : "ascii");
  H5Tclose(type);
  H5Aclose(attr);
  H5Fclose(f);
  return result;
}

// Replaces the root's string attribute `name` by a variable-length UTF-8 one holding `value`,
// as sphark wrote every string attribute before issue 15.
void make_variable_length(const std::string& path, const char* name, const std::string& value) {
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  BOOST_TEST_REQUIRE(f >= 0);
  BOOST_TEST(H5Adelete(f, name) >= 0);
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, H5T_VARIABLE);
  H5Tset_cset(type, H5T_CSET_UTF8);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate2(f, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  const char* text = value.c_str();
  BOOST_TEST(H5Awrite(attr, type, &text) >= 0);
  H5Aclose(attr);
  H5Sclose(space);
  H5Tclose(type);
  BOOST_TEST(H5Fclose(f) >= 0);
}

// An output of one snapshot with `case_text`, its string attributes made variable-length.
void write_old_style_output(const std::string& path, const std::string& case_text) {
  {
    SnapshotWriter w(path, 2, 1.4, case_text, false);
    w.write_snapshot(ParticleArrays(2, 5, 0).data());
  }
  make_variable_length(path, "format", "sphark-1");
  make_variable_length(path, "case", case_text);
}

const std::string findings_dir = SPHARK_SOURCE_DIR "/tests/fuzz/findings/";
}  // namespace

BOOST_AUTO_TEST_SUITE(io)

BOOST_FIXTURE_TEST_CASE(xdmf_path_replaces_the_extension, NoLeakedHandles) {
  BOOST_TEST(xdmf_path_for("foo/bar.h5") == "foo/bar.xmf");
  BOOST_TEST(xdmf_path_for("bar.h5") == "bar.xmf");
  BOOST_TEST(xdmf_path_for("/a.b/c.hdf5") == "/a.b/c.xmf");
  BOOST_TEST(xdmf_path_for("out/run") == "out/run.xmf");
}

BOOST_FIXTURE_TEST_CASE(round_trip_1d, NoLeakedHandles) { round_trip(1); }
BOOST_FIXTURE_TEST_CASE(round_trip_2d, NoLeakedHandles) { round_trip(2); }
BOOST_FIXTURE_TEST_CASE(round_trip_3d, NoLeakedHandles) { round_trip(3); }

BOOST_FIXTURE_TEST_CASE(snapshot_without_particles, NoLeakedHandles) {
  TempDir dir;
  const std::string path = dir.file("empty.h5");
  const ParticleArrays none(2, 0, 0), some(2, 4, 1);
  {
    SnapshotWriter w(path, 2, 1.4, "", false);
    w.write_snapshot(none.data());
    w.write_snapshot(some.data());
    w.write_snapshot(none.data());
  }
  const OutputFile out = read_output(path);
  BOOST_TEST_REQUIRE(out.snapshots.size() == 3u);
  check_snapshot(out.snapshots[0], none);
  check_snapshot(out.snapshots[1], some);
  check_snapshot(out.snapshots[2], none);
  BOOST_TEST(out.case_text.empty());
  BOOST_TEST(out.diagnostics.size() == 0u);
  check_xdmf(path, 2, {none, some, none});  // zero-length datasets, connectivity_0 shared
}

BOOST_FIXTURE_TEST_CASE(refuses_to_overwrite_unless_asked, NoLeakedHandles) {
  TempDir dir;
  const std::string path = dir.file("run.h5");
  const ParticleArrays s(3, 5, 0);
  {
    SnapshotWriter w(path, 3, 1.4, case_toml, false);
    w.write_snapshot(s.data());
  }
  const std::string msg =
      thrown_message([&] { SnapshotWriter again(path, 3, 1.4, case_toml, false); });
  BOOST_TEST(contains(msg, path), msg);
  BOOST_TEST(contains(msg, "exists"), msg);
  BOOST_TEST(read_output(path).snapshots.size() == 1u);  // untouched

  // A plain file that is not HDF5 is not overwritten either.
  const std::string other = dir.file("notes.txt");
  std::ofstream(other) << "keep me\n";
  BOOST_CHECK_THROW(SnapshotWriter(other, 1, 1.4, "", false), std::runtime_error);
  BOOST_TEST(read_text(other) == "keep me\n");

  {
    SnapshotWriter w(path, 2, 1.1, "new", true);
    BOOST_TEST(w.snapshot_count() == 0u);
  }
  const OutputFile out = read_output(path);
  BOOST_TEST(out.snapshots.empty());
  BOOST_TEST(out.dimension == 2);
  BOOST_TEST(out.case_text == "new");
  // The stale companion of the old run was removed rather than left pointing at nothing.
  BOOST_TEST(!fs::exists(xdmf_path_for(path)));
}

// With overwrite the old file and its .xmf stay as they were until the new file has a
// snapshot; a second writer of the same output is refused meanwhile (docs/output.md).
BOOST_FIXTURE_TEST_CASE(replacing_keeps_the_old_files_until_the_first_snapshot, NoLeakedHandles) {
  TempDir dir;
  const std::string path = dir.file("run.h5");
  const ParticleArrays old_snap(2, 5, 0), new_snap(3, 4, 1);
  {
    SnapshotWriter w(path, 2, 1.4, "old", false);
    w.write_snapshot(old_snap.data());
  }
  const std::string old_h5 = read_text(path), old_xmf = read_text(xdmf_path_for(path));
  {
    SnapshotWriter w(path, 3, 1.4, "new", true);
    BOOST_TEST(read_text(path) == old_h5);
    BOOST_TEST(read_text(xdmf_path_for(path)) == old_xmf);
    const std::string msg = thrown_message([&] { SnapshotWriter second(path, 3, 1.4, "", true); });
    BOOST_TEST(contains(msg, path), msg);
    BOOST_TEST(contains(msg, "another run"), msg);
    w.write_snapshot(new_snap.data());
    BOOST_TEST(read_output(path).case_text == "new");  // in place at its first snapshot
    BOOST_TEST(!fs::exists(path + ".tmp"));
  }
  BOOST_TEST(!fs::exists(path + ".lock"));  // released with the writer
  const OutputFile out = read_output(path);
  BOOST_TEST_REQUIRE(out.snapshots.size() == 1u);
  check_snapshot(out.snapshots[0], new_snap);
  check_xdmf(path, 3, {new_snap});

  // A writer destroyed by an exception before its first snapshot leaves no trace.
  const std::string new_h5 = read_text(path), new_xmf = read_text(xdmf_path_for(path));
  BOOST_CHECK_THROW(
      {
        SnapshotWriter w(path, 1, 1.4, "", true);
        throw std::runtime_error("the set-up failed");
      },
      std::runtime_error);
  BOOST_TEST(read_text(path) == new_h5);
  BOOST_TEST(read_text(xdmf_path_for(path)) == new_xmf);
  BOOST_TEST(!fs::exists(path + ".tmp"));
  BOOST_TEST(!fs::exists(path + ".lock"));
}

// abandon(): before the first snapshot the old files stay byte for byte (a plain close() would
// put the new, snapshot-less file in their place), nothing is left beside them; after it,
// the same as close().
BOOST_FIXTURE_TEST_CASE(abandon_before_the_first_snapshot_keeps_the_old_files, NoLeakedHandles) {
  TempDir dir;
  const std::string path = dir.file("run.h5");
  const ParticleArrays old_snap(2, 5, 0), new_snap(2, 4, 1);
  {
    SnapshotWriter w(path, 2, 1.4, "old", false);
    w.write_snapshot(old_snap.data());
  }
  const std::string old_h5 = read_text(path), old_xmf = read_text(xdmf_path_for(path));
  {
    SnapshotWriter w(path, 2, 1.4, "new", true);
    w.append_diagnostics({0.0, 0.1, 1, 2, 1.0, {0.0, 0.0, 0.0}, 1.0});
    w.abandon();
    BOOST_TEST(!w.is_open());
    w.abandon();  // idempotent
  }
  BOOST_TEST(read_text(path) == old_h5);
  BOOST_TEST(read_text(xdmf_path_for(path)) == old_xmf);
  BOOST_TEST(!fs::exists(path + ".tmp"));
  BOOST_TEST(!fs::exists(path + ".lock"));
  {
    SnapshotWriter w(path, 2, 1.4, "new", true);
    w.write_snapshot(new_snap.data());
    w.abandon();  // after a snapshot: close()
  }
  const OutputFile out = read_output(path);
  BOOST_TEST(out.case_text == "new");
  BOOST_TEST_REQUIRE(out.snapshots.size() == 1u);
  check_snapshot(out.snapshots[0], new_snap);
  check_xdmf(path, 2, {new_snap});
  BOOST_TEST(!fs::exists(path + ".lock"));
}

// Without overwrite the .xmf counts as much as the .h5; a directory or a device is never an
// output, even with overwrite, and nothing is removed.
BOOST_FIXTURE_TEST_CASE(both_paths_are_created_exclusively, NoLeakedHandles) {
  TempDir dir;
  const std::string path = dir.file("run.h5");
  std::ofstream(xdmf_path_for(path)) << "mine\n";
  const std::string msg = thrown_message([&] { SnapshotWriter w(path, 2, 1.4, "", false); });
  BOOST_TEST(contains(msg, xdmf_path_for(path)), msg);
  BOOST_TEST(contains(msg, "exists"), msg);
  BOOST_TEST(read_text(xdmf_path_for(path)) == "mine\n");
  BOOST_TEST(!fs::exists(path));
  BOOST_TEST(!fs::exists(path + ".lock"));

  const std::string e = dir.file("e.h5");
  fs::create_directory(xdmf_path_for(e));
  for (const bool overwrite : {false, true}) {
    const std::string m = thrown_message([&] { SnapshotWriter w(e, 2, 1.4, "", overwrite); });
    BOOST_TEST(contains(m, xdmf_path_for(e) + "': is a directory"), m);
    BOOST_TEST(fs::is_directory(xdmf_path_for(e)));
  }
  if (fs::exists("/dev/null")) {
    const std::string m = thrown_message([&] { SnapshotWriter w("/dev/null", 2, 1.4, "", true); });
    BOOST_TEST(contains(m, "not a regular file"), m);
    BOOST_TEST(fs::is_character_file("/dev/null"));
  }
}

BOOST_FIXTURE_TEST_CASE(unwritable_path_throws_with_the_path, NoLeakedHandles) {
  TempDir dir;
  const std::string path = dir.file("no/such/dir/run.h5");
  const std::string msg = thrown_message([&] { SnapshotWriter w(path, 3, 1.4, "", false); });
  BOOST_TEST(contains(msg, path), msg);
  BOOST_TEST(contains(msg, "does not exist"), msg);
  // With overwrite the same (the file cannot be created at all).
  const std::string msg2 = thrown_message([&] { SnapshotWriter w(path, 3, 1.4, "", true); });
  BOOST_TEST(contains(msg2, path), msg2);
  // The path names an existing directory: HDF5 itself refuses, and says why.
  const std::string msg3 =
      thrown_message([&] { SnapshotWriter w(dir.file(""), 3, 1.4, "", true); });
  BOOST_TEST(!msg3.empty());
  const std::string as_dir = dir.file("subdir");
  fs::create_directory(as_dir);
  const std::string msg4 = thrown_message([&] { SnapshotWriter w(as_dir, 3, 1.4, "", true); });
  BOOST_TEST(contains(msg4, as_dir), msg4);
}

BOOST_FIXTURE_TEST_CASE(invalid_arguments_are_rejected, NoLeakedHandles) {
  TempDir dir;
  BOOST_CHECK_THROW(SnapshotWriter(dir.file("a.h5"), 0, 1.4, "", false), std::invalid_argument);
  BOOST_CHECK_THROW(SnapshotWriter(dir.file("b.h5"), 4, 1.4, "", false), std::invalid_argument);
  BOOST_CHECK_THROW(SnapshotWriter(dir.file("c.xmf"), 3, 1.4, "", false), std::invalid_argument);
  BOOST_TEST(!fs::exists(dir.file("a.h5")));

  const std::string path = dir.file("run.h5");
  SnapshotWriter w(path, 2, 1.4, "", false);
  ParticleArrays s(2, 4, 0);
  SnapshotData bad = s.data();
  bad.dimension = 3;
  BOOST_CHECK_THROW(w.write_snapshot(bad), std::invalid_argument);
  bad = s.data();
  bad.density = bad.density.first(3);
  BOOST_CHECK_THROW(w.write_snapshot(bad), std::invalid_argument);
  bad = s.data();
  bad.position = bad.position.first(7);
  BOOST_CHECK_THROW(w.write_snapshot(bad), std::invalid_argument);
  BOOST_TEST(w.snapshot_count() == 0u);
  w.write_snapshot(s.data());  // the failed attempts left nothing behind
  BOOST_TEST(w.snapshot_count() == 1u);
  w.close();
  w.close();  // idempotent
  BOOST_TEST(!w.is_open());
  BOOST_CHECK_THROW(w.write_snapshot(s.data()), std::logic_error);
  BOOST_CHECK_THROW(w.append_diagnostics(diagnostics_row(0)), std::logic_error);
  BOOST_CHECK_NO_THROW(w.flush());
  const OutputFile out = read_output(path);
  BOOST_TEST_REQUIRE(out.snapshots.size() == 1u);
  check_snapshot(out.snapshots[0], s);
}

BOOST_FIXTURE_TEST_CASE(writer_can_be_moved, NoLeakedHandles) {
  TempDir dir;
  const std::string path = dir.file("run.h5");
  const ParticleArrays s(1, 3, 0);
  SnapshotWriter a(path, 1, 1.4, "", false);
  SnapshotWriter b(std::move(a));
  BOOST_TEST(!a.is_open());
  BOOST_TEST(a.path().empty());
  b.write_snapshot(s.data());
  BOOST_TEST(b.path() == path);
  b = SnapshotWriter(dir.file("other.h5"), 1, 1.4, "", false);  // closes run.h5
  BOOST_TEST(read_output(path).snapshots.size() == 1u);
  BOOST_TEST(b.path() == dir.file("other.h5"));
}

BOOST_FIXTURE_TEST_CASE(xdmf_lists_every_snapshot, NoLeakedHandles) {
  for (int dim = 1; dim <= 3; ++dim) {
    BOOST_TEST_CONTEXT("dimension " << dim) {
      TempDir dir;
      const std::string path = dir.file("sod & co.h5");
      // The last has the first one's n: the two grids share /xdmf/connectivity_5.
      const std::vector<ParticleArrays> snaps = {ParticleArrays(dim, 5, 0), ParticleArrays(dim, 9, 1),
                                                 ParticleArrays(dim, 2, 2), ParticleArrays(dim, 5, 3)};
      SnapshotWriter w(path, dim, 1.4, "", false);
      BOOST_TEST(w.xdmf_path() == xdmf_path_for(path));
      BOOST_TEST(!fs::exists(w.xdmf_path()));  // written with the first snapshot
      for (std::size_t k = 0; k < snaps.size(); ++k) {
        w.write_snapshot(snaps[k].data());
        // Rewritten after every snapshot, so it always describes exactly those written
        // (read while the writer still has the file open).
        check_xdmf(path, dim, std::vector<ParticleArrays>(snaps.begin(), snaps.begin() + static_cast<long>(k) + 1));
      }
      w.close();

      // The raw text: the reference by basename, XML-escaped; no directory anywhere.
      const std::string xmf = read_text(xdmf_path_for(path));
      BOOST_TEST(contains(xmf, ">sod &amp; co.h5:/snapshots/000000/density</DataItem>"));
      BOOST_TEST(!contains(xmf, dir.file("")));
      BOOST_TEST(!contains(xmf, "sod & co"));
      check_xdmf(path, dim, snaps);
    }
  }
}

BOOST_FIXTURE_TEST_CASE(read_output_rejects_a_file_that_is_not_hdf5, NoLeakedHandles) {
  TempDir dir;
  const std::string path = dir.file("case.toml");
  std::ofstream(path) << case_toml;
  const std::string msg = thrown_message([&] { read_output(path); });
  BOOST_TEST(contains(msg, path), msg);
  BOOST_TEST(contains(msg, "not an HDF5 file"), msg);

  const std::string missing = dir.file("missing.h5");
  const std::string msg2 = thrown_message([&] { read_output(missing); });
  BOOST_TEST(contains(msg2, missing), msg2);
  BOOST_TEST(contains(msg2, "no such file"), msg2);
}

BOOST_FIXTURE_TEST_CASE(read_output_rejects_a_foreign_hdf5_file, NoLeakedHandles) {
  TempDir dir;
  const std::string plain = dir.file("plain.h5");
  const std::string wrong = dir.file("wrong.h5");
  for (const std::string& p : {plain, wrong}) {
    const hid_t f = H5Fcreate(p.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    BOOST_TEST_REQUIRE(f >= 0);
    if (p == wrong) {
      const hid_t type = H5Tcopy(H5T_C_S1);
      H5Tset_size(type, 8);
      const hid_t space = H5Screate(H5S_SCALAR);
      const hid_t attr = H5Acreate2(f, "format", type, space, H5P_DEFAULT, H5P_DEFAULT);
      BOOST_TEST(H5Awrite(attr, type, "sphark-0") >= 0);
      H5Aclose(attr);
      H5Sclose(space);
      H5Tclose(type);
    }
    H5Fclose(f);
  }
  const std::string msg = thrown_message([&] { read_output(plain); });
  BOOST_TEST(contains(msg, plain), msg);
  BOOST_TEST(contains(msg, "format"), msg);
  const std::string msg2 = thrown_message([&] { read_output(wrong); });
  BOOST_TEST(contains(msg2, wrong), msg2);
  BOOST_TEST(contains(msg2, "'sphark-0'"), msg2);  // fixed-length strings are read too
}

BOOST_FIXTURE_TEST_CASE(read_output_reports_a_missing_dataset, NoLeakedHandles) {
  TempDir dir;
  const std::string path = dir.file("run.h5");
  {
    SnapshotWriter w(path, 3, 1.4, "", false);
    w.write_snapshot(ParticleArrays(3, 4, 0).data());
    w.write_snapshot(ParticleArrays(3, 4, 1).data());
  }
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  BOOST_TEST_REQUIRE(f >= 0);
  BOOST_TEST(H5Ldelete(f, "/snapshots/000001/pressure", H5P_DEFAULT) >= 0);
  H5Fclose(f);
  const std::string msg = thrown_message([&] { read_output(path); });
  BOOST_TEST(contains(msg, path), msg);
  BOOST_TEST(contains(msg, "missing dataset '/snapshots/000001/pressure'"), msg);
}

BOOST_FIXTURE_TEST_CASE(snapshots_survive_sigkill, NoLeakedHandles) {
  TempDir dir;
  const std::string path = dir.file("killed.h5");
  const ParticleArrays a(2, 6, 0), b(2, 8, 1);
  const bool killed = run_and_kill_child([&] {
    // Deliberately never closed or destroyed: the process dies with the writer open.
    auto* w = new SnapshotWriter(path, 2, 1.4, case_toml, false);
    w->append_diagnostics(diagnostics_row(0));
    w->write_snapshot(a.data());
    w->append_diagnostics(diagnostics_row(1));
    w->append_diagnostics(diagnostics_row(2));
    w->write_snapshot(b.data());
    w->append_diagnostics(diagnostics_row(3));  // buffered only: lost with the process
  });
  BOOST_TEST_REQUIRE(killed);
  const OutputFile out = read_output(path);
  BOOST_TEST(out.case_text == case_toml);
  BOOST_TEST_REQUIRE(out.snapshots.size() == 2u);
  check_snapshot(out.snapshots[0], a);
  check_snapshot(out.snapshots[1], b);
  check_diagnostics(out.diagnostics, 3, 2);
  check_xdmf(path, 2, {a, b});  // the companion as of the last snapshot, whole
}

BOOST_FIXTURE_TEST_CASE(flush_writes_buffered_diagnostics, NoLeakedHandles) {
  TempDir dir;
  const std::string path = dir.file("flushed.h5");
  const bool killed = run_and_kill_child([&] {
    auto* w = new SnapshotWriter(path, 3, 1.4, "", false);
    for (std::size_t i = 0; i < 1100; ++i) w->append_diagnostics(diagnostics_row(i));  // > 2 chunks
    w->flush();
    w->append_diagnostics(diagnostics_row(1100));  // lost
  });
  BOOST_TEST_REQUIRE(killed);
  const OutputFile out = read_output(path);
  BOOST_TEST(out.snapshots.empty());
  check_diagnostics(out.diagnostics, 1100, 3);
}

// Every string attribute sphark writes is fixed-length UTF-8: no global heap in the file, which
// a corrupt copy could make libhdf5 loop on (tests/fuzz/findings/hdf5_vlen_heap_hang.fuzz).
BOOST_FIXTURE_TEST_CASE(string_attributes_are_fixed_length, NoLeakedHandles) {
  TempDir dir;
  for (const std::string& text : {case_toml, std::string()}) {
    const std::string path = dir.file(text.empty() ? "empty.h5" : "run.h5");
    {
      SnapshotWriter w(path, 1, 1.4, text, false);
      w.write_snapshot(ParticleArrays(1, 4, 0).data());
    }
    // UTF-8 only for text that is not ASCII: an older sphark reads ASCII ones too.
    BOOST_TEST(string_type(path, "/", "format") == "fixed ascii");
    BOOST_TEST(string_type(path, "/", "case") == (text.empty() ? "fixed ascii" : "fixed utf-8"));
    BOOST_TEST(string_type(path, "/xdmf", "description") == "fixed ascii");
    BOOST_TEST(!has_global_heap(path));
    const OutputFile out = read_output(path);
    BOOST_TEST(out.format == "sphark-1");
    BOOST_TEST(out.case_text == text);
  }
}

// A case text longer than an object header holds is still written (variable-length) and read.
BOOST_FIXTURE_TEST_CASE(long_case_text_round_trip, NoLeakedHandles) {
  TempDir dir;
  const std::string path = dir.file("long.h5");
  std::string text = case_toml;
  while (text.size() <= 70'000) text += "# a comment line of a long case file, \xc3\xa9\n";
  {
    SnapshotWriter w(path, 1, 1.4, text, false);
    w.write_snapshot(ParticleArrays(1, 4, 0).data());
  }
  BOOST_TEST(string_type(path, "/", "case") == "variable utf-8");
  BOOST_TEST(string_type(path, "/", "format") == "fixed ascii");
  BOOST_TEST(read_output(path).case_text == text);
}

// A fixed-length string's size is the file's word: over 16 MiB it is refused, not allocated.
BOOST_FIXTURE_TEST_CASE(huge_fixed_length_string_is_refused, NoLeakedHandles) {
  TempDir dir;
  const std::string path = dir.file("huge.h5");
  // The root attributes read_output reads before the groups; `case` of 17 MiB, which needs the
  // dense attribute storage of the 1.8 format and later.
  const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_libver_bounds(fapl, H5F_LIBVER_LATEST, H5F_LIBVER_LATEST);
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  BOOST_TEST_REQUIRE(f >= 0);
  const hid_t space = H5Screate(H5S_SCALAR);
  const int dim = 1;
  const double gamma = 1.4;
  const auto numeric = [&](const char* name, hid_t type, const void* value) {
    const hid_t attr = H5Acreate2(f, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
    BOOST_TEST(H5Awrite(attr, type, value) >= 0);
    H5Aclose(attr);
  };
  const auto text = [&](const char* name, const std::string& value) {
    const hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, value.size());
    numeric(name, type, value.data());
    H5Tclose(type);
  };
  text("format", "sphark-1");
  numeric("dimension", H5T_NATIVE_INT, &dim);
  numeric("gamma", H5T_NATIVE_DOUBLE, &gamma);
  text("case", std::string(17u << 20, 'x'));
  H5Sclose(space);
  BOOST_TEST(H5Fclose(f) >= 0);
  H5Pclose(fapl);
  const std::string msg = thrown_message([&] { read_output(path); });
  BOOST_TEST(contains(msg, "attribute 'case' of '/' is a string of 17825792 bytes, more than the 16 MiB sphark reads"),
             msg);
}

// A dataset's shape is the file's word: more values than the file could hold is refused
// before a buffer is sized from it (fuzz_h5: terabytes asked for by a 110 kB file).
BOOST_FIXTURE_TEST_CASE(shape_larger_than_the_file_is_refused, NoLeakedHandles) {
  TempDir dir;
  const std::string path = dir.file("huge_shape.h5");
  {
    SnapshotWriter w(path, 1, 1.4, case_toml, false);
    w.write_snapshot(ParticleArrays(1, 4, 0).data());
  }
  // 2^40 positions (8 TiB), never written: HDF5 allocates no storage for them.
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  BOOST_TEST_REQUIRE(f >= 0);
  BOOST_TEST(H5Ldelete(f, "/snapshots/000000/position", H5P_DEFAULT) >= 0);
  const hsize_t dims[2] = {hsize_t{1} << 40, 1};
  const hid_t space = H5Screate_simple(2, dims, nullptr);
  const hid_t dset = H5Dcreate2(f, "/snapshots/000000/position", H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT,
                                H5P_DEFAULT);
  BOOST_TEST_REQUIRE(dset >= 0);
  H5Dclose(dset);
  H5Sclose(space);
  H5Fclose(f);
  const std::string msg = thrown_message([&] { read_output(path); });
  BOOST_TEST(contains(msg, "dataset '/snapshots/000000/position' has shape (1099511627776, 1), more 8-byte values "
                           "than the file's " + std::to_string(fs::file_size(path)) + " bytes can hold"),
             msg);
}

// Files of an older sphark (variable-length strings, a sound global heap) still read.
BOOST_FIXTURE_TEST_CASE(variable_length_strings_of_older_files_read, NoLeakedHandles) {
  TempDir dir;
  const std::string path = dir.file("old.h5");
  write_old_style_output(path, case_toml);
  BOOST_TEST_REQUIRE(string_type(path, "/", "case") == "variable utf-8");
  BOOST_TEST_REQUIRE(has_global_heap(path));
  const OutputFile out = read_output(path);
  BOOST_TEST(out.format == "sphark-1");
  BOOST_TEST(out.case_text == case_toml);
  BOOST_TEST(out.snapshots.size() == 1u);
}

// The same file with its global heap's free-space entry emptied (what the fuzzer found): refused
// with the collection and the entry named, where libhdf5 alone never returns (hence the timeout).
BOOST_FIXTURE_TEST_CASE(corrupt_global_heap_is_refused, NoLeakedHandles, *boost::unit_test::timeout(60)) {
  TempDir dir;
  const std::string path = dir.file("old.h5");
  write_old_style_output(path, case_toml);
  std::string bytes = file_bytes(path);
  const std::size_t heap = bytes.find("GCOL");
  BOOST_TEST_REQUIRE(heap != std::string::npos);
  const auto u64 = [&](std::size_t i) {
    std::uint64_t v = 0;
    for (int k = 7; k >= 0; --k) v = (v << 8) | static_cast<unsigned char>(bytes[i + static_cast<std::size_t>(k)]);
    return v;
  };
  // Each collection (a header of 16 bytes, its size at 8; the one in use may not be the first:
  // attributes replaced leave their old one behind) walked to its free-space entry (index 0).
  std::size_t first_entry = 0;
  for (std::size_t c = heap; c != std::string::npos; c = bytes.find("GCOL", c + 1)) {
    std::size_t at = 16;
    while (static_cast<unsigned char>(bytes[c + at]) != 0 || bytes[c + at + 1] != 0)
      at += 16 + (u64(c + at + 8) + 7) / 8 * 8;
    BOOST_TEST_REQUIRE(at < u64(c + 8));
    for (int k = 0; k < 8; ++k) bytes[c + at + 8 + static_cast<std::size_t>(k)] = 0;  // its size: 0
    if (c == heap) first_entry = c + at;
  }
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
  const std::string msg = thrown_message([&] { read_output(path); });
  BOOST_TEST(contains(msg, path), msg);
  BOOST_TEST(contains(msg, "attribute 'format' of '/'"), msg);
  BOOST_TEST(contains(msg, "global heap collection at byte " + std::to_string(heap)), msg);
  BOOST_TEST(contains(msg, "an empty free-space entry at byte " + std::to_string(first_entry)), msg);
}

// The fuzzer's input itself (tests/fuzz/findings/README.md): refused, not a hang. The mutation
// also emptied a symbol table node of the root group (libhdf5: "bad symbol table node
// signature"), which the walk of the object headers finds first; the global heap's check, which
// guarded the first read of a variable-length string, still finds the heap's empty entry.
BOOST_FIXTURE_TEST_CASE(fuzz_finding_vlen_heap_hang, NoLeakedHandles, *boost::unit_test::timeout(60)) {
  const std::string path = findings_dir + "hdf5_vlen_heap_hang.fuzz";
  const std::string msg = thrown_message([&] { read_output(path); });
  BOOST_TEST(contains(msg, "the object header of '/' (at byte 96): its group's B-tree node at byte 6144 has neither"), msg);
  BOOST_TEST(msg.find('\n') == std::string::npos, msg);
  const auto heap = sphark::io::detail::global_heap_problem(path);
  BOOST_TEST_REQUIRE(heap.has_value());
  BOOST_TEST(*heap == "the global heap collection at byte 2048 has an empty free-space entry at byte 2080, on which libhdf5 would loop forever");
}

// Isolated reads (include/sphark/io/isolated_read.hpp): what happens to the child is answered
// by the parent in one line, and the parent survives it.
BOOST_AUTO_TEST_CASE(isolated_read_reports_the_child_s_fate, *boost::unit_test::timeout(60)) {
  using sphark::io::detail::read_in_child;
  const std::string who = "'f.h5'";
  BOOST_TEST(!read_in_child(who, 0, [] {}).has_value());  // read whole: the caller reads
  const auto thrown = read_in_child(who, 0, [] { throw std::runtime_error("sphark::io: 'f.h5': no such file"); });
  BOOST_TEST_REQUIRE(thrown.has_value());
  BOOST_TEST(*thrown == "sphark::io: 'f.h5': no such file");  // the child's message, unchanged
  const auto crashed = read_in_child(who, 0, [] { ::raise(SIGSEGV); });
  BOOST_TEST_REQUIRE(crashed.has_value());
  BOOST_TEST(contains(*crashed, "'f.h5': reading the file crashed libhdf5 (signal 11"), *crashed);
  const auto no_memory = read_in_child(who, 0, [] { throw std::bad_alloc(); });
  BOOST_TEST_REQUIRE(no_memory.has_value());
  BOOST_TEST(*no_memory == "'f.h5': not enough memory to read the file");
  // A child that never returns (libhdf5 looping on a corrupt heap did) is killed at its limit:
  // here 0.3 s plus 1 MB at 10 MB/s = 0.4 s, within the test's 60 s.
  const auto start = std::chrono::steady_clock::now();
  const auto looped = read_in_child(who, 1'000'000, [] { for (;;) ::pause(); }, {0.3, 10e6});
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  BOOST_TEST_REQUIRE(looped.has_value());
  BOOST_TEST(contains(*looped, "'f.h5': reading the file did not end within 1 s"), *looped);
  BOOST_TEST(took >= 0.4);
  BOOST_TEST(took < 30.0);
}

// With isolated reads on, read_output answers as without: the same snapshots from a sound file,
// the same message from a corrupt one (the fuzzer's heap that made libhdf5 loop), and nothing
// forks twice (the parent's own read, after the child's, is not isolated again).
BOOST_FIXTURE_TEST_CASE(isolated_read_output_is_the_plain_one, NoLeakedHandles, *boost::unit_test::timeout(120)) {
  TempDir dir;
  const std::string path = dir.file("sound.h5");
  write_old_style_output(path, case_toml);
  const OutputFile plain = read_output(path);
  const std::string corrupt = findings_dir + "hdf5_vlen_heap_hang.fuzz";
  const std::string plain_msg = thrown_message([&] { read_output(corrupt); });
  sphark::io::set_isolated_reads(true);
  struct Off {
    ~Off() { sphark::io::set_isolated_reads(false); }
  } off;
  const OutputFile isolated = read_output(path);
  BOOST_TEST_REQUIRE(isolated.snapshots.size() == plain.snapshots.size());
  for (std::size_t k = 0; k < plain.snapshots.size(); ++k) {
    const auto& a = isolated.snapshots[k].position;
    const auto& b = plain.snapshots[k].position;  // bitwise (the values may hold NaN)
    BOOST_TEST((a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0));
    BOOST_TEST(isolated.snapshots[k].time == plain.snapshots[k].time);
  }
  BOOST_TEST(isolated.case_text == plain.case_text);
  BOOST_TEST(thrown_message([&] { read_output(corrupt); }) == plain_msg);
  BOOST_TEST(thrown_message([&] { read_output(dir.file("absent.h5")); }) ==
             "sphark::io: '" + dir.file("absent.h5") + "': no such file");
}

// The fuzzer's input (tests/fuzz/findings/README.md): the 'dimension' message states a
// dataspace of 16 648 bytes where it holds 56 in all, and libhdf5's decoder would copy past its
// buffer. Refused before libhdf5 opens the file, the message named by its place.
BOOST_FIXTURE_TEST_CASE(fuzz_finding_attribute_overflow, NoLeakedHandles) {
  const std::string path = findings_dir + "hdf5_attribute_overflow.fuzz";
  const std::string msg = thrown_message([&] { read_output(path); });
  BOOST_TEST(contains(msg, "the object header of '/' (at byte 96): the attribute message at byte 872 states a name of 10, a datatype of 12 and "
                           "a dataspace of 16648 bytes in 56 (libhdf5 would read past it): the file is corrupt"),
             msg);
  BOOST_TEST(msg.find('\n') == std::string::npos, msg);
}

// The fuzzer's input of 2026-12-19: an attribute message of version 109 in a boundary side's
// group, on which libhdf5 (H5Aiterate2) fails and its clean-up (H5A__close) crashes. Refused by
// the walk, naming the object, before libhdf5 opens the file.
BOOST_FIXTURE_TEST_CASE(fuzz_finding_attribute_release_crash, NoLeakedHandles) {
  const std::string path = findings_dir + "hdf5_attribute_release_crash.fuzz";
  const std::string msg = thrown_message([&] { read_output(path); });
  BOOST_TEST(contains(msg, "the object header of '/snapshots/000000/boundary/sides/x_max' (at byte 25168): the attribute "
                           "message at byte 32992 has version 109 (1 to 3 expected)"),
             msg);
}

namespace {
// A file with root attributes of each kind sphark and other writers use: fixed and
// variable-length strings, a scalar, an array, an empty one; the object header in version 1
// (libhdf5's default) or 2 (the newest format, as h5py's libver="latest").
void write_attribute_kinds(const std::string& path, bool newest) {
  const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  if (newest) H5Pset_libver_bounds(fapl, H5F_LIBVER_LATEST, H5F_LIBVER_LATEST);
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  H5Pclose(fapl);
  const auto put = [&](const char* name, hid_t type, hid_t space, const void* value) {
    const hid_t a = H5Acreate2(f, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
    BOOST_TEST(H5Awrite(a, type, value) >= 0);
    H5Aclose(a);
  };
  const hid_t scalar = H5Screate(H5S_SCALAR), null = H5Screate(H5S_NULL);
  const hsize_t five = 5;
  const hid_t array = H5Screate_simple(1, &five, nullptr);
  const hid_t fixed = H5Tcopy(H5T_C_S1), variable = H5Tcopy(H5T_C_S1);
  H5Tset_size(fixed, 8);
  H5Tset_size(variable, H5T_VARIABLE);
  const int dimension = 2;
  const double values[5] = {1, 2, 3, 4, 5};
  const char* text = "a variable-length string";
  put("format", fixed, scalar, "sphark-1");
  put("dimension", H5T_NATIVE_INT, scalar, &dimension);
  put("values", H5T_NATIVE_DOUBLE, array, values);
  put("text", variable, scalar, &text);
  const hid_t a = H5Acreate2(f, "nothing", H5T_NATIVE_DOUBLE, null, H5P_DEFAULT, H5P_DEFAULT);
  H5Aclose(a);
  // A group below the root with an attribute of its own: found through the root's symbol table
  // (version 1) or its link messages (version 2).
  const hid_t g = H5Gcreate2(f, "inner", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  const hid_t ga = H5Acreate2(g, "deeper", H5T_NATIVE_DOUBLE, array, H5P_DEFAULT, H5P_DEFAULT);
  BOOST_TEST(H5Awrite(ga, H5T_NATIVE_DOUBLE, values) >= 0);
  H5Aclose(ga);
  H5Gclose(g);
  for (hid_t id : {scalar, null, array}) H5Sclose(id);
  H5Tclose(fixed);
  H5Tclose(variable);
  BOOST_TEST(H5Fclose(f) >= 0);
}
}  // namespace

// Sound files pass (the io tests read sphark's own outputs, the initial-condition tests
// h5py's); a dataspace size made larger than its message is found in either header version,
// at the root and in a group below it.
BOOST_FIXTURE_TEST_CASE(attribute_check_sizes_each_message, NoLeakedHandles) {
  using sphark::io::detail::object_header_problem;
  TempDir dir;
  for (const bool newest : {false, true})
    for (const std::string& target : {std::string("values"), std::string("deeper")}) {
      const std::string path = dir.file(newest ? "v2.h5" : "v1.h5");
      write_attribute_kinds(path, newest);
      const auto sound = object_header_problem(path);
      BOOST_TEST(!sound.has_value(), (sound ? *sound : ""));
      // The message starts 8 bytes before its name (versions 1 and 2; 9 in version 3, libhdf5's
      // newest), its dataspace size 6 bytes after its start: made 0x..ff, past the message.
      std::string bytes = file_bytes(path);
      const std::size_t name = bytes.find(target + '\0');
      BOOST_TEST_REQUIRE(name != std::string::npos);
      const std::size_t message = name - (bytes[name - 9] == 3 ? 9 : 8);
      const int version = bytes[message];
      BOOST_TEST_REQUIRE((version >= 1 && version <= 3));
      bytes[message + 6] = static_cast<char>(0xff);
      std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
      const auto problem = object_header_problem(path);
      BOOST_TEST_REQUIRE(problem.has_value());
      const std::string object = target == "values" ? "/" : "/inner";
      BOOST_TEST(contains(*problem, "the object header of '" + object + "' (at byte "), *problem);
      BOOST_TEST(contains(*problem, "): the attribute message at byte"), *problem);
      BOOST_TEST(contains(*problem, "(libhdf5 would read past it)"), *problem);
    }
}

// The fuzzer's dataset findings of 2026-12-19 (tests/fuzz/findings/README.md): a compact
// dataset holding nothing for its 8 elements, a datatype of 4 GB elements; refused by name.
BOOST_FIXTURE_TEST_CASE(fuzz_findings_dataset_layout, NoLeakedHandles) {
  const std::string overflow = thrown_message([&] { read_output(findings_dir + "hdf5_dataset_read_overflow.fuzz"); });
  BOOST_TEST(contains(overflow, "the object header of '/diagnostics/step' (at byte 5984): its layout message holds 0 bytes of compact data for 8 elements of 8 bytes"), overflow);
  const std::string huge = thrown_message([&] { read_output(findings_dir + "hdf5_huge_element.fuzz"); });
  BOOST_TEST(contains(huge, "'/snapshots/000000/pressure' (at byte 13312): its layout message states 1600 bytes of contiguous data for 200 elements of 4194304008 bytes"), huge);
}

// A dataset's layout message against its dataspace and datatype: a compact dataset whose stored
// bytes, or a contiguous one whose stated size, is less than its elements need (libhdf5 copied
// past its buffer: the fuzzer's H5Dread findings of 2026-12-19) is refused by name.
BOOST_FIXTURE_TEST_CASE(dataset_layout_is_sized, NoLeakedHandles) {
  using sphark::io::detail::object_header_problem;
  TempDir dir;
  const double values[5] = {1.25, 2.25, 3.25, 4.25, 5.25};
  for (const bool compact : {true, false}) {
    const std::string path = dir.file(compact ? "compact.h5" : "contiguous.h5");
    {
      const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
      const hsize_t five = 5;
      const hid_t space = H5Screate_simple(1, &five, nullptr);
      const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
      H5Pset_layout(dcpl, compact ? H5D_COMPACT : H5D_CONTIGUOUS);
      const hid_t d = H5Dcreate2(f, "values", H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
      BOOST_TEST(H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values) >= 0);
      H5Dclose(d);
      H5Pclose(dcpl);
      H5Sclose(space);
      BOOST_TEST(H5Fclose(f) >= 0);
    }
    BOOST_TEST(!object_header_problem(path).has_value());
    // The layout message (version 3): version, class (0 compact: 2 bytes of size, then the data;
    // 1 contiguous: the address, then the size in 8 bytes), found by its bytes.
    std::string bytes = file_bytes(path);
    const auto le = [](std::uint64_t v, int n) {
      std::string out;
      for (int k = 0; k < n; ++k) out += static_cast<char>((v >> (8 * k)) & 0xff);
      return out;
    };
    std::size_t at = std::string::npos;
    if (compact) {
      std::string data(reinterpret_cast<const char*>(values), sizeof values);
      at = bytes.find(std::string("\x03\x00", 2) + le(40, 2) + data);
      BOOST_TEST_REQUIRE(at != std::string::npos);
      bytes.replace(at + 2, 2, le(8, 2));  // 8 bytes stored for 40
    } else {
      for (std::size_t p = bytes.find(std::string("\x03\x01", 2)); p != std::string::npos; p = bytes.find(std::string("\x03\x01", 2), p + 1))
        if (bytes.compare(p + 10, 8, le(40, 8)) == 0) at = p;
      BOOST_TEST_REQUIRE(at != std::string::npos);
      bytes.replace(at + 10, 8, le(16, 8));  // 16 bytes stated for 40
    }
    std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
    const auto problem = object_header_problem(path);
    BOOST_TEST_REQUIRE(problem.has_value());
    BOOST_TEST(contains(*problem, "the object header of '/values' (at byte "), *problem);
    BOOST_TEST(contains(*problem, compact ? "its layout message holds 8 bytes of compact data for 5 elements of 8 bytes"
                                          : "its layout message states 16 bytes of contiguous data for 5 elements of 8 bytes"),
               *problem);
    // read_output refuses it with the same words, before libhdf5 opens the file.
    BOOST_TEST(contains(thrown_message([&] { read_output(path); }), "its layout message"));
  }  // A dataset whose datatype is committed (a shared message: a reference, not sized) passes.
  const std::string path = dir.file("committed.h5");
  {
    const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const hid_t type = H5Tcopy(H5T_NATIVE_DOUBLE);
    BOOST_TEST(H5Tcommit2(f, "real", type, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT) >= 0);
    const hsize_t five = 5;
    const hid_t space = H5Screate_simple(1, &five, nullptr);
    const hid_t d = H5Dcreate2(f, "values", type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    BOOST_TEST(H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values) >= 0);
    H5Dclose(d);
    H5Sclose(space);
    H5Tclose(type);
    BOOST_TEST(H5Fclose(f) >= 0);
  }
  const auto committed = object_header_problem(path);
  BOOST_TEST(!committed.has_value(), (committed ? *committed : ""));
}

BOOST_AUTO_TEST_SUITE_END()
