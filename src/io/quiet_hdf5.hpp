#pragma once
// Internal to src/io: HDF5 prints its error stack on every failed call unless told not to;
// sphark reports its own one-line messages. A QuietHdf5 turns the automatic printing off for
// its scope and restores what was set before (the writer and the initial-condition reader).
#include <hdf5.h>

#include <cstdlib>
#include <exception>

namespace sphark::io {

// libhdf5 1.10 does not release everything on some of its error paths: after a failed
// H5Fopen of a corrupt file (tests/fuzz/findings/hdf5_huge_allocation.fuzz) blocks of its
// free lists stay allocated, and at exit its H5_term_library, finding them in use after 100
// rounds, prints "HDF5: infinite loop closing library" and the list of its interfaces — when
// its automatic error printing is on, the default that QuietHdf5 restores. The blocks go with
// the process; the line after sphark's own message is noise. So once sphark's I/O has failed,
// an exit handler turns the printing off: handlers run in the reverse order of their
// registration, and HDF5 registered its own when it was initialised, before this failure.
inline void quiet_hdf5_exit_report() {
  static const bool registered = std::atexit([] { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }) == 0;
  (void)registered;
}

class QuietHdf5 {
 public:
  QuietHdf5() : exceptions_(std::uncaught_exceptions()) {
    if (H5Eget_auto2(H5E_DEFAULT, &func_, &data_) < 0) {
      func_ = nullptr;
      data_ = nullptr;
    }
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietHdf5() {
    H5Eset_auto2(H5E_DEFAULT, func_, data_);
    if (std::uncaught_exceptions() > exceptions_) quiet_hdf5_exit_report();  // left by a failure
  }
  QuietHdf5(const QuietHdf5&) = delete;
  QuietHdf5& operator=(const QuietHdf5&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
  int exceptions_;
};

}  // namespace sphark::io
