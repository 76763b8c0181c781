#pragma once
// Internal to src/io: HDF5 prints its error stack on every failed call unless told not to;
// sphark reports its own one-line messages. A QuietHdf5 turns the automatic printing off for
// its scope and restores what was set before (the writer and the initial-condition reader).
#include <hdf5.h>

namespace sphark::io {

class QuietHdf5 {
 public:
  QuietHdf5() {
    if (H5Eget_auto2(H5E_DEFAULT, &func_, &data_) < 0) {
      func_ = nullptr;
      data_ = nullptr;
    }
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietHdf5() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }
  QuietHdf5(const QuietHdf5&) = delete;
  QuietHdf5& operator=(const QuietHdf5&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

}  // namespace sphark::io
