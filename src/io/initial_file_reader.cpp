// The HDF5 side of [initial] file (io/initial_file_reader.hpp), on the HDF5 C API.
// Every identifier is owned by an Id, so each error path (an exception) closes what it opened.
#include "sphark/io/initial_file_reader.hpp"

#include <hdf5.h>

#include <filesystem>
#include <optional>

#include "sphark/scene.hpp"

#include "isolated_read.hpp"
#include "object_headers.hpp"
#include "quiet_hdf5.hpp"

namespace sphark::io {
namespace {

template <herr_t (*Close)(hid_t)>
class Id {
 public:
  explicit Id(hid_t id) : id_(id) {}
  ~Id() {
    if (id_ >= 0) Close(id_);
  }
  Id(const Id&) = delete;
  Id& operator=(const Id&) = delete;
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }

 private:
  hid_t id_;
};

std::string shape(const std::vector<hsize_t>& dims) {
  std::string s = "(";
  for (std::size_t i = 0; i < dims.size(); ++i) s += (i ? ", " : "") + std::to_string(dims[i]);
  return s + ")";
}

class MinimalReader {
 public:
  MinimalReader(hid_t file, std::string where) : file_(file), where_(std::move(where)) {}

  [[noreturn]] void fail(const std::string& dataset, const std::string& what) const {
    throw CaseError(where_ + ": /" + dataset + ": " + what);
  }

  // The dataset `name` at the root, or nothing if absent. Checks the type class and the shape:
  // (rows) or (rows, cols) when cols > 0; rows = 0 accepts any count (the first dataset read).
  template <class T>
  std::optional<std::vector<T>> read(const std::string& name, hid_t mem_type, H5T_class_t cls, hsize_t rows,
                                     hsize_t cols, const std::string& shape_source = {}) const {
    const htri_t exists = H5Lexists(file_, name.c_str(), H5P_DEFAULT);
    if (exists < 0) fail(name, "cannot look it up");
    if (exists == 0) return std::nullopt;
    const Id<H5Dclose> dset(H5Dopen2(file_, name.c_str(), H5P_DEFAULT));
    if (!dset.valid()) fail(name, "is not a dataset (or cannot be opened)");
    const Id<H5Tclose> type(H5Dget_type(dset.get()));
    if (!type.valid()) fail(name, "cannot read its type");
    if (H5Tget_class(type.get()) != cls)
      fail(name, cls == H5T_FLOAT ? "must hold floating-point values" : "must hold integer values");
    const Id<H5Sclose> space(H5Dget_space(dset.get()));
    const int rank = space.valid() ? H5Sget_simple_extent_ndims(space.get()) : -1;
    if (rank < 0) fail(name, "cannot read its shape");
    std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
    if (rank > 0 && H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr) < 0) fail(name, "cannot read its shape");
    const bool ok = dims.size() == (cols > 0 ? 2u : 1u) && (rows == 0 || dims[0] == rows) && (cols == 0 || dims[1] == cols);
    if (!ok) {
      const std::string n = rows == 0 ? "n" : std::to_string(rows);
      fail(name, "has shape " + shape(dims) + ", expected (" + n + (cols > 0 ? ", " + std::to_string(cols) : "") + ")" +
                     (shape_source.empty() ? "" : " (n from " + shape_source + ")"));
    }
    // The shape is the file's word (the file may be compressed, so its size bounds nothing): at
    // most 2^32 particles, what the neighbour search indexes (cell_list.hpp) — a corrupt shape
    // then asks for no terabytes and its product cannot overflow.
    constexpr hsize_t max_particles = hsize_t{1} << 32;
    if (dims[0] > max_particles)
      fail(name, "has shape " + shape(dims) + ": more than 2^32 = 4294967296 particles, more than sphark indexes");
    std::vector<T> values(dims[0] * (cols > 0 ? cols : 1));
    if (!values.empty() && H5Dread(dset.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) < 0)
      fail(name, "cannot read the values");
    return values;
  }

 private:
  hid_t file_;
  std::string where_;
};

// The root datasets of the minimal layout.
InitialParticles read_minimal(hid_t file, int dimension, const std::string& where) {
  const MinimalReader r(file, where);
  const auto D = static_cast<hsize_t>(dimension);
  InitialParticles p;
  p.group.assign(1, '/');  // not = "/": GCC 12 warns falsely (-Wrestrict, GCC bug 105329)
  // The position's second extent is the file's dimension: refuse another one by name.
  const htri_t has_position = H5Lexists(file, "position", H5P_DEFAULT);
  if (has_position <= 0)
    r.fail("position", "missing (the minimal layout has root datasets position (n x D), velocity (n x D), mass (n), "
                       "density (n) and pressure or internal_energy (n); id (n) optional)");
  {
    const Id<H5Dclose> dset(H5Dopen2(file, "position", H5P_DEFAULT));
    const Id<H5Sclose> space(dset.valid() ? H5Dget_space(dset.get()) : H5I_INVALID_HID);
    hsize_t dims[2] = {0, 0};
    if (space.valid() && H5Sget_simple_extent_ndims(space.get()) == 2 &&
        H5Sget_simple_extent_dims(space.get(), dims, nullptr) == 2 && dims[1] != D && dims[1] >= 1 && dims[1] <= 3)
      r.fail("position", "has shape " + shape({dims[0], dims[1]}) + ": the file's particles are " +
                             std::to_string(dims[1]) + "D, the case has dimension = " + std::to_string(dimension));
  }
  std::vector<double> position = *r.read<double>("position", H5T_NATIVE_DOUBLE, H5T_FLOAT, 0, D);
  const hsize_t n = position.size() / D;
  const std::string from = "/position";
  auto required = [&](const char* name, hsize_t cols) {
    auto v = r.read<double>(name, H5T_NATIVE_DOUBLE, H5T_FLOAT, n, cols, from);
    if (!v) r.fail(name, "missing (required in the minimal layout, " + std::string(cols > 0 ? "n x D" : "n") + " values)");
    return std::move(*v);
  };
  p.data.position = std::move(position);
  p.data.velocity = required("velocity", D);
  p.data.mass = required("mass", 0);
  auto optional = [&](const char* name, std::vector<double>& out, bool& has) {
    if (auto v = r.read<double>(name, H5T_NATIVE_DOUBLE, H5T_FLOAT, n, 0, from)) {
      out = std::move(*v);
      has = true;
    }
  };
  optional("density", p.data.density, p.has_density);
  optional("internal_energy", p.data.internal_energy, p.has_internal_energy);
  optional("pressure", p.data.pressure, p.has_pressure);
  if (!p.has_internal_energy && !p.has_pressure)
    r.fail("pressure", "missing: the minimal layout needs pressure or internal_energy (n values)");
  if (auto id = r.read<std::int64_t>("id", H5T_NATIVE_INT64, H5T_INTEGER, n, 0, from)) {
    p.data.id = std::move(*id);
    p.has_id = true;
  }
  return p;
}

// Snapshot K of a sphark-1 output, through the output reader (it checks every dataset's shape).
InitialParticles read_sphark(const std::string& path, long snapshot, int dimension, const std::string& where) {
  OutputFile out;
  try {
    out = read_output(path);
  } catch (const std::exception& e) {
    throw CaseError(where + ": " + e.what());
  }
  if (out.dimension != dimension)
    throw CaseError(where + ": the file's particles are " + std::to_string(out.dimension) +
                    "D (root attribute dimension), the case has dimension = " + std::to_string(dimension));
  const long count = static_cast<long>(out.snapshots.size());
  const long index = snapshot < 0 ? count + snapshot : snapshot;
  if (index < 0 || index >= count)
    throw CaseError(where + ": initial.snapshot = " + std::to_string(snapshot) + ": the file has " +
                    std::to_string(count) + " snapshots (0 .. " + std::to_string(count - 1) + ", or -1 .. -" +
                    std::to_string(count) + ")");
  InitialParticles p;
  p.sphark_format = true;
  char name[32];
  std::snprintf(name, sizeof name, "/snapshots/%06ld/", index);
  p.group = name;
  p.case_text = std::move(out.case_text);
  p.data = std::move(out.snapshots[static_cast<std::size_t>(index)]);
  p.has_density = p.has_internal_energy = p.has_pressure = p.has_id = true;
  return p;
}

}  // namespace

namespace {
InitialParticles read_here(const std::string& path, long snapshot, int dimension, const std::string& where) {
  const QuietHdf5 silence;  // quiet_hdf5.hpp: our own messages instead of HDF5's stack
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw CaseError(where + ": no such file");
#if H5_VERSION_GE(1, 12, 0)
  const htri_t is_hdf5 = H5Fis_accessible(path.c_str(), H5P_DEFAULT);
#else
  const htri_t is_hdf5 = H5Fis_hdf5(path.c_str());
#endif
  if (is_hdf5 <= 0) throw CaseError(where + ": not an HDF5 file");
  // object_headers.hpp: the attributes libhdf5 decodes without bounds, checked first.
  std::optional<std::string> problem;
  try {
    problem = detail::object_header_problem(path);
  } catch (const std::exception& e) {
    throw CaseError(where + ": " + e.what());
  }
  if (problem) throw CaseError(where + ": " + *problem + ": the file is corrupt");
  bool sphark = false;
  {
    const Id<H5Fclose> file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
    if (!file.valid()) throw CaseError(where + ": cannot open the HDF5 file");
    const htri_t has_format = H5Aexists(file.get(), "format");
    if (has_format < 0) throw CaseError(where + ": cannot read the root attributes");
    sphark = has_format > 0;
    if (!sphark) return read_minimal(file.get(), dimension, where);
  }
  return read_sphark(path, snapshot, dimension, where);
}
}  // namespace

InitialParticles read_initial_particles(const std::string& path, long snapshot, int dimension, const std::string& where) {
  // isolated_read.hpp: with isolated reads on (the command), a child reads the file first.
  return detail::read_isolated(path, where, [&] { return read_here(path, snapshot, dimension, where); },
                               [](const std::string& problem) -> void { throw CaseError(problem); });
}

}  // namespace sphark::io
