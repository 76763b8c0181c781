// The root attribute check of root_header.hpp, on the file's bytes (HDF5 file format
// specification: object headers versions 1 and 2, the attribute message versions 1-3, the
// datatype and dataspace messages).
#include "root_header.hpp"

#include <set>
#include <vector>

#include "hdf5_bytes.hpp"

namespace sphark::io::detail {
namespace {

constexpr unsigned attribute_message = 0x000C, continuation_message = 0x0010;

struct Chunk {
  std::uint64_t start = 0, size = 0;  // the bytes that hold messages (file offsets)
};

class RootHeader {
 public:
  RootHeader(FileBytes& file, const Superblock& sb) : file_(file), sb_(sb) {}

  std::optional<std::string> problem() {
    const std::uint64_t at = sb_.base + sb_.root;
    if (!file_.holds(at, 16)) return "the root group's object header at byte " + std::to_string(at) + " is past the file's end";
    unsigned char b[16];
    file_.read(at, b, 16);
    std::vector<Chunk> chunks;
    if (std::memcmp(b, "OHDR", 4) == 0) {
      version2_ = true;
      // Version 2: signature, version, flags; times (16 bytes) if flags bit 5, attribute
      // storage limits (4) if bit 4; chunk 0's size in 1, 2, 4 or 8 bytes (bits 0-1); the
      // messages; a checksum (4).
      flags_ = b[5];
      std::uint64_t p = 6 + ((flags_ & 0x20) ? 16 : 0) + ((flags_ & 0x10) ? 4 : 0);
      const std::size_t width = std::size_t{1} << (flags_ & 3);
      if (!file_.holds(at + p, width)) return past(at, p + width);
      unsigned char w[8];
      file_.read(at + p, w, width);
      const std::uint64_t size = little_endian(w, width);
      chunks.push_back({at + p + width, size});
    } else if (b[0] == 1) {
      // Version 1: version, reserved, message count (2), reference count (4), the first
      // chunk's size (4), 4 bytes of padding; messages of 8 bytes of header and their data.
      chunks.push_back({at + 16, little_endian(b + 8, 4)});
    } else {
      return "the root group's object header at byte " + std::to_string(at) + " has version " + std::to_string(b[0]) +
             " (1 or 2 expected)";
    }
    std::set<std::uint64_t> seen;
    for (std::size_t k = 0; k < chunks.size(); ++k) {
      const Chunk c = chunks[k];
      if (!seen.insert(c.start).second) return "the root group's object header continues twice at byte " + std::to_string(c.start);
      if (!file_.holds(c.start, c.size)) return past(c.start, c.size);
      if (auto p = chunk_problem(c, chunks)) return p;
    }
    return std::nullopt;
  }

 private:
  std::string past(std::uint64_t at, std::uint64_t size) const {
    return "the root group's object header states a chunk of " + std::to_string(size) + " bytes at byte " +
           std::to_string(at) + ", past the file's end (" + std::to_string(file_.size()) + " bytes)";
  }

  std::optional<std::string> chunk_problem(const Chunk& c, std::vector<Chunk>& chunks) {
    // Version 2 chunks end in a checksum; continuation chunks start with "OCHK".
    std::uint64_t p = c.start, end = c.start + c.size;
    if (version2_ && chunks.front().start != c.start) p += 4;
    if (version2_ && c.size >= 4 && chunks.front().start != c.start) end -= 4;
    const std::size_t header = version2_ ? 4 + ((flags_ & 0x04) ? 2 : 0) : 8;
    while (p < end && end - p >= header) {
      unsigned char h[8];
      file_.read(p, h, header);
      const unsigned type = version2_ ? h[0] : static_cast<unsigned>(little_endian(h, 2));
      const std::uint64_t size = version2_ ? little_endian(h + 1, 2) : little_endian(h + 2, 2);
      const std::uint64_t data = p + header;
      if (size > end - data)
        return "the root group's object header has a message of " + std::to_string(size) + " bytes at byte " +
               std::to_string(p) + ", past its chunk";
      if (type == continuation_message) {
        if (size < sb_.offsets + sb_.lengths) return "the root group's object header has a short continuation at byte " + std::to_string(p);
        unsigned char a[16];
        file_.read(data, a, sb_.offsets + sb_.lengths);
        Chunk next{sb_.base + little_endian(a, sb_.offsets), little_endian(a + sb_.offsets, sb_.lengths)};
        if (version2_ && next.size < 8)
          return "the root group's object header has a continuation chunk of " + std::to_string(next.size) + " bytes at byte " +
                 std::to_string(p);
        chunks.push_back(next);
      } else if (type == attribute_message) {
        if (auto q = attribute_problem(p, data, size)) return q;
      }
      p = data + size;
    }
    return std::nullopt;
  }

  // The attribute message at `data` of `size` bytes: version, flags, the sizes of its name,
  // datatype and dataspace (2 bytes each), version 3 an encoding byte; the three parts
  // (version 1 each padded to 8); the data, datatype size × dataspace elements.
  std::optional<std::string> attribute_problem(std::uint64_t at, std::uint64_t data, std::uint64_t size) {
    const auto bad = [&](const std::string& what) {
      return "the root group's attribute message at byte " + std::to_string(at) + " " + what +
             " (libhdf5 would read past it)";
    };
    if (size < 8) return bad("is " + std::to_string(size) + " bytes long");
    std::vector<unsigned char> m(size);
    file_.read(data, m.data(), size);
    const int version = m[0];
    if (version < 1 || version > 3) return bad("has version " + std::to_string(version));
    const bool shared = (m[1] & 0x03) != 0;
    const std::uint64_t name = little_endian(&m[2], 2), type = little_endian(&m[4], 2), space = little_endian(&m[6], 2);
    const auto pad = [&](std::uint64_t n) { return version == 1 ? align8(n) : n; };
    const std::uint64_t type_at = (version == 3 ? 9u : 8u) + pad(name), space_at = type_at + pad(type);
    const std::uint64_t data_at = space_at + pad(space);
    if (data_at > size)
      return bad("states a name of " + std::to_string(name) + ", a datatype of " + std::to_string(type) +
                 " and a dataspace of " + std::to_string(space) + " bytes in " + std::to_string(size));
    // The name, NUL-terminated within its stated size (the decoder copies it as a C string).
    const std::uint64_t name_at = version == 3 ? 9 : 8;
    bool terminated = false;
    for (std::uint64_t i = 0; i < name && !terminated; ++i) terminated = m[name_at + i] == 0;
    if (!terminated) return bad("has a name of " + std::to_string(name) + " bytes without its terminating NUL");
    if (shared) return std::nullopt;  // the datatype or dataspace is elsewhere: not sized here
    if (type < 8 || space < 2) return bad("has a datatype of " + std::to_string(type) + " or a dataspace of " + std::to_string(space) + " bytes");
    // The datatype: class in the low 4 bits of its first byte, the element size at 4 (4 bytes);
    // a variable-length element is stored as its length and a global heap id.
    const unsigned type_class = m[type_at] & 0x0F;
    std::uint64_t element = little_endian(&m[type_at + 4], 4);
    if (type_class == 9) element = 4 + sb_.offsets + 4;
    // The dataspace: version, rank, flags; version 1 five reserved bytes, version 2 its type
    // (0 scalar, 1 simple, 2 null); the dimensions, `lengths` bytes each.
    const int space_version = m[space_at], rank = m[space_at + 1];
    const std::uint64_t dims_at = space_at + (space_version == 1 ? 8 : 4);
    if (space_version < 1 || space_version > 2) return bad("has a dataspace of version " + std::to_string(space_version));
    if (dims_at + static_cast<std::uint64_t>(rank) * sb_.lengths > space_at + space)
      return bad("states a dataspace of rank " + std::to_string(rank) + " in " + std::to_string(space) + " bytes");
    std::uint64_t count = space_version == 2 && m[space_at + 3] == 2 ? 0 : 1;
    for (int d = 0; d < rank && count > 0; ++d) {
      const std::uint64_t n = little_endian(&m[dims_at + static_cast<std::uint64_t>(d) * sb_.lengths], sb_.lengths);
      if (n != 0 && count > (size - data_at) / n) return bad("states " + std::to_string(n) + " elements in dimension " + std::to_string(d));
      count *= n;
    }
    if (count != 0 && element > (size - data_at) / count)
      return bad("states " + std::to_string(count) + " elements of " + std::to_string(element) + " bytes in " +
                 std::to_string(size - data_at));
    return std::nullopt;
  }

  FileBytes& file_;
  const Superblock& sb_;
  bool version2_ = false;
  unsigned char flags_ = 0;
};

}  // namespace

std::optional<std::string> root_attribute_problem(const std::string& path) {
  FileBytes file(path, "its root group");
  const Superblock sb = read_superblock(file);
  if (!sb.found) return std::nullopt;  // libhdf5 refuses it itself
  if ((sb.offsets != 2 && sb.offsets != 4 && sb.offsets != 8) || (sb.lengths != 2 && sb.lengths != 4 && sb.lengths != 8))
    return "the superblock gives addresses of " + std::to_string(sb.offsets) + " and lengths of " + std::to_string(sb.lengths) +
           " bytes (2, 4 or 8 expected)";
  return RootHeader(file, sb).problem();
}

}  // namespace sphark::io::detail
