#pragma once
// Internal to src/io: reading an HDF5 file's own bytes (HDF5 file format specification), for
// the checks that sphark makes before libhdf5 parses a file that may be corrupt: the global
// heap (global_heap.cpp) and the objects' attribute messages (object_headers.cpp).
#include <array>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>

namespace sphark::io::detail {

class FileBytes {
 public:
  FileBytes(const std::string& path, std::string purpose) : in_(path, std::ios::binary), purpose_(std::move(purpose)) {
    if (!in_) fail();
    in_.seekg(0, std::ios::end);
    size_ = static_cast<std::uint64_t>(in_.tellg());
  }
  std::uint64_t size() const { return size_; }
  // Whether `n` bytes at `offset` lie inside the file.
  bool holds(std::uint64_t offset, std::uint64_t n) const { return offset <= size_ && n <= size_ - offset; }

  // `n` bytes at `offset`, all inside the file (the callers check).
  void read(std::uint64_t offset, void* out, std::size_t n) {
    in_.clear();
    in_.seekg(static_cast<std::streamoff>(offset));
    if (!in_.read(static_cast<char*>(out), static_cast<std::streamsize>(n))) fail();
  }
  // Up to `n` bytes at `offset`; the count read.
  std::size_t read_some(std::uint64_t offset, char* out, std::size_t n) {
    in_.clear();
    in_.seekg(static_cast<std::streamoff>(offset));
    in_.read(out, static_cast<std::streamsize>(n));
    return static_cast<std::size_t>(in_.gcount());
  }

 private:
  [[noreturn]] void fail() const { throw std::runtime_error("cannot read the file to check " + purpose_); }
  std::ifstream in_;
  std::string purpose_;
  std::uint64_t size_ = 0;
};

// A little-endian unsigned integer of `n` <= 8 bytes.
inline std::uint64_t little_endian(const unsigned char* p, std::size_t n) {
  std::uint64_t v = 0;
  for (std::size_t i = n; i-- > 0;) v = (v << 8) | p[i];
  return v;
}

constexpr std::uint64_t align8(std::uint64_t n) { return (n + 7) / 8 * 8; }

struct Superblock {
  bool found = false;
  int version = 0;
  std::size_t offsets = 0, lengths = 0;  // the widths of addresses and of lengths, in bytes
  std::uint64_t base = 0;                // addresses are relative to it
  std::uint64_t root = 0;                // the root group's object header (relative to base)
};

// The superblock: at byte 0, 512, 1024, 2048, ... (a user block before it).
inline Superblock read_superblock(FileBytes& file) {
  static constexpr unsigned char signature[8] = {0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};
  for (std::uint64_t at = 0; at + 16 <= file.size(); at = at == 0 ? 512 : 2 * at) {
    std::array<unsigned char, 160> b{};
    file.read(at, b.data(), 16);
    if (std::memcmp(b.data(), signature, sizeof signature) != 0) continue;
    Superblock s;
    s.found = true;
    s.version = b[8];
    // Versions 0 and 1: version, 4 version bytes and a reserved one, size of offsets, of
    // lengths, a reserved byte, two K values, flags (4), version 1 two more K bytes and two
    // reserved; then the base, free-space, end-of-file and driver addresses and the root's
    // symbol table entry (link name offset, object header address, ...). Versions 2 and 3:
    // version, size of offsets, of lengths, flags; the base, extension, end-of-file and root
    // object header addresses.
    s.offsets = s.version <= 1 ? b[13] : b[9];
    s.lengths = s.version <= 1 ? b[14] : b[10];
    if (s.offsets != 2 && s.offsets != 4 && s.offsets != 8) return s;
    const std::size_t first = s.version == 0 ? 24 : s.version == 1 ? 28 : 12;
    const std::size_t root_at = s.version <= 1 ? first + 5 * s.offsets : first + 3 * s.offsets;
    if (!file.holds(at, root_at + s.offsets)) return s;
    file.read(at, b.data(), root_at + s.offsets);
    s.base = little_endian(b.data() + first, s.offsets);
    s.root = little_endian(b.data() + root_at, s.offsets);
    return s;
  }
  return {};
}

}  // namespace sphark::io::detail
