// Isolated reads (include/sphark/io/isolated_read.hpp): the file is first read in a forked
// child, so that what libhdf5 does on a corrupt file (reads past its buffers, crashes, loops,
// loses memory) happens to the child, and the process answers with one line.
#include "sphark/io/isolated_read.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <exception>
#include <new>

#include "isolated_read.hpp"

namespace sphark::io {

namespace {
std::atomic<bool> isolated{false};

// The child's report: the message, written whole before _exit.
[[noreturn]] void child_exit(int fd, const char* message, int status) {
  std::size_t left = std::strlen(message);
  while (left > 0) {
    const ssize_t n = ::write(fd, message, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    message += n;
    left -= static_cast<std::size_t>(n);
  }
  // _exit: no exit handlers, no stdio flush, no leak check of a sanitizer — what libhdf5
  // lost goes with the process, and nothing of the parent's state is run twice.
  ::_exit(status);
}

std::string signal_words(int sig) {
  const char* name = ::strsignal(sig);
  return "signal " + std::to_string(sig) + (name ? std::string(", ") + name : std::string());
}
}  // namespace

void set_isolated_reads(bool on) { isolated.store(on); }
bool isolated_reads() { return isolated.load(); }

namespace detail {

namespace {
thread_local bool inside = false;
}
bool in_isolated_read() { return inside; }
InIsolatedRead::InIsolatedRead() : outer_(inside) { inside = true; }
InIsolatedRead::~InIsolatedRead() { inside = outer_; }

std::optional<std::string> read_in_child(const std::string& path_words, std::uintmax_t file_bytes,
                                         const std::function<void()>& read, const ChildReadLimits& limits) {
  // The child's messages made before it exists: after a std::bad_alloc it must not allocate.
  const std::string no_memory = path_words + ": not enough memory to read the file";
  const std::string failed = path_words + ": reading the file failed";
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) return std::nullopt;
  const pid_t pid = ::fork();
  if (pid < 0) {  // no child (e.g. no memory to map one): read as without isolation
    ::close(fds[0]);
    ::close(fds[1]);
    return std::nullopt;
  }
  if (pid == 0) {
    ::close(fds[0]);
    // The child's own diagnostics (a sanitizer's report, libhdf5's) are not the user's: the
    // parent says in one line what happened.
    if (const int null = ::open("/dev/null", O_WRONLY); null >= 0) ::dup2(null, STDERR_FILENO);
    // A crash is the child's own: the handlers the process may have (a test framework's, a
    // sanitizer's) are not run, the parent sees the signal.
    for (const int sig : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT}) ::signal(sig, SIG_DFL);
    // Nor is a stop request (the CLI's handlers, run_command.cpp): Ctrl-C ends a read that
    // libhdf5 may loop in at once, and the parent says it was interrupted. Ignored stays ignored.
    for (const int sig : {SIGINT, SIGTERM, SIGHUP, SIGXCPU})
      if (struct sigaction old {}; ::sigaction(sig, nullptr, &old) == 0 && old.sa_handler != SIG_IGN) ::signal(sig, SIG_DFL);
    try {
      read();
    } catch (const std::bad_alloc&) {
      child_exit(fds[1], no_memory.c_str(), 2);
    } catch (const std::exception& e) {
      child_exit(fds[1], e.what(), 2);
    } catch (...) {
      child_exit(fds[1], failed.c_str(), 2);
    }
    child_exit(fds[1], "", 0);
  }
  ::close(fds[1]);

  const double allowed = limits.seconds + static_cast<double>(file_bytes) / limits.bytes_per_second;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(allowed);
  std::string message;
  bool timed_out = false;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      timed_out = true;
      break;
    }
    pollfd p{fds[0], POLLIN, 0};
    const int ready = ::poll(&p, 1, static_cast<int>(std::min<long long>(left.count(), 1000)));
    if (ready < 0 && errno == EINTR) continue;
    if (ready < 0) {  // the child cannot be watched: stop it, read as without isolation
      ::close(fds[0]);
      ::kill(pid, SIGKILL);
      while (::waitpid(pid, nullptr, 0) < 0 && errno == EINTR) {
      }
      return std::nullopt;
    }
    if (ready == 0) continue;
    char buffer[4096];
    const ssize_t n = ::read(fds[0], buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // end of file: the child has exited (or closed its end)
    message.append(buffer, static_cast<std::size_t>(n));
  }
  ::close(fds[0]);
  if (timed_out) ::kill(pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (timed_out)
    return path_words + ": reading the file did not end within " + std::to_string(static_cast<long>(std::ceil(allowed))) +
           " s (libhdf5 can loop on a corrupt file): the file is refused";
  if (WIFSIGNALED(status) && (WTERMSIG(status) == SIGINT || WTERMSIG(status) == SIGTERM || WTERMSIG(status) == SIGHUP))
    return path_words + ": reading the file was interrupted (" + signal_words(WTERMSIG(status)) + ")";
  if (WIFSIGNALED(status))
    return path_words + ": reading the file crashed libhdf5 (" + signal_words(WTERMSIG(status)) +
           "): the file is corrupt";
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return std::nullopt;
  if (!message.empty()) return message;
  return path_words + ": reading the file failed inside libhdf5 (exit status " +
         std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + "): the file is corrupt";
}

}  // namespace detail
}  // namespace sphark::io
