// HDF5 snapshot/diagnostics writer and reader (layout: include/sphark/io/hdf5_output.hpp).
//
// Every HDF5 call is checked; a failure becomes a std::runtime_error naming the file, the
// object and what failed, followed by the most specific message on HDF5's error stack.
// HDF5's automatic error printing is switched off while any function here runs (and
// restored afterwards, so other users of the library keep their setting).
//
// The file is created with HDF5's default (earliest) format bounds on purpose: with the
// 1.10 "latest" format the superblock records that a writer has the file open, and a
// file left by a killed writer then refuses to open until `h5clear -s` is run on it.
#include "sphark/io/hdf5_output.hpp"

#include <hdf5.h>

#include <fcntl.h>
#include <sys/stat.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <exception>
#include <filesystem>
#include <initializer_list>
#include <iostream>
#include <numeric>
#include <optional>
#include <set>
#include <stdexcept>
#include <string_view>
#include <utility>

#include "global_heap.hpp"
#include "isolated_read.hpp"
#include "object_headers.hpp"
#include "output_files.hpp"
#include "quiet_hdf5.hpp"
#include "xdmf.hpp"

namespace sphark::io {
namespace {

// ---------------------------------------------------------------------------------------
// Errors

herr_t keep_innermost_error(unsigned n, const H5E_error2_t* err, void* client) {
  // With H5E_WALK_UPWARD the first entry (n == 0) is where the error was detected, which
  // carries the useful detail (e.g. "errno = 2, error message = 'No such file ...'").
  if (n == 0 && err != nullptr && err->desc != nullptr) {
    *static_cast<std::string*>(client) = err->desc;
  }
  return 0;
}

// Returns the most specific message on the current HDF5 error stack and clears it.
std::string take_hdf5_error() {
  std::string detail;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, keep_innermost_error, &detail);
  H5Eclear2(H5E_DEFAULT);
  // Some of HDF5's texts hold a newline (after the time of a failed write): messages are one line.
  std::replace(detail.begin(), detail.end(), '\n', ' ');
  return detail;
}

// Names the file in every error message.
class Ctx {
 public:
  explicit Ctx(std::string file) : file_(std::move(file)) {}

  // A failed HDF5 call: appends HDF5's own explanation.
  [[noreturn]] void fail(std::string_view what) const {
    const std::string detail = take_hdf5_error();
    std::string msg = "sphark::io: '" + file_ + "': " + std::string(what);
    if (!detail.empty()) msg += ": " + detail;
    throw std::runtime_error(msg);
  }

  // A problem found by this code (wrong shape, missing object, ...).
  [[noreturn]] void fail_plain(std::string_view problem) const {
    H5Eclear2(H5E_DEFAULT);
    throw std::runtime_error("sphark::io: '" + file_ + "': " + std::string(problem));
  }

  hid_t check_id(hid_t id, std::string_view what) const {
    if (id < 0) fail(what);
    return id;
  }
  void check(herr_t status, std::string_view what) const {
    if (status < 0) fail(what);
  }

  const std::string& file() const { return file_; }

  // Before libhdf5 opens the file: its objects' attribute messages, which libhdf5 decodes
  // without bounds (object_headers.hpp), sized from the file's bytes; an unsound one refuses it.
  void check_object_headers() const {
    std::optional<std::string> problem;
    try {
      problem = detail::object_header_problem(file_);
    } catch (const std::exception& e) {
      fail_plain(e.what());
    }
    if (problem) fail_plain(*problem + ": the file is corrupt");
  }

  // Before the first variable-length string is read from the file (read_string_attribute):
  // its global heap is checked once, and a corrupt one refused naming `what` was to be read.
  void check_global_heap(std::string_view what) const {
    if (global_heap_checked_) return;
    std::optional<std::string> problem;
    try {
      problem = detail::global_heap_problem(file_);
    } catch (const std::exception& e) {
      fail_plain(std::string(what) + ": " + e.what());
    }
    if (problem) fail_plain(std::string(what) + " (a variable-length string, as older sphark wrote) is not read: " + *problem);
    global_heap_checked_ = true;
  }

 private:
  std::string file_;
  mutable bool global_heap_checked_ = false;
};

// Owns one HDF5 identifier.
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  Handle(const Ctx& ctx, hid_t id, Closer closer, std::string_view what)
      : id_(ctx.check_id(id, what)), closer_(closer) {}
  Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)), closer_(o.closer_) {}
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, H5I_INVALID_HID);
      closer_ = o.closer_;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() { reset(); }

  hid_t get() const { return id_; }
  explicit operator bool() const { return id_ >= 0; }

  // Closes, ignoring failure (for destructors and error paths).
  void reset() noexcept {
    if (id_ >= 0 && closer_ != nullptr) closer_(id_);
    id_ = H5I_INVALID_HID;
  }
  // Closes and reports the result.
  herr_t close() noexcept {
    herr_t status = 0;
    if (id_ >= 0 && closer_ != nullptr) status = closer_(id_);
    id_ = H5I_INVALID_HID;
    return status;
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
  Closer closer_ = nullptr;
};

std::string shape_text(const std::vector<hsize_t>& dims) {
  std::string s = "(";
  for (std::size_t i = 0; i < dims.size(); ++i) {
    if (i != 0) s += ", ";
    s += std::to_string(dims[i]);
  }
  return s + ")";
}

// ---------------------------------------------------------------------------------------
// Writing helpers

Handle scalar_space(const Ctx& ctx) {
  return Handle(ctx, H5Screate(H5S_SCALAR), H5Sclose, "cannot create a scalar dataspace");
}

// A string type: fixed-length of `size` bytes (padded with NULs), or variable-length.
Handle string_type(const Ctx& ctx, std::size_t size, H5T_cset_t cset) {
  const std::string_view what = "cannot create a string datatype";
  Handle type(ctx, H5Tcopy(H5T_C_S1), H5Tclose, what);
  ctx.check(H5Tset_size(type.get(), size), what);
  if (size != H5T_VARIABLE) ctx.check(H5Tset_strpad(type.get(), H5T_STR_NULLPAD), what);
  ctx.check(H5Tset_cset(type.get(), cset), what);
  return type;
}

void write_numeric_attribute(const Ctx& ctx, hid_t loc, std::string_view where, const char* name,
                             hid_t file_type, hid_t mem_type, const void* value) {
  const std::string what = "cannot write attribute '" + std::string(name) + "' of '" +
                           std::string(where) + "'";
  Handle space = scalar_space(ctx);
  Handle attr(ctx, H5Acreate2(loc, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose, what);
  ctx.check(H5Awrite(attr.get(), mem_type, value), what);
  ctx.check(attr.close(), what);
}

// The longest string stored as a fixed-length attribute. The file uses HDF5's earliest format
// (see the top of this file), where an attribute lives in its object header and one header
// message holds at most 64 KiB; 60 KiB leaves room for the message's name, type and space.
constexpr std::size_t fixed_string_limit = 60 * 1024;

// Fixed-length (issue 15, tests/fuzz/findings/README.md): a variable-length string's
// bytes live in the file's global heap, and libhdf5 1.10 loops forever parsing a global heap
// collection with an empty free-space entry — a corrupt file could hang a restart. A fixed-
// length string is stored in the attribute itself: no global heap in the file at all. h5py
// reads such an attribute as bytes (`.decode()` gives the str). A text longer than the object
// header allows (a case of more than 60 KiB; those of cases/ have a few KiB) is still written
// variable-length rather than refused: the reader checks the global heap before it reads one
// (Ctx::check_global_heap), so such a file is as safe to read as an older sphark's.
void write_string_attribute(const Ctx& ctx, hid_t loc, std::string_view where, const char* name,
                            const std::string& value) {
  const std::string what = "cannot write attribute '" + std::string(name) + "' of '" +
                           std::string(where) + "'";
  const bool fixed = value.size() <= fixed_string_limit;
  // ASCII when it is (the format name, most case texts), so that an older sphark, whose reader
  // asks for ASCII and HDF5 converts no fixed-length string between character sets, still reads
  // the file; UTF-8 otherwise, and for the variable-length type as before.
  const bool ascii = fixed && std::all_of(value.begin(), value.end(), [](char c) { return static_cast<unsigned char>(c) < 0x80; });
  // HDF5 has no zero-sized type: an empty string is one NUL byte.
  Handle type = string_type(ctx, fixed ? std::max<std::size_t>(value.size(), 1) : H5T_VARIABLE,
                            ascii ? H5T_CSET_ASCII : H5T_CSET_UTF8);
  Handle space = scalar_space(ctx);
  Handle attr(ctx, H5Acreate2(loc, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose, what);
  const char* text = value.c_str();  // NUL-terminated: the one byte of an empty string
  ctx.check(H5Awrite(attr.get(), type.get(), fixed ? static_cast<const void*>(text) : &text), what);
  ctx.check(attr.close(), what);
}

// ---------------------------------------------------------------------------------------
// Reading helpers

// H5Lexists on a path whose intermediate groups may be missing (H5Lexists fails then).
bool path_exists(const Ctx& ctx, hid_t file, const std::string& path) {
  std::size_t pos = 0;
  while (pos != std::string::npos) {
    pos = path.find('/', pos + 1);
    const std::string prefix = path.substr(0, pos);
    const htri_t exists = H5Lexists(file, prefix.c_str(), H5P_DEFAULT);
    if (exists < 0) ctx.fail("cannot look up '" + prefix + "'");
    if (exists == 0) return false;
  }
  return true;
}

Handle open_group(const Ctx& ctx, hid_t file, const std::string& path) {
  if (!path_exists(ctx, file, path)) ctx.fail_plain("missing group '" + path + "'");
  return Handle(ctx, H5Gopen2(file, path.c_str(), H5P_DEFAULT), H5Gclose,
                "cannot open group '" + path + "'");
}

Handle open_attribute(const Ctx& ctx, hid_t loc, std::string_view where, const char* name) {
  const htri_t exists = H5Aexists(loc, name);
  if (exists < 0) {
    ctx.fail("cannot look up attribute '" + std::string(name) + "' of '" + std::string(where) + "'");
  }
  if (exists == 0) {
    ctx.fail_plain("missing attribute '" + std::string(name) + "' of '" + std::string(where) + "'");
  }
  Handle attr(ctx, H5Aopen(loc, name, H5P_DEFAULT), H5Aclose,
              "cannot open attribute '" + std::string(name) + "' of '" + std::string(where) + "'");
  Handle space(ctx, H5Aget_space(attr.get()), H5Sclose, "cannot query attribute");
  if (H5Sget_simple_extent_npoints(space.get()) != 1) {
    ctx.fail_plain("attribute '" + std::string(name) + "' of '" + std::string(where) +
                   "' is not a single value");
  }
  return attr;
}

H5T_class_t type_class(const Ctx& ctx, hid_t type_owner_type) {
  const H5T_class_t c = H5Tget_class(type_owner_type);
  if (c == H5T_NO_CLASS) ctx.fail("cannot query a datatype");
  return c;
}

template <class T>
T read_numeric_attribute(const Ctx& ctx, hid_t loc, std::string_view where, const char* name,
                         hid_t mem_type, H5T_class_t expected_class) {
  Handle attr = open_attribute(ctx, loc, where, name);
  Handle type(ctx, H5Aget_type(attr.get()), H5Tclose, "cannot query attribute type");
  if (type_class(ctx, type.get()) != expected_class) {
    ctx.fail_plain("attribute '" + std::string(name) + "' of '" + std::string(where) +
                   "' has the wrong type (expected " +
                   (expected_class == H5T_FLOAT ? "a floating-point" : "an integer") + " value)");
  }
  T value{};
  ctx.check(H5Aread(attr.get(), mem_type, &value),
            "cannot read attribute '" + std::string(name) + "' of '" + std::string(where) + "'");
  return value;
}

std::string read_string_attribute(const Ctx& ctx, hid_t loc, std::string_view where,
                                  const char* name) {
  const std::string what =
      "cannot read attribute '" + std::string(name) + "' of '" + std::string(where) + "'";
  Handle attr = open_attribute(ctx, loc, where, name);
  Handle file_type(ctx, H5Aget_type(attr.get()), H5Tclose, what);
  if (type_class(ctx, file_type.get()) != H5T_STRING) {
    ctx.fail_plain("attribute '" + std::string(name) + "' of '" + std::string(where) +
                   "' is not a string");
  }
  const htri_t variable = H5Tis_variable_str(file_type.get());
  if (variable < 0) ctx.fail(what);
  Handle mem_type(ctx, H5Tcopy(H5T_C_S1), H5Tclose, what);
  if (variable > 0) {
    // Files of sphark before issue 15 hold their strings variable-length, in the global heap,
    // where a corrupt collection makes libhdf5 loop forever (write_string_attribute). They are
    // read after a check of the heap rather than refused: refusing would end the restart of
    // every output written so far, and the check costs one pass over the file for those files
    // only (this reader reads all of it anyway) and nothing for files written now. Reading the
    // string last would not help — `case` is needed by every restart — and a read cannot be
    // bounded in time from inside the process: libhdf5 cannot be interrupted in a call.
    ctx.check_global_heap("attribute '" + std::string(name) + "' of '" + std::string(where) + "'");
    ctx.check(H5Tset_size(mem_type.get(), H5T_VARIABLE), what);
    ctx.check(H5Tset_cset(mem_type.get(), H5Tget_cset(file_type.get())), what);
    char* text = nullptr;
    ctx.check(H5Aread(attr.get(), mem_type.get(), &text), what);
    std::string value = text != nullptr ? std::string(text) : std::string();
    Handle space(ctx, H5Aget_space(attr.get()), H5Sclose, what);
#if H5_VERSION_GE(1, 12, 0)
    H5Treclaim(mem_type.get(), space.get(), H5P_DEFAULT, &text);
#else
    H5Dvlen_reclaim(mem_type.get(), space.get(), H5P_DEFAULT, &text);
#endif
    return value;
  }
  const std::size_t size = H5Tget_size(file_type.get());
  if (size == 0) ctx.fail(what);
  // The size is the file's word: a corrupt one must not become a huge allocation here.
  constexpr std::size_t max_size = 16 << 20;
  if (size > max_size) {
    ctx.fail_plain("attribute '" + std::string(name) + "' of '" + std::string(where) + "' is a string of " +
                   std::to_string(size) + " bytes, more than the " + std::to_string(max_size >> 20) +
                   " MiB sphark reads");
  }
  ctx.check(H5Tset_size(mem_type.get(), size), what);
  ctx.check(H5Tset_strpad(mem_type.get(), H5T_STR_NULLPAD), what);
  // HDF5 converts no string between character sets (ASCII and UTF-8): read in the file's.
  ctx.check(H5Tset_cset(mem_type.get(), H5Tget_cset(file_type.get())), what);
  std::string buffer(size, '\0');
  ctx.check(H5Aread(attr.get(), mem_type.get(), buffer.data()), what);
  buffer.resize(std::strlen(buffer.c_str()));
  return buffer;
}

constexpr hsize_t any_extent = static_cast<hsize_t>(-1);

// Reads a whole dataset after checking its rank, extents (any_extent: not checked) and
// type class; returns its extents through `dims_out` when given.
template <class T>
std::vector<T> read_array(const Ctx& ctx, hid_t file, const std::string& path, hid_t mem_type,
                          H5T_class_t expected_class, std::initializer_list<hsize_t> expected,
                          std::vector<hsize_t>* dims_out = nullptr) {
  if (!path_exists(ctx, file, path)) ctx.fail_plain("missing dataset '" + path + "'");
  const std::string what = "cannot read dataset '" + path + "'";
  Handle dset(ctx, H5Dopen2(file, path.c_str(), H5P_DEFAULT), H5Dclose,
              "cannot open dataset '" + path + "'");
  Handle type(ctx, H5Dget_type(dset.get()), H5Tclose, what);
  if (type_class(ctx, type.get()) != expected_class) {
    ctx.fail_plain("dataset '" + path + "' has the wrong type (expected " +
                   (expected_class == H5T_FLOAT ? "floating-point" : "integer") + " values)");
  }
  Handle space(ctx, H5Dget_space(dset.get()), H5Sclose, what);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) ctx.fail(what);
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  if (rank > 0) ctx.check(H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr), what);

  bool matches = dims.size() == expected.size();
  if (matches) {
    std::size_t i = 0;
    for (const hsize_t e : expected) {
      if (e != any_extent && dims[i] != e) matches = false;
      ++i;
    }
  }
  if (!matches) {
    std::vector<hsize_t> want(expected);
    std::string want_text = "(";
    for (std::size_t i = 0; i < want.size(); ++i) {
      if (i != 0) want_text += ", ";
      want_text += want[i] == any_extent ? std::string("*") : std::to_string(want[i]);
    }
    want_text += ")";
    ctx.fail_plain("dataset '" + path + "' has shape " + shape_text(dims) + ", expected " +
                   want_text);
  }

  // The shape is the file's word: a buffer is sized from it only when its values fit in the
  // file. sphark writes neither compressed nor sparse datasets, so more values than the file's
  // bytes hold means a corrupt file, not one to allocate terabytes for (fuzz_h5); the check
  // also keeps the product of the extents from overflowing.
  std::error_code ec;
  const std::uintmax_t file_bytes = std::filesystem::file_size(ctx.file(), ec);
  const std::uint64_t max_count = ec ? 0 : file_bytes / sizeof(T);
  std::uint64_t count = 1;
  bool fits = true;
  for (const hsize_t d : dims) {
    if (d == 0) {
      count = 0;
      break;
    }
    if (count > max_count / d) fits = false;
    if (fits) count *= d;
  }
  if (!fits) {
    ctx.fail_plain("dataset '" + path + "' has shape " + shape_text(dims) + ", more " + std::to_string(sizeof(T)) +
                   "-byte values than the file's " + std::to_string(file_bytes) + " bytes can hold");
  }
  std::vector<T> values(static_cast<std::size_t>(count));
  if (count > 0) {
    ctx.check(H5Dread(dset.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), what);
  }
  if (dims_out != nullptr) *dims_out = std::move(dims);
  return values;
}

// Names of the links in group `where`, in HDF5's name order.
std::vector<std::string> link_names(const Ctx& ctx, hid_t group, const std::string& where) {
  H5G_info_t info{};
  ctx.check(H5Gget_info(group, &info), "cannot list group '" + where + "'");
  std::vector<std::string> names;
  names.reserve(static_cast<std::size_t>(info.nlinks));
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    const ssize_t len =
        H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
    if (len < 0) ctx.fail("cannot list group '" + where + "'");
    std::string name(static_cast<std::size_t>(len) + 1, '\0');
    if (H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, i, name.data(), name.size(),
                           H5P_DEFAULT) < 0) {
      ctx.fail("cannot list group '" + where + "'");
    }
    name.resize(static_cast<std::size_t>(len));
    names.push_back(std::move(name));
  }
  return names;
}

// Names of the links in a group, in numeric order of the (all-digit) snapshot names.
std::vector<std::string> snapshot_names(const Ctx& ctx, hid_t group) {
  std::vector<std::string> names;
  for (std::string& name : link_names(ctx, group, "/snapshots")) {
    const bool digits = !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
      return c >= '0' && c <= '9';
    });
    if (!digits) ctx.fail_plain("unexpected object '/snapshots/" + name + "'");
    names.push_back(std::move(name));
  }
  // Numeric order: shorter digit strings first (names have >= 6 digits, 7 past 999999).
  std::sort(names.begin(), names.end(), [](const std::string& a, const std::string& b) {
    return a.size() != b.size() ? a.size() < b.size() : a < b;
  });
  return names;
}

// The group `boundary` of a snapshot (BoundarySnapshot), D the file's dimension.
BoundarySnapshot read_boundary_group(const Ctx& ctx, hid_t f, const std::string& group, hsize_t D) {
  BoundarySnapshot b;
  {
    Handle g = open_group(ctx, f, group);
    b.next_id = read_numeric_attribute<std::int64_t>(ctx, g.get(), group, "next_id", H5T_NATIVE_INT64, H5T_INTEGER);
  }
  std::vector<hsize_t> dims;
  const auto real = [&](const char* name, std::initializer_list<hsize_t> shape) {
    return read_array<double>(ctx, f, group + "/" + name, H5T_NATIVE_DOUBLE, H5T_FLOAT, shape);
  };
  const auto int64 = [&](const char* name, hsize_t k) {
    return read_array<std::int64_t>(ctx, f, group + "/" + name, H5T_NATIVE_INT64, H5T_INTEGER, {k});
  };
  b.id = read_array<std::int64_t>(ctx, f, group + "/id", H5T_NATIVE_INT64, H5T_INTEGER, {any_extent}, &dims);
  const hsize_t m = dims[0];
  b.index = int64("index", m);
  b.position = real("position", {m, D});
  b.velocity = real("velocity", {m, D});
  b.density = real("density", {m});
  b.internal_energy = real("internal_energy", {m});
  b.mass = real("mass", {m});
  b.kind = read_array<std::int32_t>(ctx, f, group + "/kind", H5T_NATIVE_INT32, H5T_INTEGER, {m});
  b.owner = read_array<std::int32_t>(ctx, f, group + "/owner", H5T_NATIVE_INT32, H5T_INTEGER, {m});
  b.wall_id = read_array<std::int64_t>(ctx, f, group + "/wall_id", H5T_NATIVE_INT64, H5T_INTEGER, {any_extent}, &dims);
  const hsize_t w = dims[0];
  b.wall_density = real("wall_density", {w});
  b.wall_internal_energy = real("wall_internal_energy", {w});
  b.unwrapped_index =
      read_array<std::int64_t>(ctx, f, group + "/unwrapped_index", H5T_NATIVE_INT64, H5T_INTEGER, {any_extent}, &dims);
  b.unwrapped_position = real("unwrapped_position", {dims[0], D});
  const std::string sides = group + "/sides";
  Handle sg = open_group(ctx, f, sides);
  for (const std::string& name : link_names(ctx, sg.get(), sides)) {
    BoundarySnapshot::Side side;
    side.name = name;
    const std::string where = sides + "/" + name;
    Handle g = open_group(ctx, f, where);
    side.kind = read_string_attribute(ctx, g.get(), where, "kind");
    side.axis = read_numeric_attribute<int>(ctx, g.get(), where, "axis", H5T_NATIVE_INT, H5T_INTEGER);
    side.side = read_numeric_attribute<int>(ctx, g.get(), where, "side", H5T_NATIVE_INT, H5T_INTEGER);
    // Every other attribute is a saved value (a double).
    std::vector<std::string> attrs;
    const auto collect = [](hid_t, const char* attr_name, const H5A_info_t*, void* out) -> herr_t {
      static_cast<std::vector<std::string>*>(out)->emplace_back(attr_name);
      return 0;
    };
    hsize_t at = 0;
    ctx.check(H5Aiterate2(g.get(), H5_INDEX_NAME, H5_ITER_INC, &at, collect, &attrs),
              "cannot list the attributes of '" + where + "'");
    for (const std::string& attr : attrs) {
      if (attr == "kind" || attr == "axis" || attr == "side") continue;
      side.values.emplace_back(attr, read_numeric_attribute<double>(ctx, g.get(), where, attr.c_str(),
                                                                    H5T_NATIVE_DOUBLE, H5T_FLOAT));
    }
    b.sides.push_back(std::move(side));
  }
  // The system's boundary order: axis, then side.
  std::sort(b.sides.begin(), b.sides.end(),
            [](const auto& p, const auto& q) { return 2 * p.axis + p.side < 2 * q.axis + q.side; });
  return b;
}

// ---------------------------------------------------------------------------------------
// Diagnostics series

enum Series : std::size_t { kTime, kDt, kStep, kRhsEvals, kMass, kEnergy, kMomentum, kSeriesCount };

struct SeriesSpec {
  const char* name;
  bool integer;
  bool per_dimension;  // k x D instead of k
};

constexpr SeriesSpec series_spec[kSeriesCount] = {
    {"time", false, false}, {"dt", false, false},     {"step", true, false},
    {"rhs_evals", true, false}, {"mass", false, false}, {"energy", false, false},
    {"momentum", false, true},
};

constexpr hsize_t diagnostics_chunk_rows = 512;

std::string series_path(std::size_t s) { return std::string("/diagnostics/") + series_spec[s].name; }

}  // namespace

// =======================================================================================
// SnapshotWriter

// The rows of a dataset that this rank writes: `local` of them from row `offset`, of `total`
// in the file (every rank's, concatenated in rank order; one rank: all of them).
struct Rows {
  hsize_t local = 0, offset = 0, total = 0;
};

struct SnapshotWriter::Impl {
  Impl(const std::string& p, int d, const parallel::Communicator& c)
      : comm(c),
        ctx(p),
        path(p),
        xmf_path(xdmf_path_for(p)),
        h5_basename(std::filesystem::path(p).filename().string()),
        tmp_path(detail::temporary_path_for(p)),
        dim(d) {}

  // More than one rank: the file is every rank's, written collectively with parallel HDF5
  // (MPI-IO); the files beside it (lock, .xmf, renames, disk space) are rank 0's.
  parallel::Communicator comm;
  Ctx ctx;
  std::string path, xmf_path, h5_basename;
  // The file is written as tmp_path until its first snapshot is complete (or flush/close),
  // then renamed to path: an existing output is replaced only by a file with a snapshot.
  std::string tmp_path;
  int dim;
  bool overwrite = false;
  bool committed = false;  // tmp_path renamed to path
  bool io_failed = false;  // an HDF5 write failed: its state is unknown, nothing more is written
  // Exceptions in flight at construction: the destructor tells unwinding from a normal end.
  int uncaught = std::uncaught_exceptions();
  std::uint64_t last_growth = 0;  // bytes the last snapshot added to the file
  // Declared before the file: released after it is closed and the temporary removed.
  detail::OutputLock lock;
  detail::Fd space_fd;  // the file, opened again by this code to reserve disk space
  Handle file;
  Handle ocpl;  // object creation properties shared by groups and datasets
  Handle xfer;  // data transfer properties: collective MPI-IO on several ranks
  Handle series[kSeriesCount];
  hsize_t diagnostics_rows = 0;
  std::vector<DiagnosticsRow> pending;
  std::set<std::size_t> connectivity_sizes;  // n for which /xdmf/connectivity_<n> exists
  std::size_t snapshots = 0;
  std::string xdmf_grids;  // rendered <Grid> elements, one per snapshot
  bool open = false;

  hid_t f() const { return file.get(); }
  bool collective() const { return comm.size() > 1; }
  hid_t dxpl() const { return xfer ? xfer.get() : H5P_DEFAULT; }

  // A problem found on some ranks only, made every rank's: the text of the lowest rank that
  // has one ("" when none has). Collective on several ranks, before any HDF5 call that is.
  std::string agree(std::string problem) const {
    if (!collective()) return problem;
    const double first = comm.min(problem.empty() ? double(comm.size()) : double(comm.rank()));
    if (first >= double(comm.size())) return {};
    comm.broadcast(problem, static_cast<int>(first));
    return problem;
  }

  // Work on the files beside the HDF5 file (rank 0's), its failure every rank's (thrown as
  // std::runtime_error with rank 0's message).
  template <class F>
  void on_root(F&& work) const {
    std::string error;
    if (comm.is_root()) {
      try {
        work();
      } catch (const std::exception& e) {
        error = e.what();
        if (!collective()) throw;
      }
    }
    error = agree(error);
    if (!error.empty()) throw std::runtime_error(error);
  }

  // Each rank's counts (as many on every rank) as its rows of datasets that hold every rank's.
  // One collective on several ranks.
  std::vector<Rows> rows_of(std::initializer_list<std::size_t> local) const {
    const std::size_t k = local.size();
    std::vector<Rows> rows;
    for (const std::size_t n : local) rows.push_back({n, 0, n});
    if (!collective()) return rows;
    const auto P = static_cast<std::size_t>(comm.size()), r = static_cast<std::size_t>(comm.rank());
    std::vector<double> table(k * P, 0.0);  // row q: rank q's counts; one nonzero term per sum, exact
    for (std::size_t i = 0; i < k; ++i) table[r * k + i] = double(rows[i].local);
    comm.sum(table);
    for (std::size_t i = 0; i < k; ++i) {
      rows[i].offset = rows[i].total = 0;
      for (std::size_t q = 0; q < P; ++q) {
        const auto c = static_cast<hsize_t>(table[q * k + i]);
        if (q < r) rows[i].offset += c;
        rows[i].total += c;
      }
    }
    return rows;
  }

  Handle object_properties(hid_t cls) const {
    Handle plist(ctx, H5Pcreate(cls), H5Pclose, "cannot create a property list");
    // No modification times in object headers: identical runs give identical files.
    ctx.check(H5Pset_obj_track_times(plist.get(), 0), "cannot set object properties");
    return plist;
  }

  void create_group(const std::string& group_path) const {
    Handle gcpl = object_properties(H5P_GROUP_CREATE);
    Handle g(ctx, H5Gcreate2(f(), group_path.c_str(), H5P_DEFAULT, gcpl.get(), H5P_DEFAULT),
             H5Gclose, "cannot create group '" + group_path + "'");
    ctx.check(g.close(), "cannot close group '" + group_path + "'");
  }

  // Writes this rank's `rows` (cols values each; cols 0: a 1-D dataset) of dataset `dset`,
  // whose file dataspace is `file_space`, from `data`. Collective on several ranks, where a
  // rank without rows selects none.
  void write_rows(hid_t dset, hid_t mem_type, hid_t file_space, Rows rows, hsize_t cols, const void* data,
                  const std::string& what) const {
    const int rank = cols == 0 ? 1 : 2;
    const hsize_t start[2] = {rows.offset, 0}, count[2] = {rows.local, cols}, one[2] = {1, cols};
    Handle mem_space(ctx, H5Screate_simple(rank, rows.local > 0 ? count : one, nullptr), H5Sclose, what);
    static const double nothing[3] = {};  // the buffer of a rank without rows (HDF5 wants one)
    if (rows.local > 0) {
      ctx.check(H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start, nullptr, count, nullptr), what);
    } else {
      ctx.check(H5Sselect_none(file_space), what);
      ctx.check(H5Sselect_none(mem_space.get()), what);
      data = nothing;
    }
    ctx.check(H5Dwrite(dset, mem_type, mem_space.get(), file_space, dxpl(), data), what);
  }

  // Creates a contiguous dataset of rows.total rows (cols values each; cols 0: 1-D) and writes
  // this rank's rows into it.
  void write_dataset(const std::string& dset_path, hid_t file_type, hid_t mem_type, Rows rows, hsize_t cols,
                     const void* data) const {
    const std::string what = "cannot write dataset '" + dset_path + "'";
    const hsize_t dims[2] = {rows.total, cols};
    Handle space(ctx, H5Screate_simple(cols == 0 ? 1 : 2, dims, nullptr), H5Sclose, what);
    Handle dset(ctx,
                H5Dcreate2(f(), dset_path.c_str(), file_type, space.get(), H5P_DEFAULT,
                           ocpl.get(), H5P_DEFAULT),
                H5Dclose, "cannot create dataset '" + dset_path + "'");
    if (rows.total > 0) {
      if (collective()) write_rows(dset.get(), mem_type, space.get(), rows, cols, data, what);
      else ctx.check(H5Dwrite(dset.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), what);
    }
    ctx.check(dset.close(), what);
  }

  void create_layout(double gamma, const std::string& case_text) {
    ocpl = object_properties(H5P_DATASET_CREATE);

    write_string_attribute(ctx, f(), "/", "format", output_format_name);
    write_numeric_attribute(ctx, f(), "/", "dimension", H5T_STD_I32LE, H5T_NATIVE_INT, &dim);
    write_numeric_attribute(ctx, f(), "/", "gamma", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &gamma);
    write_string_attribute(ctx, f(), "/", "case", case_text);

    create_group("/snapshots");
    create_group("/diagnostics");
    create_group(detail::xdmf_group_path);
    {
      Handle g(ctx, H5Gopen2(f(), detail::xdmf_group_path, H5P_DEFAULT), H5Gclose,
               "cannot open group '/xdmf'");
      write_string_attribute(
          ctx, g.get(), detail::xdmf_group_path, "description",
          "Helper datasets referenced only by the XDMF (.xmf) file next to this one; "
          "not part of the particle data.");
    }
    if (dim == 1) create_group(detail::xdmf_padded_position_group_path);

    // Diagnostics: chunked, extendible along the first axis.
    for (std::size_t s = 0; s < kSeriesCount; ++s) {
      const std::string p = series_path(s);
      const int rank = series_spec[s].per_dimension ? 2 : 1;
      const hsize_t cols = static_cast<hsize_t>(dim);
      const hsize_t dims[2] = {0, cols};
      const hsize_t maxdims[2] = {H5S_UNLIMITED, cols};
      const hsize_t chunk[2] = {diagnostics_chunk_rows, cols};
      Handle space(ctx, H5Screate_simple(rank, dims, maxdims), H5Sclose,
                   "cannot create dataset '" + p + "'");
      Handle dcpl = object_properties(H5P_DATASET_CREATE);
      ctx.check(H5Pset_chunk(dcpl.get(), rank, chunk), "cannot create dataset '" + p + "'");
      const hid_t file_type = series_spec[s].integer ? H5T_STD_I64LE : H5T_IEEE_F64LE;
      series[s] = Handle(ctx,
                         H5Dcreate2(f(), p.c_str(), file_type, space.get(), H5P_DEFAULT,
                                    dcpl.get(), H5P_DEFAULT),
                         H5Dclose, "cannot create dataset '" + p + "'");
    }
  }

  void flush_file() const {
    ctx.check(H5Fflush(f(), H5F_SCOPE_GLOBAL), "cannot flush the file");
  }

  // Appends k rows (cols values each) to series s; on several ranks rank 0's rows (the others
  // write none: every rank's are the same).
  void append_series(std::size_t s, hid_t mem_type, hsize_t k, const void* data) const {
    const std::string what = "cannot append to dataset '" + series_path(s) + "'";
    const hsize_t cols = series_spec[s].per_dimension ? static_cast<hsize_t>(dim) : 0;
    const hsize_t new_dims[2] = {diagnostics_rows + k, static_cast<hsize_t>(dim)};
    const hid_t dset = series[s].get();
    ctx.check(H5Dset_extent(dset, new_dims), what);
    Handle file_space(ctx, H5Dget_space(dset), H5Sclose, what);
    write_rows(dset, mem_type, file_space.get(), {comm.is_root() ? k : 0, diagnostics_rows, diagnostics_rows + k},
               cols, data, what);
  }

  void write_pending_diagnostics() {
    std::size_t k = pending.size();
    if (collective()) {  // rank 0's rows (every rank's are the same: sums over the ranks)
      std::vector<double> rows{double(k)};
      comm.broadcast(rows);
      k = static_cast<std::size_t>(rows[0]);
      pending.resize(k);
    }
    if (k == 0) return;
    const auto rows = static_cast<hsize_t>(k);
    std::vector<double> real(k);
    std::vector<std::int64_t> integer(k);
    const auto put_real = [&](std::size_t s, double DiagnosticsRow::*member) {
      for (std::size_t i = 0; i < k; ++i) real[i] = pending[i].*member;
      append_series(s, H5T_NATIVE_DOUBLE, rows, real.data());
    };
    const auto put_integer = [&](std::size_t s, std::int64_t DiagnosticsRow::*member) {
      for (std::size_t i = 0; i < k; ++i) integer[i] = pending[i].*member;
      append_series(s, H5T_NATIVE_INT64, rows, integer.data());
    };
    put_real(kTime, &DiagnosticsRow::time);
    put_real(kDt, &DiagnosticsRow::dt);
    put_integer(kStep, &DiagnosticsRow::step);
    put_integer(kRhsEvals, &DiagnosticsRow::rhs_evals);
    put_real(kMass, &DiagnosticsRow::mass);
    put_real(kEnergy, &DiagnosticsRow::energy);
    const auto d = static_cast<std::size_t>(dim);
    std::vector<double> momentum(k * d);
    for (std::size_t i = 0; i < k; ++i) {
      for (std::size_t c = 0; c < d; ++c) momentum[i * d + c] = pending[i].momentum[c];
    }
    append_series(kMomentum, H5T_NATIVE_DOUBLE, rows, momentum.data());
    // The extents are recomputed from diagnostics_rows, so a retry after a failure part
    // way through rewrites the same rows rather than misaligning the series.
    diagnostics_rows += rows;
    pending.clear();
  }

  // 0 … n−1; on several ranks each writes an equal share.
  void ensure_connectivity(std::size_t n) {
    if (connectivity_sizes.count(n) != 0) return;
    const auto P = static_cast<std::size_t>(comm.size()), r = static_cast<std::size_t>(comm.rank());
    const std::size_t first = n * r / P, last = n * (r + 1) / P;
    std::vector<std::int64_t> index(last - first);
    std::iota(index.begin(), index.end(), static_cast<std::int64_t>(first));
    write_dataset(detail::connectivity_dataset_path(n), H5T_STD_I64LE, H5T_NATIVE_INT64, {last - first, first, n}, 0,
                  index.data());
    connectivity_sizes.insert(n);
  }

  // Snapshot `index`: this rank's rows of every dataset (`gas`: of the particle datasets).
  void write_snapshot_objects(const SnapshotData& s, std::size_t index, Rows gas, Rows h, Rows alpha) {
    const std::string group = detail::snapshot_group_path(index);
    create_group(group);
    {
      Handle g(ctx, H5Gopen2(f(), group.c_str(), H5P_DEFAULT), H5Gclose,
               "cannot open group '" + group + "'");
      write_numeric_attribute(ctx, g.get(), group, "time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE,
                              &s.time);
      write_numeric_attribute(ctx, g.get(), group, "step", H5T_STD_I64LE, H5T_NATIVE_INT64,
                              &s.step);
    }
    const auto d = static_cast<hsize_t>(dim);
    const auto real = [&](const char* name, Rows rows, hsize_t cols, std::span<const double> v) {
      write_dataset(group + "/" + name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, rows, cols, v.data());
    };
    real("position", gas, d, s.position);
    real("velocity", gas, d, s.velocity);
    real("density", gas, 0, s.density);
    real("internal_energy", gas, 0, s.internal_energy);
    real("pressure", gas, 0, s.pressure);
    real("mass", gas, 0, s.mass);
    write_dataset(group + "/id", H5T_STD_I64LE, H5T_NATIVE_INT64, gas, 0, s.id.data());
    if (h.total > 0) real("smoothing_length", h, 0, s.smoothing_length);
    if (alpha.total > 0) real("alpha", alpha, 0, s.alpha);
    if (s.boundary != nullptr) write_boundary_group(group + "/boundary", *s.boundary);

    if (dim == 1) {  // see src/io/xdmf.cpp: 1-D geometry needs explicit y = z = 0
      std::vector<double> xyz(3 * s.n, 0.0);
      for (std::size_t i = 0; i < s.n; ++i) xyz[3 * i] = s.position[i];
      write_dataset(detail::padded_position_dataset_path(index), H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, gas, 3,
                    xyz.data());
    }
    ensure_connectivity(gas.total);
  }

  // The group `boundary` of a snapshot (BoundarySnapshot); inside the snapshot's group, so it
  // goes (and is unlinked on failure) with it.
  void write_boundary_group(const std::string& group, const BoundarySnapshot& b) const {
    create_group(group);
    {
      Handle g(ctx, H5Gopen2(f(), group.c_str(), H5P_DEFAULT), H5Gclose, "cannot open group '" + group + "'");
      write_numeric_attribute(ctx, g.get(), group, "next_id", H5T_STD_I64LE, H5T_NATIVE_INT64, &b.next_id);
    }
    const std::vector<Rows> rows = rows_of({b.id.size(), b.wall_id.size(), b.unwrapped_index.size()});
    const Rows m = rows[0], w = rows[1], u = rows[2];
    const auto d = static_cast<hsize_t>(dim);
    const auto real = [&](const char* name, Rows r, hsize_t cols, const std::vector<double>& v) {
      write_dataset(group + "/" + name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, r, cols, v.data());
    };
    const auto int64 = [&](const char* name, Rows r, const std::vector<std::int64_t>& v) {
      write_dataset(group + "/" + name, H5T_STD_I64LE, H5T_NATIVE_INT64, r, 0, v.data());
    };
    int64("index", m, b.index);
    real("position", m, d, b.position);
    real("velocity", m, d, b.velocity);
    real("density", m, 0, b.density);
    real("internal_energy", m, 0, b.internal_energy);
    real("mass", m, 0, b.mass);
    int64("id", m, b.id);
    write_dataset(group + "/kind", H5T_STD_I32LE, H5T_NATIVE_INT32, m, 0, b.kind.data());
    write_dataset(group + "/owner", H5T_STD_I32LE, H5T_NATIVE_INT32, m, 0, b.owner.data());
    int64("wall_id", w, b.wall_id);
    real("wall_density", w, 0, b.wall_density);
    real("wall_internal_energy", w, 0, b.wall_internal_energy);
    int64("unwrapped_index", u, b.unwrapped_index);
    real("unwrapped_position", u, d, b.unwrapped_position);
    create_group(group + "/sides");
    for (const auto& side : b.sides) {
      const std::string sg = group + "/sides/" + side.name;
      create_group(sg);
      Handle g(ctx, H5Gopen2(f(), sg.c_str(), H5P_DEFAULT), H5Gclose, "cannot open group '" + sg + "'");
      write_string_attribute(ctx, g.get(), sg, "kind", side.kind);
      write_numeric_attribute(ctx, g.get(), sg, "axis", H5T_STD_I32LE, H5T_NATIVE_INT, &side.axis);
      write_numeric_attribute(ctx, g.get(), sg, "side", H5T_STD_I32LE, H5T_NATIVE_INT, &side.side);
      for (const auto& [name, value] : side.values)
        write_numeric_attribute(ctx, g.get(), sg, name.c_str(), H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &value);
    }
  }

  // Best effort after a failed write_snapshot_objects: unlink what was created.
  void remove_partial_snapshot(std::size_t index) noexcept {
    const std::string group = detail::snapshot_group_path(index);
    if (H5Lexists(f(), group.c_str(), H5P_DEFAULT) > 0) H5Ldelete(f(), group.c_str(), H5P_DEFAULT);
    if (dim == 1) {
      const std::string padded = detail::padded_position_dataset_path(index);
      if (H5Lexists(f(), padded.c_str(), H5P_DEFAULT) > 0) {
        H5Ldelete(f(), padded.c_str(), H5P_DEFAULT);
      }
    }
    H5Eclear2(H5E_DEFAULT);
  }

  // Throws std::invalid_argument (on every rank, when any rank's data is inconsistent).
  void validate(const SnapshotData& s) const {
    std::string problem;
    try {
      check_data(s);
    } catch (const std::invalid_argument& e) {
      problem = e.what();
    }
    problem = agree(problem);
    if (!problem.empty()) throw std::invalid_argument(problem);
  }

  void check_data(const SnapshotData& s) const {
    const auto fail = [&](const std::string& problem) {
      throw std::invalid_argument("sphark::io: '" + path + "': snapshot " +
                                  std::to_string(snapshots) + ": " + problem);
    };
    if (s.dimension != dim) {
      fail("dimension " + std::to_string(s.dimension) + " does not match the file's dimension " +
           std::to_string(dim));
    }
    const std::size_t nd = s.n * static_cast<std::size_t>(dim);
    const auto check = [&](const char* name, std::size_t size, std::size_t want) {
      if (size != want) {
        fail(std::string(name) + " has " + std::to_string(size) + " values, expected " +
             std::to_string(want) + " (n = " + std::to_string(s.n) + ")");
      }
    };
    check("position", s.position.size(), nd);
    check("velocity", s.velocity.size(), nd);
    check("density", s.density.size(), s.n);
    check("internal_energy", s.internal_energy.size(), s.n);
    check("pressure", s.pressure.size(), s.n);
    check("mass", s.mass.size(), s.n);
    check("id", s.id.size(), s.n);
    if (!s.smoothing_length.empty()) check("smoothing_length", s.smoothing_length.size(), s.n);
    if (!s.alpha.empty()) check("alpha", s.alpha.size(), s.n);
    if (s.boundary != nullptr) {
      const BoundarySnapshot& b = *s.boundary;
      const std::size_t m = b.id.size(), w = b.wall_id.size(), u = b.unwrapped_index.size();
      const std::size_t D = static_cast<std::size_t>(dim);
      check("boundary/index", b.index.size(), m);
      check("boundary/position", b.position.size(), m * D);
      check("boundary/velocity", b.velocity.size(), m * D);
      check("boundary/density", b.density.size(), m);
      check("boundary/internal_energy", b.internal_energy.size(), m);
      check("boundary/mass", b.mass.size(), m);
      check("boundary/kind", b.kind.size(), m);
      check("boundary/owner", b.owner.size(), m);
      check("boundary/wall_density", b.wall_density.size(), w);
      check("boundary/wall_internal_energy", b.wall_internal_energy.size(), w);
      check("boundary/unwrapped_position", b.unwrapped_position.size(), u * D);
    }
  }

  // Closes every identifier; returns false if closing the file failed.
  bool close_all() noexcept {
    for (Handle& h : series) h.reset();
    ocpl.reset();
    open = false;
    return file.close() >= 0;
  }

  // ---- Disk space. HDF5 cannot undo a failed write: a flush that fails part way on a full
  // disk or at the size limit has already rewritten the superblock with an end beyond the
  // data, and the file (every snapshot in it) no longer opens; closing such a file fails
  // again at exit and crashes in HDF5's clean-up. So the space a snapshot needs is reserved
  // before HDF5 writes any of it, and when it cannot be, nothing is written.

  std::uint64_t file_end() const {
    hsize_t size = 0;
    if (H5Fget_filesize(f(), &size) < 0) H5Eclear2(H5E_DEFAULT);
    struct stat st {};
    const std::uint64_t on_disk = space_fd && ::fstat(space_fd.get(), &st) == 0 ? static_cast<std::uint64_t>(st.st_size) : 0;
    return std::max<std::uint64_t>(size, on_disk);
  }

  static constexpr std::uint64_t metadata_margin = 64 * 1024;  // object headers, heaps, B-trees

  std::uint64_t diagnostics_bytes() const {
    // Pending rows plus a new chunk of every series (7 series, up to D + 6 values a row).
    return (pending.size() + 2 * diagnostics_chunk_rows) * 8 * static_cast<std::uint64_t>(6 + dim);
  }

  // An upper estimate of what writing `s` adds: its arrays, and at least what the last one
  // added (so that a snapshot holding more than these arrays is still covered; for the first,
  // half as much again), plus room for the diagnostics and the metadata.
  // `n`: the snapshot's particles (every rank's).
  std::uint64_t snapshot_bytes(std::uint64_t n) const {
    const std::uint64_t d = static_cast<std::uint64_t>(dim);
    std::uint64_t b = 8 * n * (2 * d + 5);
    if (dim == 1) b += 24 * n;                          // /xdmf/position_xyz
    if (connectivity_sizes.count(n) == 0) b += 8 * n;  // /xdmf/connectivity_<n>
    const std::uint64_t arrays = last_growth > 0 ? std::max(b, last_growth) : b + b / 2;
    return arrays + diagnostics_bytes() + metadata_margin;
  }

  // Throws (having written nothing) unless `bytes` more can be written. Rank 0 reserves (the
  // file is one); collective on several ranks.
  void reserve(std::uint64_t bytes, const std::string& what) const {
    std::string why;
    if (space_fd) why = detail::reserve_space(space_fd.get(), file_end() + bytes);
    why = agree(why);
    if (why.empty()) return;
    const std::string kept =
        !committed ? "nothing was written (an existing output is unchanged)"
        : snapshots == 0 ? "the file has no snapshot"
                         : "the file keeps its " + std::to_string(snapshots) + " complete snapshot" +
                               (snapshots == 1 ? " (0)" : "s (0 to " + std::to_string(snapshots - 1) + ")");
    ctx.fail_plain("no space for " + what + ": " + why + "; " + kept);
  }

  // ---- Moving into place.

  // Renames the temporary to `path` and, given its text, writes the .xmf beside it (written
  // first under its own temporary name, renamed second: a reader never sees a .xmf naming
  // snapshots the .h5 does not have yet).
  // On several ranks rank 0 renames, and every rank learns the outcome (collective).
  void commit(const std::string* xmf_text) {
    // Whether the rename happened (it may have, and the .xmf failed after it): rank 0's, on
    // every rank, failure or not.
    const auto share_committed = [this] {
      if (!collective()) return;
      std::vector<double> done{committed ? 1.0 : 0.0};
      comm.broadcast(done);
      committed = done[0] != 0.0;
    };
    try {
      on_root([&] { commit_here(xmf_text); });
    } catch (...) {
      share_committed();
      throw;
    }
    share_committed();
  }

  void commit_here(const std::string* xmf_text) {
    const std::string xmf_tmp = detail::temporary_path_for(xmf_path);
    if (xmf_text != nullptr) detail::write_text_file(xmf_tmp, *xmf_text);
    try {
      detail::rename_into_place(tmp_path, path, overwrite);
    } catch (...) {
      detail::remove_file(xmf_tmp);
      throw;
    }
    committed = true;
    if (xmf_text != nullptr) {
      detail::rename_into_place(xmf_tmp, xmf_path, overwrite);
    } else if (overwrite) {
      // A companion left by an earlier run would describe snapshots this file does not have.
      detail::remove_file(xmf_path);
    }
  }

  // The buffered rows, then a flush: what makes the snapshots so far durable.
  void write_diagnostics_and_flush() {
    try {
      write_pending_diagnostics();
      flush_file();
    } catch (...) {
      io_failed = true;
      throw;
    }
  }

  // Gives up a file that never got into place: the temporary goes, an old output stays.
  void discard() noexcept {
    if (file) close_all();
    open = false;
    space_fd.reset();
    if (!committed && comm.is_root()) detail::remove_file(tmp_path);
    lock.release();
  }
};

SnapshotWriter::SnapshotWriter(const std::string& path, int dimension, double gamma,
                               const std::string& case_text, bool overwrite, const parallel::Communicator& comm) {
  if (dimension < 1 || dimension > 3) {
    throw std::invalid_argument("sphark::io: '" + path + "': dimension must be 1, 2 or 3, not " +
                                std::to_string(dimension));
  }
  if (path.empty()) throw std::invalid_argument("sphark::io: empty output path");
  auto impl = std::make_unique<Impl>(path, dimension, comm);
  if (impl->xmf_path == path) {
    throw std::invalid_argument("sphark::io: '" + path +
                                "': not a usable output path (it must not end in .xmf, the name of its XDMF companion)");
  }
  QuietHdf5 quiet;
  const std::uint64_t layout_bytes = Impl::metadata_margin + 2 * case_text.size();
  impl->on_root([&] {
    // Both files are checked before anything is created, and again by the renames that put
    // them in place (which never replace a file without `overwrite`).
    detail::check_creatable(path, overwrite);
    detail::check_creatable(impl->xmf_path, overwrite);
    impl->lock = detail::OutputLock(path);
    // A temporary left by a run that was killed is this output's own (we hold its lock); it is
    // unlinked rather than truncated, so that a symbolic link there is not written through.
    detail::remove_file(impl->tmp_path);
    detail::check_free_space(impl->tmp_path, layout_bytes);
  });
  impl->overwrite = overwrite;
  if (impl->collective()) {
    // Every rank must write into the file rank 0 checked: the output's directory must be on a
    // file system they all share (on a cluster, not a node's own /tmp), else each node's ranks
    // would write a file of their own. Each rank reads rank 0's lock file.
    std::string holder = comm.is_root() ? impl->lock.holder() : std::string();
    comm.broadcast(holder);
    std::string problem;
    if (!comm.is_root()) {
      std::string error;
      const std::string seen = detail::read_lock_holder(path, &error);
      if (seen != holder)
        problem = "sphark::io: '" + path + "': rank " + std::to_string(comm.rank()) +
                  " does not see this output as rank 0 does (its lock file '" + detail::lock_path_for(path) +
                  (error.empty() ? "' reads '" + seen + "', rank 0 wrote '" + holder + "'" : "': " + error) +
                  "): the output must be on a file system that every rank shares";
    }
    problem = impl->agree(problem);
    if (!problem.empty()) {
      impl->lock.release();
      throw std::runtime_error(problem);
    }
  }
  Handle fapl(impl->ctx, H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "cannot create a property list");
  if (impl->collective()) {
#if defined(SPHARK_HAVE_MPI) && defined(H5_HAVE_PARALLEL)
    // Every rank opens the file with MPI-IO; metadata (groups, datasets, attributes) is made by
    // every rank alike and written by one, the particle rows by each rank its own.
    impl->ctx.check(H5Pset_fapl_mpio(fapl.get(), comm.mpi_comm(), MPI_INFO_NULL), "cannot select MPI-IO");
    impl->ctx.check(H5Pset_all_coll_metadata_ops(fapl.get(), true), "cannot select collective metadata");
    impl->ctx.check(H5Pset_coll_metadata_write(fapl.get(), true), "cannot select collective metadata");
    impl->xfer = Handle(impl->ctx, H5Pcreate(H5P_DATASET_XFER), H5Pclose, "cannot create a property list");
    impl->ctx.check(H5Pset_dxpl_mpio(impl->xfer.get(), H5FD_MPIO_COLLECTIVE), "cannot select collective writes");
#else
    throw std::logic_error("sphark::io: a writer on several ranks needs parallel HDF5 (this sphark is built without)");
#endif
  }
  const hid_t id = H5Fcreate(impl->tmp_path.c_str(), H5F_ACC_EXCL, H5P_DEFAULT, fapl.get());
  if (id < 0) {
    const std::string detail = take_hdf5_error();
    throw std::runtime_error("sphark::io: cannot create '" + path + "' (as '" + impl->tmp_path + "'): " +
                             (detail.empty() ? std::string("HDF5 could not create the file") : detail));
  }
  impl->file = Handle(id, H5Fclose);
  impl->open = true;
  try {
    if (comm.is_root()) impl->space_fd = detail::Fd(::open(impl->tmp_path.c_str(), O_RDWR | O_CLOEXEC));
    impl->reserve(layout_bytes, "the file's layout");
    impl->create_layout(gamma, case_text);
    impl->flush_file();
  } catch (...) {
    impl->discard();
    throw;
  }
  impl_ = std::move(impl);
}

SnapshotWriter::~SnapshotWriter() {
  if (!impl_ || !impl_->open) return;
  // Unwinding (an error on the way) before the first snapshot: the old output stays as it was.
  const bool unwinding = std::uncaught_exceptions() > impl_->uncaught;
  if (unwinding && !impl_->committed) {
    impl_->discard();
    return;
  }
  try {
    close();
  } catch (const std::exception& e) {
    // While unwinding, the error in flight is the one to report (a failed close then follows
    // from it: the rows after the last snapshot did not fit either), so one line, not two.
    if (unwinding) return;
    std::cerr << "sphark::io: error while closing '" << impl_->path << "': " << e.what() << '\n';
  } catch (...) {
    std::cerr << "sphark::io: unknown error while closing '" << impl_->path << "'\n";
  }
}

SnapshotWriter::SnapshotWriter(SnapshotWriter&&) noexcept = default;

SnapshotWriter& SnapshotWriter::operator=(SnapshotWriter&& other) noexcept {
  if (this != &other) {
    SnapshotWriter old(std::move(*this));  // closed by its destructor
    impl_ = std::move(other.impl_);
  }
  return *this;
}

void SnapshotWriter::write_snapshot(const SnapshotData& snapshot) {
  if (!impl_ || !impl_->open) throw std::logic_error("sphark::io: write_snapshot on a closed writer");
  Impl& im = *impl_;
  im.validate(snapshot);
  if (im.io_failed) im.ctx.fail_plain("an earlier write failed; nothing more is written");
  QuietHdf5 quiet;
  const std::size_t index = im.snapshots;
  const std::vector<Rows> rows =
      im.rows_of({snapshot.n, snapshot.smoothing_length.size(), snapshot.alpha.size()});
  const std::size_t n = rows[0].total;  // every rank's particles
  const std::uint64_t before = im.comm.is_root() ? im.file_end() : 0;
  im.reserve(im.snapshot_bytes(n), "snapshot " + std::to_string(index));
  try {
    im.write_snapshot_objects(snapshot, index, rows[0], rows[1], rows[2]);
  } catch (...) {
    im.io_failed = true;
    im.remove_partial_snapshot(index);
    throw;
  }
  ++im.snapshots;
  // Each grid is rendered once; the whole document is rewritten (and renamed into place)
  // every time, which costs O(snapshots) bytes per snapshot: ~1.6 kB per grid.
  im.xdmf_grids += detail::render_xdmf_grid(
      im.h5_basename, im.dim, detail::XdmfGrid{index, snapshot.time, snapshot.step, n});
  im.write_diagnostics_and_flush();
  if (im.comm.is_root()) im.last_growth = im.file_end() - std::min(before, im.file_end());
  const std::string xmf = detail::render_xdmf_document(im.xdmf_grids);
  if (!im.committed) {
    im.commit(&xmf);
  } else {
    im.on_root([&] { detail::write_file_atomically(im.xmf_path, xmf); });
  }
}

void SnapshotWriter::append_diagnostics(const DiagnosticsRow& row) {
  if (!impl_ || !impl_->open) {
    throw std::logic_error("sphark::io: append_diagnostics on a closed writer");
  }
  impl_->pending.push_back(row);
}

void SnapshotWriter::flush() {
  if (!impl_ || !impl_->open || impl_->io_failed) return;
  QuietHdf5 quiet;
  Impl& im = *impl_;
  im.reserve(im.diagnostics_bytes() + Impl::metadata_margin, "the diagnostics");
  im.write_diagnostics_and_flush();
  if (!im.committed) im.commit(nullptr);
}

void SnapshotWriter::close() {
  if (!impl_ || !impl_->open) return;
  QuietHdf5 quiet;
  Impl& im = *impl_;
  std::exception_ptr error;
  // After a failed write nothing more is written (see Impl::reserve); rows that do not fit
  // are dropped rather than risk the snapshots already in the file.
  if (!im.io_failed && (im.collective() || !im.pending.empty())) {  // several ranks: rank 0's rows
    try {
      im.reserve(im.diagnostics_bytes() + Impl::metadata_margin,
                 std::to_string(im.pending.size()) + " diagnostics rows after the last snapshot");
      im.write_pending_diagnostics();
    } catch (...) {
      error = std::current_exception();
    }
  }
  const bool closed = im.close_all();
  if (closed && !error && !im.committed) {
    try {
      im.commit(nullptr);
    } catch (...) {
      error = std::current_exception();
    }
  }
  if (im.space_fd) detail::release_reserved_space(im.space_fd.get());
  im.discard();  // the temporary if it never got into place; the lock
  if (error) std::rethrow_exception(error);
  if (!closed) im.ctx.fail("cannot close the file");
}

void SnapshotWriter::abandon() {
  if (!impl_ || !impl_->open) return;
  if (impl_->committed) return close();
  QuietHdf5 quiet;
  impl_->discard();
}

bool SnapshotWriter::is_open() const { return impl_ && impl_->open; }
std::size_t SnapshotWriter::snapshot_count() const { return impl_ ? impl_->snapshots : 0; }
int SnapshotWriter::dimension() const { return impl_ ? impl_->dim : 0; }

const std::string& SnapshotWriter::path() const {
  static const std::string none;
  return impl_ ? impl_->path : none;
}

const std::string& SnapshotWriter::xdmf_path() const {
  static const std::string none;
  return impl_ ? impl_->xmf_path : none;
}

// =======================================================================================
// Reader

namespace {
OutputFile read_output_here(const std::string& path) {
  QuietHdf5 quiet;
  const Ctx ctx(path);
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) ctx.fail_plain("no such file");
  if (std::filesystem::is_directory(path, ec)) ctx.fail_plain("is a directory, not a file");
#if H5_VERSION_GE(1, 12, 0)
  const htri_t is_hdf5 = H5Fis_accessible(path.c_str(), H5P_DEFAULT);
#else
  const htri_t is_hdf5 = H5Fis_hdf5(path.c_str());
#endif
  if (is_hdf5 < 0) ctx.fail("cannot read the file");
  if (is_hdf5 == 0) ctx.fail_plain("not an HDF5 file");
  ctx.check_object_headers();
  Handle file(ctx, H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose,
              "cannot open the file");
  const hid_t f = file.get();

  OutputFile out;
  {
    const htri_t has_format = H5Aexists(f, "format");
    if (has_format < 0) ctx.fail("cannot look up attribute 'format'");
    if (has_format == 0) ctx.fail_plain("not a sphark output file (no 'format' attribute)");
  }
  out.format = read_string_attribute(ctx, f, "/", "format");
  if (out.format != output_format_name) {
    ctx.fail_plain("unsupported format '" + out.format + "' (expected '" +
                   std::string(output_format_name) + "')");
  }
  out.dimension = read_numeric_attribute<int>(ctx, f, "/", "dimension", H5T_NATIVE_INT, H5T_INTEGER);
  if (out.dimension < 1 || out.dimension > 3) {
    ctx.fail_plain("attribute 'dimension' is " + std::to_string(out.dimension) +
                   ", expected 1, 2 or 3");
  }
  out.gamma = read_numeric_attribute<double>(ctx, f, "/", "gamma", H5T_NATIVE_DOUBLE, H5T_FLOAT);
  out.case_text = read_string_attribute(ctx, f, "/", "case");
  const auto d = static_cast<hsize_t>(out.dimension);

  {
    Handle snapshots = open_group(ctx, f, "/snapshots");
    const std::vector<std::string> names = snapshot_names(ctx, snapshots.get());
    snapshots.reset();
    out.snapshots.reserve(names.size());
    for (const std::string& name : names) {
      const std::string group = "/snapshots/" + name;
      Snapshot s;
      {
        Handle g = open_group(ctx, f, group);
        s.time = read_numeric_attribute<double>(ctx, g.get(), group, "time", H5T_NATIVE_DOUBLE,
                                                H5T_FLOAT);
        s.step = read_numeric_attribute<std::int64_t>(ctx, g.get(), group, "step",
                                                      H5T_NATIVE_INT64, H5T_INTEGER);
      }
      std::vector<hsize_t> dims;
      s.position = read_array<double>(ctx, f, group + "/position", H5T_NATIVE_DOUBLE, H5T_FLOAT,
                                      {any_extent, d}, &dims);
      const hsize_t n = dims[0];
      const auto real = [&](const char* dset, std::initializer_list<hsize_t> shape) {
        return read_array<double>(ctx, f, group + "/" + dset, H5T_NATIVE_DOUBLE, H5T_FLOAT, shape);
      };
      s.velocity = real("velocity", {n, d});
      s.density = real("density", {n});
      s.internal_energy = real("internal_energy", {n});
      s.pressure = real("pressure", {n});
      s.mass = real("mass", {n});
      s.id = read_array<std::int64_t>(ctx, f, group + "/id", H5T_NATIVE_INT64, H5T_INTEGER, {n});
      if (path_exists(ctx, f, group + "/smoothing_length")) s.smoothing_length = real("smoothing_length", {n});
      if (path_exists(ctx, f, group + "/alpha")) s.alpha = real("alpha", {n});
      if (path_exists(ctx, f, group + "/boundary")) s.boundary = read_boundary_group(ctx, f, group + "/boundary", d);
      out.snapshots.push_back(std::move(s));
    }
  }

  {
    Diagnostics& diag = out.diagnostics;
    std::vector<hsize_t> dims;
    diag.time = read_array<double>(ctx, f, series_path(kTime), H5T_NATIVE_DOUBLE, H5T_FLOAT,
                                   {any_extent}, &dims);
    const hsize_t k = dims[0];
    const auto real = [&](std::size_t s) {
      return read_array<double>(ctx, f, series_path(s), H5T_NATIVE_DOUBLE, H5T_FLOAT, {k});
    };
    const auto integer = [&](std::size_t s) {
      return read_array<std::int64_t>(ctx, f, series_path(s), H5T_NATIVE_INT64, H5T_INTEGER, {k});
    };
    diag.dt = real(kDt);
    diag.step = integer(kStep);
    diag.rhs_evals = integer(kRhsEvals);
    diag.mass = real(kMass);
    diag.energy = real(kEnergy);
    diag.momentum = read_array<double>(ctx, f, series_path(kMomentum), H5T_NATIVE_DOUBLE,
                                       H5T_FLOAT, {k, d});
  }

  if (file.close() < 0) ctx.fail("cannot close the file");
  return out;
}
}  // namespace

OutputFile read_output(const std::string& path) {
  // include/sphark/io/isolated_read.hpp: with isolated reads on (the command), a child reads
  // the file first, and its failure (a message, a crash, no end) is this call's.
  return detail::read_isolated(path, "sphark::io: '" + path + "'", [&] { return read_output_here(path); },
                               [](const std::string& problem) -> void { throw std::runtime_error(problem); });
}

}  // namespace sphark::io
