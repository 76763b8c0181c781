// The global heap check of global_heap.hpp, on the file's bytes (HDF5 file format
// specification, version 0-3 superblocks and the global heap collection, "GCOL" version 1).
#include "global_heap.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <vector>

namespace sphark::io::detail {
namespace {

class File {
 public:
  explicit File(const std::string& path) : in_(path, std::ios::binary) {
    if (!in_) fail();
    in_.seekg(0, std::ios::end);
    size_ = static_cast<std::uint64_t>(in_.tellg());
  }
  std::uint64_t size() const { return size_; }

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
  [[noreturn]] void fail() const { throw std::runtime_error("cannot read the file to check its global heap"); }
  std::ifstream in_;
  std::uint64_t size_ = 0;
};

// A little-endian unsigned integer of `n` <= 8 bytes.
std::uint64_t little_endian(const unsigned char* p, std::size_t n) {
  std::uint64_t v = 0;
  for (std::size_t i = n; i-- > 0;) v = (v << 8) | p[i];
  return v;
}

constexpr std::uint64_t align8(std::uint64_t n) { return (n + 7) / 8 * 8; }

// The superblock's "size of lengths" (the width of a collection's and an entry's size): the
// superblock is at byte 0, 512, 1024, 2048, ... (a user block before it).
std::size_t size_of_lengths(File& file) {
  static constexpr unsigned char signature[8] = {0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};
  for (std::uint64_t at = 0; at + 16 <= file.size(); at = at == 0 ? 512 : 2 * at) {
    std::array<unsigned char, 16> b{};
    file.read(at, b.data(), b.size());
    if (std::memcmp(b.data(), signature, sizeof signature) != 0) continue;
    // Versions 0 and 1: version, 4 version bytes and a reserved one, size of offsets, of
    // lengths; versions 2 and 3: version, size of offsets, of lengths.
    return b[8] <= 1 ? b[14] : b[10];
  }
  return 0;
}

std::string collection(std::uint64_t start) {
  return "the global heap collection at byte " + std::to_string(start) + " has ";
}

// Walks the entries of the collection at `start`, as libhdf5's loader does.
std::optional<std::string> collection_problem(File& file, std::uint64_t start, std::size_t lengths) {
  std::array<unsigned char, 16> b{};
  const std::size_t header = 8 + lengths;  // signature, version, 3 reserved bytes, size
  if (file.size() - start < header) return std::nullopt;
  file.read(start, b.data(), header);
  const std::uint64_t size = little_endian(b.data() + 8, lengths);
  if (size > file.size() - start) return std::nullopt;  // not one HDF5 could read whole
  const std::uint64_t entry_header = 8 + lengths;        // index, references, 4 reserved, size
  for (std::uint64_t at = align8(header); at < size;) {
    if (size - at < entry_header) break;  // the rest is too short for an entry: free space
    file.read(start + at, b.data(), entry_header);
    const std::uint64_t index = little_endian(b.data(), 2);
    const std::uint64_t object = little_endian(b.data() + 8, lengths);
    if (index == 0 && object == 0)
      return collection(start) + "an empty free-space entry at byte " + std::to_string(start + at) +
             ", on which libhdf5 would loop forever";
    // An object's entry is its header and its bytes padded to 8; the free space's (index 0)
    // size counts its header already.
    const std::uint64_t left = size - at;
    const bool too_large = index == 0 ? object > left : object > left || entry_header + align8(object) > left;
    if (too_large)
      return collection(start) + "an entry of " + std::to_string(object) + " bytes at byte " +
             std::to_string(start + at) + ", where " + std::to_string(left) + " are left in it";
    at += index == 0 ? object : entry_header + align8(object);
  }
  return std::nullopt;
}

}  // namespace

std::optional<std::string> global_heap_problem(const std::string& path) {
  File file(path);
  const std::size_t lengths = size_of_lengths(file);
  if (lengths != 2 && lengths != 4 && lengths != 8)
    return "the superblock gives lengths of " + std::to_string(lengths) + " bytes (2, 4 or 8 expected)";
  // Every "GCOL" followed by version 1, read in blocks that overlap by the signature's length;
  // each checked where found (a file could hold a great many).
  static constexpr char signature[5] = {'G', 'C', 'O', 'L', 1};
  constexpr std::size_t block = 1 << 20, overlap = sizeof signature - 1;
  std::vector<char> buffer(block + overlap);
  for (std::uint64_t at = 0; at < file.size(); at += block) {
    const std::size_t n = file.read_some(at, buffer.data(), buffer.size());
    const auto end = buffer.begin() + static_cast<std::ptrdiff_t>(n);
    for (auto it = buffer.begin(); (it = std::search(it, end, signature, signature + sizeof signature)) != end; ++it) {
      const auto offset = static_cast<std::uint64_t>(it - buffer.begin());
      if (offset >= block) break;  // in the overlap: the next block's
      if (auto problem = collection_problem(file, at + offset, lengths)) return problem;
    }
  }
  return std::nullopt;
}

}  // namespace sphark::io::detail
