// Private to src/io: the file-system side of writing an output (docs/output.md "How the
// files are created"): checking that both paths can be created, the lock that keeps a
// second run off the same output, disk space reserved before HDF5 writes, and renaming
// the temporary into place. Everything here throws std::runtime_error with a one-line
// message that starts with the path at fault.
#pragma once

#include <cstdint>
#include <string>

namespace sphark::io::detail {

// The files a writer of `path` uses beside it (same directory, so a rename is atomic).
std::string temporary_path_for(const std::string& path);  // path + ".tmp"
std::string lock_path_for(const std::string& path);       // path + ".lock"

// Throws unless `path` could be created now: its directory exists and is writable, and the
// path is not a directory, not something other than a regular file, and (without
// `overwrite`) does not exist.
void check_creatable(const std::string& path, bool overwrite);

// An open file descriptor, closed by the destructor.
class Fd {
 public:
  Fd() = default;
  explicit Fd(int fd) : fd_(fd) {}
  Fd(Fd&& o) noexcept;
  Fd& operator=(Fd&& o) noexcept;
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() { reset(); }
  int get() const { return fd_; }
  explicit operator bool() const { return fd_ >= 0; }
  void reset() noexcept;

 private:
  int fd_ = -1;
};

// An exclusive advisory lock (flock) on lock_path_for(output), held from construction to
// release() or destruction. A second writer of the same output fails at once with a message
// naming the output and the process holding it. The kernel drops the lock when its holder
// dies (even by SIGKILL), so a lock file left behind never blocks a later run.
class OutputLock {
 public:
  OutputLock() = default;
  explicit OutputLock(const std::string& output);
  OutputLock(OutputLock&&) noexcept = default;
  OutputLock& operator=(OutputLock&& o) noexcept;
  OutputLock(const OutputLock&) = delete;
  OutputLock& operator=(const OutputLock&) = delete;
  ~OutputLock() { release(); }
  // Removes the lock file (while still holding the lock) and unlocks.
  void release() noexcept;
  // What the holder wrote into the lock file: "PID on HOST" (a refused run names it; the other
  // ranks of a run read it to know that they see the output's directory as rank 0 does).
  const std::string& holder() const { return holder_; }

 private:
  std::string path_, holder_;
  Fd fd_;
};
// The holder written in the lock file of `output` (OutputLock::holder), "" when it cannot be read;
// `error` then gets why (strerror text), or "" when the file is there but empty.
std::string read_lock_holder(const std::string& output, std::string* error = nullptr);

// Makes sure that the file open as `fd` can grow to `end` bytes: against RLIMIT_FSIZE and by
// allocating the disk blocks (fallocate, the file's size unchanged). Returns "" or why not
// (strerror text). On a file system without fallocate only the limit is checked.
std::string reserve_space(int fd, std::uint64_t end);
// Gives back blocks reserved beyond the end of the file (best effort).
void release_reserved_space(int fd) noexcept;
// Throws unless the directory of `path` has `bytes` free and the size limit allows them:
// for the file HDF5 creates before a descriptor exists to reserve on.
void check_free_space(const std::string& path, std::uint64_t bytes);

// rename(2) from -> to; without `replace` an existing `to` is never replaced (the call fails
// instead). Throws naming both paths.
void rename_into_place(const std::string& from, const std::string& to, bool replace);

// unlink(2), ignoring failure: never removes a directory.
void remove_file(const std::string& path) noexcept;

}  // namespace sphark::io::detail
