// File-system side of writing an output: see output_files.hpp.
#include "output_files.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <utility>

namespace sphark::io::detail {
namespace {

std::string error_text(int e) { return std::strerror(e); }

[[noreturn]] void refuse(const std::string& path, const std::string& reason) {
  throw std::runtime_error("sphark::io: cannot create '" + path + "': " + reason);
}

std::string directory_of(const std::string& path) {
  const std::string parent = std::filesystem::path(path).parent_path().string();
  return parent.empty() ? std::string(".") : parent;
}

// "12.3 MB" style, for messages about space.
std::string bytes_text(std::uint64_t b) {
  char buf[32];
  if (b < 10000) std::snprintf(buf, sizeof buf, "%llu bytes", static_cast<unsigned long long>(b));
  else if (b < 10'000'000) std::snprintf(buf, sizeof buf, "%.1f kB", static_cast<double>(b) / 1e3);
  else std::snprintf(buf, sizeof buf, "%.1f MB", static_cast<double>(b) / 1e6);
  return buf;
}

// The soft RLIMIT_FSIZE, or 0 when there is none.
std::uint64_t file_size_limit() {
  rlimit r{};
  if (getrlimit(RLIMIT_FSIZE, &r) != 0 || r.rlim_cur == RLIM_INFINITY) return 0;
  return static_cast<std::uint64_t>(r.rlim_cur);
}

}  // namespace

std::string temporary_path_for(const std::string& path) { return path + ".tmp"; }
std::string lock_path_for(const std::string& path) { return path + ".lock"; }

void check_creatable(const std::string& path, bool overwrite) {
  if (path.empty()) throw std::runtime_error("sphark::io: empty output path");
  const std::string dir = directory_of(path);
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0) {
    const int e = errno;
    refuse(path, e == ENOENT ? "directory '" + dir + "' does not exist"
                             : "directory '" + dir + "': " + error_text(e));
  }
  if (!S_ISDIR(st.st_mode)) refuse(path, "'" + dir + "' is not a directory");
  // A path ending in '/' names a directory even if it does not exist yet.
  if (path.back() == '/') refuse(path, "is a directory");
  struct stat target {};
  const bool exists = ::lstat(path.c_str(), &target) == 0;
  // The type of what a symbolic link points to decides (a dangling link is a plain "exists").
  if (exists && ::stat(path.c_str(), &target) == 0) {
    if (S_ISDIR(target.st_mode)) refuse(path, "is a directory");
    // A device, FIFO or socket is not replaced (it would be: the output is renamed over it).
    if (!S_ISREG(target.st_mode)) refuse(path, "is not a regular file (a device, FIFO or socket)");
  }
  // The temporary, the lock and the renames all need the directory, not just the file.
  if (::access(dir.c_str(), W_OK | X_OK) != 0) refuse(path, "directory '" + dir + "' is not writable");
  if (exists && !overwrite) refuse(path, "the file already exists (use -f/--force to replace it)");
}

Fd::Fd(Fd&& o) noexcept : fd_(std::exchange(o.fd_, -1)) {}

Fd& Fd::operator=(Fd&& o) noexcept {
  if (this != &o) {
    reset();
    fd_ = std::exchange(o.fd_, -1);
  }
  return *this;
}

void Fd::reset() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

std::string read_lock_holder(const std::string& output, std::string* error) {
  const std::string path = lock_path_for(output);
  Fd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW));
  if (!fd) {
    if (error) *error = error_text(errno);
    return {};
  }
  char text[320] = {};
  const ssize_t got = ::pread(fd.get(), text, sizeof text - 1, 0);
  if (got < 0 && error) *error = error_text(errno);
  std::string holder = got > 0 ? std::string(text, static_cast<std::size_t>(got)) : std::string();
  while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' ')) holder.pop_back();
  return holder;
}

OutputLock::OutputLock(const std::string& output) : path_(lock_path_for(output)) {
  // The lock file is removed by the run that held it; a run that opened it just before that
  // would hold a lock on a file nobody else can find. So after locking, the path must still
  // name the locked file, else the new one is taken.
  for (int attempt = 0; attempt < 100; ++attempt) {
    Fd fd(::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644));
    if (!fd) {
      const int e = errno;
      throw std::runtime_error("sphark::io: cannot create lock file '" + path_ + "': " + error_text(e));
    }
    if (::flock(fd.get(), LOCK_EX | LOCK_NB) != 0) {
      const int e = errno;
      if (e != EWOULDBLOCK)
        throw std::runtime_error("sphark::io: cannot lock '" + path_ + "': " + error_text(e));
      const std::string holder = read_lock_holder(output);
      throw std::runtime_error("sphark::io: '" + output + "': another run is writing this output" +
                               (holder.empty() ? std::string() : " (process " + holder + ")") +
                               ", it holds the lock '" + path_ + "'; wait for it to end or choose another output");
    }
    struct stat locked {}, named {};
    if (::fstat(fd.get(), &locked) == 0 && ::stat(path_.c_str(), &named) == 0 && locked.st_dev == named.st_dev &&
        locked.st_ino == named.st_ino) {
      // The holder's process id and host, for the message of a refused run (the lock is what
      // counts) and for the other ranks of this run (SnapshotWriter).
      char host[256] = {};
      if (::gethostname(host, sizeof host - 1) != 0) host[0] = '\0';
      holder_ = std::to_string(::getpid()) + (host[0] ? std::string(" on ") + host : std::string());
      const std::string text = holder_ + "\n";
      if (::ftruncate(fd.get(), 0) == 0 && ::pwrite(fd.get(), text.data(), text.size(), 0) < 0) {
        // Only informative: a lock file without the holder still locks.
      }
      fd_ = std::move(fd);
      return;
    }
  }
  throw std::runtime_error("sphark::io: cannot lock '" + path_ + "': it keeps being replaced");
}

OutputLock& OutputLock::operator=(OutputLock&& o) noexcept {
  if (this != &o) {
    release();
    path_ = std::move(o.path_);
    holder_ = std::move(o.holder_);
    fd_ = std::move(o.fd_);
  }
  return *this;
}

void OutputLock::release() noexcept {
  if (!fd_) return;
  ::unlink(path_.c_str());
  fd_.reset();
}

std::string reserve_space(int fd, std::uint64_t end) {
  if (const std::uint64_t limit = file_size_limit(); limit != 0 && end > limit)
    return error_text(EFBIG) + " (the file would need " + bytes_text(end) + ", the size limit is " +
           bytes_text(limit) + ")";
  // FALLOC_FL_KEEP_SIZE: the blocks are the file's, its size (what HDF5 and readers see) is not
  // changed, so a writer killed before it uses them leaves an ordinary file.
  if (::fallocate(fd, FALLOC_FL_KEEP_SIZE, 0, static_cast<off_t>(end)) != 0) {
    const int e = errno;
    if (e == EOPNOTSUPP || e == ENOSYS) return {};
    return error_text(e) + " (the file would need " + bytes_text(end) + ")";
  }
  return {};
}

void release_reserved_space(int fd) noexcept {
  struct stat st {};
  // Truncating to the current size frees blocks allocated past it.
  if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && ::ftruncate(fd, st.st_size) != 0) {
    // Best effort: the blocks stay allocated, the data is intact.
  }
}

void check_free_space(const std::string& path, std::uint64_t bytes) {
  if (const std::uint64_t limit = file_size_limit(); limit != 0 && bytes > limit)
    refuse(path, error_text(EFBIG) + " (the file needs at least " + bytes_text(bytes) + ", the size limit is " +
                     bytes_text(limit) + ")");
  struct statvfs fs {};
  if (::statvfs(directory_of(path).c_str(), &fs) != 0) return;
  const std::uint64_t blocks = ::geteuid() == 0 ? fs.f_bfree : fs.f_bavail;
  const std::uint64_t free_bytes = blocks * fs.f_frsize;
  if (free_bytes < bytes)
    refuse(path, error_text(ENOSPC) + " (" + bytes_text(free_bytes) + " free, at least " + bytes_text(bytes) +
                     " needed)");
}

void rename_into_place(const std::string& from, const std::string& to, bool replace) {
  const auto fail = [&](int e) {
    throw std::runtime_error("sphark::io: '" + to + "': cannot rename '" + from + "' to it: " +
                             (e == EEXIST ? std::string("the file already exists (created meanwhile by another "
                                                        "program; use -f/--force to replace it)")
                                          : error_text(e)));
  };
  if (replace) {
    if (::rename(from.c_str(), to.c_str()) != 0) fail(errno);
    return;
  }
  if (::renameat2(AT_FDCWD, from.c_str(), AT_FDCWD, to.c_str(), RENAME_NOREPLACE) == 0) return;
  if (errno != EINVAL && errno != ENOSYS) fail(errno);
  // A file system without RENAME_NOREPLACE: link(2) fails on an existing target as well.
  if (::link(from.c_str(), to.c_str()) != 0) fail(errno);
  ::unlink(from.c_str());
}

void remove_file(const std::string& path) noexcept { ::unlink(path.c_str()); }

}  // namespace sphark::io::detail
