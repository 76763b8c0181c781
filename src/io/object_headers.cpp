// The attribute check of object_headers.hpp, on the file's bytes (HDF5 file format
// specification: object headers versions 1 and 2; the attribute, symbol table, link and
// continuation messages; version 1 B-trees of groups, symbol table nodes, local heaps).
#include "object_headers.hpp"

#include <deque>
#include <set>
#include <vector>

#include "hdf5_bytes.hpp"

namespace sphark::io::detail {
namespace {

constexpr unsigned dataspace_message = 0x0001, datatype_message = 0x0003, link_message = 0x0006, layout_message = 0x0008,
                   attribute_message = 0x000C, continuation_message = 0x0010, symbol_table_message = 0x0011;
// Bounds on the walk: a corrupt file could state a great many objects, or B-tree nodes that
// point at each other; sphark's outputs hold ~10 objects per snapshot.
constexpr std::size_t max_objects = 1'000'000, max_nodes = 1'000'000;

struct Chunk {
  std::uint64_t start = 0, size = 0;  // the bytes that hold messages (file offsets)
  bool first = true;
};

struct Object {
  std::uint64_t header = 0;  // file offset of its object header
  std::string name;          // its path, for messages
};

class Walk {
 public:
  Walk(FileBytes& file, const Superblock& sb) : file_(file), sb_(sb) {}

  std::optional<std::string> problem() {
    pending_.push_back({sb_.base + sb_.root, "/"});
    while (!pending_.empty()) {
      const Object o = pending_.front();
      pending_.pop_front();
      if (!headers_.insert(o.header).second) continue;  // a hard link to an object already seen
      if (headers_.size() > max_objects) return "the file states more than " + std::to_string(max_objects) + " objects";
      object_ = o;
      if (auto p = header_problem()) return p;
    }
    return std::nullopt;
  }

 private:
  std::string where() const { return "the object header of '" + object_.name + "' (at byte " + std::to_string(object_.header) + ")"; }
  std::string past(std::uint64_t at, std::uint64_t size) const {
    return where() + " states a chunk of " + std::to_string(size) + " bytes at byte " + std::to_string(at) +
           ", past the file's end (" + std::to_string(file_.size()) + " bytes)";
  }
  std::uint64_t address(const unsigned char* p) const { return little_endian(p, sb_.offsets); }
  std::uint64_t length(const unsigned char* p) const { return little_endian(p, sb_.lengths); }
  // The undefined address: every bit of its `offsets` bytes set.
  bool undefined(std::uint64_t a) const { return a == (sb_.offsets == 8 ? ~std::uint64_t{0} : (std::uint64_t{1} << (8 * sb_.offsets)) - 1); }

  std::optional<std::string> header_problem() {
    const std::uint64_t at = object_.header;
    if (!file_.holds(at, 16)) return where() + " is past the file's end (" + std::to_string(file_.size()) + " bytes)";
    unsigned char b[16];
    file_.read(at, b, 16);
    std::vector<Chunk> chunks;
    version2_ = std::memcmp(b, "OHDR", 4) == 0;
    if (version2_) {
      // Version 2: signature, version, flags; times (16 bytes) if flags bit 5, attribute
      // storage limits (4) if bit 4; chunk 0's size in 1, 2, 4 or 8 bytes (bits 0-1); the
      // messages; a checksum (4).
      flags_ = b[5];
      const std::uint64_t p = 6 + ((flags_ & 0x20) ? 16 : 0) + ((flags_ & 0x10) ? 4 : 0);
      const std::size_t width = std::size_t{1} << (flags_ & 3);
      if (!file_.holds(at + p, width)) return past(at, p + width);
      unsigned char w[8];
      file_.read(at + p, w, width);
      chunks.push_back({at + p + width, little_endian(w, width), true});
    } else if (b[0] == 1) {
      // Version 1: version, reserved, message count (2), reference count (4), the first
      // chunk's size (4), 4 bytes of padding; messages of 8 bytes of header and their data.
      chunks.push_back({at + 16, little_endian(b + 8, 4), true});
    } else {
      return where() + " has version " + std::to_string(b[0]) + " (1 or 2 expected)";
    }
    dataset_ = {};
    std::set<std::uint64_t> seen;
    for (std::size_t k = 0; k < chunks.size(); ++k) {
      const Chunk c = chunks[k];
      if (!seen.insert(c.start).second) return where() + " continues twice at byte " + std::to_string(c.start);
      if (!file_.holds(c.start, c.size)) return past(c.start, c.size);
      if (auto p = chunk_problem(c, chunks)) return p;
    }
    return dataset_problem();
  }

  // A dataset's raw data as its layout message (version 3 or 4) places it: compact, in the
  // message (2 bytes of size, the bytes); contiguous, at an address (O) for a size (L). libhdf5
  // copies elements × element size from there (H5D__compact_readvv, the sieve buffer of a
  // contiguous read) without checking the stored size against them.
  std::optional<std::string> dataset_problem() const {
    const Dataset& d = dataset_;
    if (!d.layout || !d.count || !d.element) return std::nullopt;
    const auto bad = [&](const std::string& what) { return where() + ": its layout message " + what + " (libhdf5 would read past it)"; };
    const std::uint64_t count = *d.count, element = *d.element;
    const bool fits = count == 0 || element <= ~std::uint64_t{0} / count;
    const std::uint64_t needed = fits ? count * element : ~std::uint64_t{0};
    if (d.layout_class == 0 && d.stored < needed)
      return bad("holds " + std::to_string(d.stored) + " bytes of compact data for " + std::to_string(count) + " elements of " +
                 std::to_string(element) + " bytes");
    if (d.layout_class == 1 && !undefined(d.address)) {
      if (d.stored < needed)
        return bad("states " + std::to_string(d.stored) + " bytes of contiguous data for " + std::to_string(count) +
                   " elements of " + std::to_string(element) + " bytes");
      if (!file_.holds(sb_.base + d.address, d.stored))
        return bad("places " + std::to_string(d.stored) + " bytes of data at byte " + std::to_string(sb_.base + d.address) +
                   ", past the file's end (" + std::to_string(file_.size()) + " bytes)");
    }
    return std::nullopt;
  }

  // The elements of a dataspace message at `m` (version 1: version, rank, flags, 5 reserved;
  // version 2: version, rank, flags, type (2 null); the dimensions), if it can be read.
  std::optional<std::uint64_t> elements(const std::vector<unsigned char>& m) const {
    if (m.size() < 4) return std::nullopt;
    const int version = m[0], rank = m[1];
    const std::size_t dims = version == 1 ? 8 : 4;
    if ((version != 1 && version != 2) || dims + static_cast<std::size_t>(rank) * sb_.lengths > m.size()) return std::nullopt;
    if (version == 2 && m[3] == 2) return 0;
    std::uint64_t count = 1;
    for (int k = 0; k < rank; ++k) {
      const std::uint64_t n = length(&m[dims + static_cast<std::size_t>(k) * sb_.lengths]);
      if (n != 0 && count > ~std::uint64_t{0} / n) return ~std::uint64_t{0};
      count *= n;
    }
    return count;
  }

  void record_dataset_message(unsigned type, const std::vector<unsigned char>& m) {
    if (type == dataspace_message) {
      dataset_.count = elements(m);
    } else if (type == datatype_message && m.size() >= 8) {
      dataset_.element = little_endian(&m[4], 4);
      if ((m[0] & 0x0F) == 9) dataset_.element = 4 + sb_.offsets + 4;  // variable-length: length and heap id
    } else if (type == layout_message && m.size() >= 2 && (m[0] == 3 || m[0] == 4)) {
      dataset_.layout_class = m[1];
      if (m[1] == 0 && m.size() >= 4) {
        dataset_.layout = true;
        dataset_.stored = std::min<std::uint64_t>(little_endian(&m[2], 2), m.size() - 4);
      } else if (m[1] == 1 && m.size() >= 2 + sb_.offsets + sb_.lengths) {
        dataset_.layout = true;
        dataset_.address = address(&m[2]);
        dataset_.stored = length(&m[2 + sb_.offsets]);
      }
    }
  }

  std::optional<std::string> chunk_problem(const Chunk& c, std::vector<Chunk>& chunks) {
    // Version 2 continuation chunks start with "OCHK" and end in a checksum.
    std::uint64_t p = c.start, end = c.start + c.size;
    if (version2_ && !c.first) {
      p += 4;
      end -= 4;
    }
    const std::size_t header = version2_ ? 4 + ((flags_ & 0x04) ? 2 : 0) : 8;
    while (p < end && end - p >= header) {
      unsigned char h[8];
      file_.read(p, h, header);
      const unsigned type = version2_ ? h[0] : static_cast<unsigned>(little_endian(h, 2));
      const std::uint64_t size = version2_ ? little_endian(h + 1, 2) : little_endian(h + 2, 2);
      // Flags bit 1: the message is shared, stored elsewhere (a committed datatype, a shared
      // message table); what is here is a reference, not sized as the message itself.
      const bool shared = ((version2_ ? h[3] : h[4]) & 0x02) != 0;
      const std::uint64_t data = p + header;
      if (size > end - data)
        return where() + " has a message of " + std::to_string(size) + " bytes at byte " + std::to_string(p) + ", past its chunk";
      std::vector<unsigned char> m(size);
      if (size > 0) file_.read(data, m.data(), size);
      const std::size_t pair = sb_.offsets + sb_.lengths;
      if (shared) {
        if (type == datatype_message) dataset_.element.reset();  // a committed datatype: not sized here
        if (type == dataspace_message) dataset_.count.reset();
      } else if (type == continuation_message) {
        if (size < pair) return where() + " has a short continuation message at byte " + std::to_string(p);
        const Chunk next{sb_.base + address(m.data()), length(m.data() + sb_.offsets), false};
        if (version2_ && next.size < 8)
          return where() + " has a continuation chunk of " + std::to_string(next.size) + " bytes at byte " + std::to_string(p);
        chunks.push_back(next);
      } else if (type == attribute_message) {
        if (auto q = attribute_problem(p, m)) return q;
      } else if (type == symbol_table_message) {
        // A group of the symbol-table kind: its B-tree's and its local heap's addresses.
        if (size < 2 * sb_.offsets) return where() + " has a short symbol table message at byte " + std::to_string(p);
        if (auto q = group_problem(sb_.base + address(m.data()), sb_.base + address(m.data() + sb_.offsets))) return q;
      } else if (type == link_message) {
        link(m);
      } else {
        record_dataset_message(type, m);
      }
      p = data + size;
    }
    return std::nullopt;
  }

  // The attribute message at `at`: version, flags, the sizes of its name, datatype and dataspace
  // (2 bytes each), version 3 an encoding byte; the three parts (version 1 each padded to 8); the
  // data, datatype size × dataspace elements.
  std::optional<std::string> attribute_problem(std::uint64_t at, const std::vector<unsigned char>& m) {
    const std::uint64_t size = m.size();
    const auto bad = [&](const std::string& what) {
      return where() + ": the attribute message at byte " + std::to_string(at) + " " + what + " (libhdf5 would read past it)";
    };
    if (size < 8) return bad("is " + std::to_string(size) + " bytes long");
    const int version = m[0];
    if (version < 1 || version > 3) return bad("has version " + std::to_string(version) + " (1 to 3 expected)");
    const bool shared = (m[1] & 0x03) != 0;
    const std::uint64_t name = little_endian(&m[2], 2), type = little_endian(&m[4], 2), space = little_endian(&m[6], 2);
    const auto pad = [&](std::uint64_t n) { return version == 1 ? align8(n) : n; };
    const std::uint64_t name_at = version == 3 ? 9 : 8, type_at = name_at + pad(name), space_at = type_at + pad(type);
    const std::uint64_t data_at = space_at + pad(space);
    if (data_at > size)
      return bad("states a name of " + std::to_string(name) + ", a datatype of " + std::to_string(type) + " and a dataspace of " +
                 std::to_string(space) + " bytes in " + std::to_string(size));
    // The name, NUL-terminated within its stated size (the decoder copies it as a C string).
    bool terminated = false;
    for (std::uint64_t i = 0; i < name && !terminated; ++i) terminated = m[name_at + i] == 0;
    if (!terminated) return bad("has a name of " + std::to_string(name) + " bytes without its terminating NUL");
    if (shared) return std::nullopt;  // the datatype or dataspace is elsewhere: not sized here
    if (type < 8 || space < 2)
      return bad("has a datatype of " + std::to_string(type) + " or a dataspace of " + std::to_string(space) + " bytes");
    // The datatype: class in the low 4 bits of its first byte, the element size at 4 (4 bytes);
    // a variable-length element is stored as its length and a global heap id.
    const unsigned type_class = m[type_at] & 0x0F, type_version = m[type_at] >> 4;
    if (type_version < 1 || type_version > 4 || type_class > 10)
      return bad("has a datatype of version " + std::to_string(type_version) + " and class " + std::to_string(type_class) +
                 " (versions 1 to 4, classes 0 to 10 exist)");
    std::uint64_t element = little_endian(&m[type_at + 4], 4);
    if (type_class == 9) element = 4 + sb_.offsets + 4;
    // The dataspace: version, rank, flags; version 1 five reserved bytes, version 2 its type
    // (0 scalar, 1 simple, 2 null); the dimensions, `lengths` bytes each.
    const int space_version = m[space_at], rank = m[space_at + 1];
    if (space_version < 1 || space_version > 2) return bad("has a dataspace of version " + std::to_string(space_version));
    if (rank > 32) return bad("has a dataspace of rank " + std::to_string(rank) + " (32 at most)");
    if (space_version == 2 && m[space_at + 3] > 2) return bad("has a dataspace of type " + std::to_string(m[space_at + 3]));
    const std::uint64_t dims_at = space_at + (space_version == 1 ? 8 : 4);
    if (dims_at + static_cast<std::uint64_t>(rank) * sb_.lengths > space_at + space)
      return bad("states a dataspace of rank " + std::to_string(rank) + " in " + std::to_string(space) + " bytes");
    std::uint64_t count = space_version == 2 && m[space_at + 3] == 2 ? 0 : 1;
    for (int d = 0; d < rank && count > 0; ++d) {
      const std::uint64_t n = length(&m[dims_at + static_cast<std::uint64_t>(d) * sb_.lengths]);
      if (n != 0 && count > (size - data_at) / n) return bad("states " + std::to_string(n) + " elements in dimension " + std::to_string(d));
      count *= n;
    }
    if (count != 0 && element > (size - data_at) / count)
      return bad("states " + std::to_string(count) + " elements of " + std::to_string(element) + " bytes in " +
                 std::to_string(size - data_at));
    return std::nullopt;
  }

  // A link message (groups of the newest format): version 1, flags; the link type (bit 3), a
  // creation order (bit 2, 8 bytes), a character set (bit 4); the name's length in 1, 2, 4 or 8
  // bytes (bits 0-1); the name; a hard link's object header address. Others are not objects.
  void link(const std::vector<unsigned char>& m) {
    if (m.size() < 2 || m[0] != 1) return;  // not decodable: libhdf5 refuses it without a crash
    const unsigned flags = m[1];
    std::size_t p = 2;
    int kind = 0;
    if (flags & 0x08) kind = p < m.size() ? m[p++] : -1;
    if (flags & 0x04) p += 8;
    if (flags & 0x10) p += 1;
    const std::size_t width = std::size_t{1} << (flags & 3);
    if (kind != 0 || p + width > m.size()) return;
    const std::uint64_t n = little_endian(&m[p], width);
    p += width;
    if (n > m.size() - p || sb_.offsets > m.size() - p - n) return;
    const std::string name(reinterpret_cast<const char*>(&m[p]), n);
    pending_.push_back({sb_.base + address(&m[p + n]), child(name)});
  }

  std::string child(const std::string& name) const { return object_.name == "/" ? "/" + name : object_.name + "/" + name; }

  // A group's version 1 B-tree (node type 0): "TREE", type, level, entries used (2), the
  // siblings' addresses; then keys (`lengths` bytes) and children (addresses) alternating, the
  // children of level 0 symbol table nodes: "SNOD", version 1, reserved, the number of symbols
  // (2), their entries (link name offset, object header address, cache type (4), reserved (4),
  // scratch (16)). The names are in the group's local heap: "HEAP", version, 3 reserved, its data
  // segment's size and free list offset (`lengths` each), the data segment's address.
  std::optional<std::string> group_problem(std::uint64_t btree, std::uint64_t heap) {
    const auto bad = [&](const std::string& what) { return where() + ": its group's " + what + " (libhdf5 would read past it)"; };
    std::uint64_t heap_data = 0, heap_size = 0;
    {
      const std::size_t n = 8 + 2 * sb_.lengths + sb_.offsets;
      unsigned char h[32];
      if (!file_.holds(heap, n)) return bad("local heap at byte " + std::to_string(heap) + " is past the file's end");
      file_.read(heap, h, n);
      if (std::memcmp(h, "HEAP", 4) != 0) return bad("local heap at byte " + std::to_string(heap) + " has no signature");
      heap_size = length(h + 8);
      heap_data = sb_.base + address(h + 8 + 2 * sb_.lengths);
      if (!file_.holds(heap_data, heap_size)) return bad("local heap's data at byte " + std::to_string(heap_data) + " is past the file's end");
    }
    std::vector<std::uint64_t> nodes{btree};
    std::set<std::uint64_t> visited;
    while (!nodes.empty()) {
      const std::uint64_t at = nodes.back();
      nodes.pop_back();
      if (!visited.insert(at).second) return bad("B-tree node at byte " + std::to_string(at) + " is reached twice");
      if (visited.size() > max_nodes) return bad("B-tree has more than " + std::to_string(max_nodes) + " nodes");
      const std::size_t head = 8 + 2 * sb_.offsets;
      unsigned char h[32];
      if (!file_.holds(at, head)) return bad("B-tree node at byte " + std::to_string(at) + " is past the file's end");
      file_.read(at, h, head);
      if (std::memcmp(h, "SNOD", 4) == 0) {
        const std::uint64_t count = little_endian(h + 6, 2), entry = 2 * sb_.offsets + 24;
        if (!file_.holds(at + 8, count * entry)) return bad("symbol table node at byte " + std::to_string(at) + " runs past the file's end");
        std::vector<unsigned char> e(count * entry);
        if (!e.empty()) file_.read(at + 8, e.data(), e.size());
        for (std::uint64_t i = 0; i < count; ++i) {
          const unsigned char* s = &e[i * entry];
          const std::uint64_t name_at = address(s), header = address(s + sb_.offsets);
          if (name_at >= heap_size) return bad("symbol " + std::to_string(i) + " at byte " + std::to_string(at) + " names an offset past its local heap");
          pending_.push_back({sb_.base + header, child(heap_string(heap_data + name_at, heap_size - name_at))});
        }
        continue;
      }
      if (std::memcmp(h, "TREE", 4) != 0 || h[4] != 0) return bad("B-tree node at byte " + std::to_string(at) + " has neither a group B-tree node's nor a symbol table node's signature");
      const std::uint64_t used = little_endian(h + 6, 2), step = sb_.lengths + sb_.offsets;
      if (!file_.holds(at + head, used * step + sb_.lengths)) return bad("B-tree node at byte " + std::to_string(at) + " runs past the file's end");
      std::vector<unsigned char> k(used * step);
      if (!k.empty()) file_.read(at + head, k.data(), k.size());
      for (std::uint64_t i = 0; i < used; ++i) {
        const std::uint64_t c = address(&k[i * step + sb_.lengths]);
        if (!undefined(c)) nodes.push_back(sb_.base + c);
      }
    }
    return std::nullopt;
  }

  // A NUL-terminated name of at most `limit` bytes at `at` (what is there, for messages).
  std::string heap_string(std::uint64_t at, std::uint64_t limit) {
    char buf[256];
    const std::size_t n = file_.read_some(at, buf, static_cast<std::size_t>(std::min<std::uint64_t>(limit, sizeof buf)));
    std::size_t len = 0;
    while (len < n && buf[len] != 0) ++len;
    return std::string(buf, len);
  }

  struct Dataset {  // what the current header states of a dataset
    std::optional<std::uint64_t> count, element;
    bool layout = false;
    int layout_class = -1;
    std::uint64_t address = 0, stored = 0;
  };

  FileBytes& file_;
  const Superblock& sb_;
  Dataset dataset_;
  std::deque<Object> pending_;
  std::set<std::uint64_t> headers_;
  Object object_;
  bool version2_ = false;
  unsigned char flags_ = 0;
};

}  // namespace

std::optional<std::string> object_header_problem(const std::string& path) {
  FileBytes file(path, "its object headers");
  const Superblock sb = read_superblock(file);
  if (!sb.found) return std::nullopt;  // libhdf5 refuses it itself
  if ((sb.offsets != 2 && sb.offsets != 4 && sb.offsets != 8) || (sb.lengths != 2 && sb.lengths != 4 && sb.lengths != 8))
    return "the superblock gives addresses of " + std::to_string(sb.offsets) + " and lengths of " + std::to_string(sb.lengths) +
           " bytes (2, 4 or 8 expected)";
  return Walk(file, sb).problem();
}

}  // namespace sphark::io::detail
