// The global heap check of global_heap.hpp, on the file's bytes (HDF5 file format
// specification, version 0-3 superblocks and the global heap collection, "GCOL" version 1).
#include "global_heap.hpp"

#include "hdf5_bytes.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <vector>

namespace sphark::io::detail {
namespace {

std::string collection(std::uint64_t start) {
  return "the global heap collection at byte " + std::to_string(start) + " has ";
}

// Walks the entries of the collection at `start`, as libhdf5's loader does.
std::optional<std::string> collection_problem(FileBytes& file, std::uint64_t start, std::size_t lengths) {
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
  FileBytes file(path, "its global heap");
  const std::size_t lengths = read_superblock(file).lengths;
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
