// Tests of sphark::io: HDF5 snapshot/diagnostics output, the XDMF companion, the reader.
#include <boost/test/unit_test.hpp>

#include <hdf5.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <bit>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "sphark/io/hdf5_output.hpp"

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
                        density,  internal_energy, pressure, mass, id};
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

std::size_t count_occurrences(const std::string& text, const std::string& needle) {
  std::size_t count = 0;
  for (std::size_t pos = text.find(needle); pos != std::string::npos;
       pos = text.find(needle, pos + needle.size())) {
    ++count;
  }
  return count;
}

// The text of <Grid Name="name" ...> ... </Grid> in an XDMF document ("" if absent).
std::string grid_element(const std::string& xmf, const std::string& name) {
  const std::size_t start = xmf.find("<Grid Name=\"" + name + "\" GridType=\"Uniform\">");
  if (start == std::string::npos) return {};
  const std::size_t end = xmf.find("</Grid>", start);
  if (end == std::string::npos) return {};
  return xmf.substr(start, end - start);
}

// Value of the first XML attribute `attr="..."` in `text`.
std::string xml_attribute(const std::string& text, const std::string& attr) {
  const std::string key = attr + "=\"";
  const std::size_t start = text.find(key);
  if (start == std::string::npos) return {};
  const std::size_t end = text.find('"', start + key.size());
  return text.substr(start + key.size(), end - start - key.size());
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
  const std::string xmf = read_text(xdmf_path_for(path));
  BOOST_TEST(xml_attribute(grid_element(xmf, "000000"), "NumberOfElements") == "0");
  BOOST_TEST(xml_attribute(grid_element(xmf, "000001"), "NumberOfElements") == "4");
  BOOST_TEST(xml_attribute(grid_element(xmf, "000002"), "NumberOfElements") == "0");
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
      const std::vector<ParticleArrays> snaps = {ParticleArrays(dim, 5, 0),
                                                 ParticleArrays(dim, 9, 1),
                                                 ParticleArrays(dim, 2, 2)};
      SnapshotWriter w(path, dim, 1.4, "", false);
      BOOST_TEST(w.xdmf_path() == xdmf_path_for(path));
      BOOST_TEST(!fs::exists(w.xdmf_path()));  // written with the first snapshot
      for (std::size_t k = 0; k < snaps.size(); ++k) {
        w.write_snapshot(snaps[k].data());
        // Rewritten after every snapshot, so it always lists exactly those written.
        const std::string xmf = read_text(xdmf_path_for(path));
        BOOST_TEST(count_occurrences(xmf, "GridType=\"Uniform\"") == k + 1);
        BOOST_TEST(count_occurrences(xmf, "<Time ") == k + 1);
      }
      w.close();

      const std::string xmf = read_text(xdmf_path_for(path));
      BOOST_TEST(contains(xmf, "<Xdmf Version=\"2.0\">"));
      BOOST_TEST(contains(xmf, "CollectionType=\"Temporal\""));
      BOOST_TEST(xmf.find("</Xdmf>") != std::string::npos);
      BOOST_TEST(count_occurrences(xmf, "<Grid ") == snaps.size() + 1);  // + the collection
      BOOST_TEST(count_occurrences(xmf, "</Grid>") == snaps.size() + 1);
      // Relative reference by basename, XML-escaped; no directory anywhere.
      BOOST_TEST(contains(xmf, ">sod &amp; co.h5:/snapshots/000000/density</DataItem>"));
      BOOST_TEST(!contains(xmf, dir.file("")));
      BOOST_TEST(!contains(xmf, "sod & co"));
      for (std::size_t k = 0; k < snaps.size(); ++k) {
        const std::string name = "00000" + std::to_string(k);
        const std::string grid = grid_element(xmf, name);
        BOOST_TEST_REQUIRE(!grid.empty(), name);
        BOOST_TEST(xml_attribute(grid, "NumberOfElements") == std::to_string(snaps[k].n));
        const double t = std::strtod(xml_attribute(grid, "<Time Value").c_str(), nullptr);
        BOOST_TEST(bits(t) == bits(snaps[k].time));
        BOOST_TEST(contains(grid, "TopologyType=\"Polyvertex\""));
        for (const char* attr : {"velocity", "density", "internal_energy", "pressure", "mass", "id"}) {
          BOOST_TEST(contains(grid, "<Attribute Name=\"" + std::string(attr) + "\""), attr);
        }
        BOOST_TEST(count_occurrences(grid, "Center=\"Node\"") == 6u);
        const std::string geometry = xml_attribute(grid, "GeometryType");
        BOOST_TEST(geometry == (dim == 2 ? "XY" : "XYZ"));
        if (dim == 1) {
          BOOST_TEST(contains(grid, ":/xdmf/position_xyz/" + name + "<"));
        } else {
          BOOST_TEST(contains(grid, ":/snapshots/" + name + "/position<"));
        }
        BOOST_TEST(contains(grid, ":/xdmf/connectivity_" + std::to_string(snaps[k].n) + "<"));
      }

      // Every HDF5 dataset the XDMF names exists with the shape it claims.
      const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
      BOOST_TEST_REQUIRE(f >= 0);
      const std::string open_tag = "<DataItem Dimensions=\"";
      for (std::size_t pos = xmf.find(open_tag); pos != std::string::npos;
           pos = xmf.find(open_tag, pos + 1)) {
        const std::string dims = xmf.substr(pos + open_tag.size(),
                                            xmf.find('"', pos + open_tag.size()) - pos - open_tag.size());
        const std::size_t colon = xmf.find(".h5:", pos);
        const std::size_t end = xmf.find('<', colon);
        const std::string dset = xmf.substr(colon + 4, end - colon - 4);
        BOOST_TEST_CONTEXT(dset) {
          const hid_t d = H5Dopen2(f, dset.c_str(), H5P_DEFAULT);
          BOOST_TEST_REQUIRE(d >= 0);
          const hid_t space = H5Dget_space(d);
          hsize_t extent[3] = {0, 0, 0};
          const int rank = H5Sget_simple_extent_dims(space, extent, nullptr);
          std::string actual;
          for (int i = 0; i < rank; ++i) actual += (i ? " " : "") + std::to_string(extent[i]);
          BOOST_TEST(actual == dims);
          H5Sclose(space);
          H5Dclose(d);
        }
      }
      H5Fclose(f);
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
  const std::string xmf = read_text(xdmf_path_for(path));
  BOOST_TEST(count_occurrences(xmf, "GridType=\"Uniform\"") == 2u);
  BOOST_TEST(contains(xmf, "</Xdmf>"));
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

BOOST_AUTO_TEST_SUITE_END()
