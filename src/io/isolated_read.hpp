#pragma once
// Internal to src/io: the child process of isolated reads (include/sphark/io/isolated_read.hpp).
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <system_error>

#include "sphark/io/isolated_read.hpp"

namespace sphark::io::detail {

struct ChildReadLimits {
  // The child is killed after seconds + file bytes / bytes_per_second of wall time.
  double seconds = 60.0;
  double bytes_per_second = 20e6;
};

// Runs `read` in a forked child. Returns nothing when the child returned normally (the caller
// then reads in this process). Else the problem, one line: the message of the exception the
// child's `read` threw (as this process would have thrown it), or that the child died of a
// signal or ran out of time (then starting with `path_words`, e.g. "'f.h5'"). If fork itself
// fails, `read` is not tried and nothing is returned: the caller reads as without isolation.
std::optional<std::string> read_in_child(const std::string& path_words, std::uintmax_t file_bytes,
                                         const std::function<void()>& read, const ChildReadLimits& limits = {});

// Whether this thread is inside an isolated read (then a nested read does not fork again: the
// child, and the parent's own read after the child's, read as without isolation).
bool in_isolated_read();
class InIsolatedRead {
 public:
  InIsolatedRead();
  ~InIsolatedRead();
  InIsolatedRead(const InIsolatedRead&) = delete;
  InIsolatedRead& operator=(const InIsolatedRead&) = delete;

 private:
  bool outer_;
};

// `read()` — first in a child when isolated reads are on (and not already inside one); a
// problem found there is passed to `fail`, which must throw.
template <class Read, class Fail>
auto read_isolated(const std::string& path, const std::string& path_words, Read&& read, Fail&& fail) {
  if (!isolated_reads() || in_isolated_read()) return read();
  const InIsolatedRead inside;
  std::error_code ec;
  std::uintmax_t bytes = std::filesystem::file_size(path, ec);
  if (ec) bytes = 0;
  if (const auto problem = read_in_child(path_words, bytes, [&] { (void)read(); })) fail(*problem);
  return read();
}

}  // namespace sphark::io::detail
