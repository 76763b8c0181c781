// on_every_rank (internal to the library): a rank's work whose failure every rank must share.
#pragma once

#include <stdexcept>
#include <string>

#include "sphark/scene.hpp"
#include "sphark/parallel/communicator.hpp"

namespace sphark::parallel {

// `f`, work that can fail on some ranks only (rank 0's on the files, whose f does nothing on the
// others), with its failure every rank's: on several ranks each rethrows the exception of the
// lowest failing rank (CaseError, or std::runtime_error with its message) instead of waiting in
// the next collective call for a rank that stopped. Collective.
template <class F>
void on_every_rank(const Communicator& comm, F&& f) {
  if (comm.size() == 1) {
    f();
    return;
  }
  double code = 0.0;  // 0 fine, 1 CaseError, 2 another exception
  std::string message;
  try {
    f();
  } catch (const CaseError& e) {
    code = 1.0;
    message = e.what();
  } catch (const std::exception& e) {
    code = 2.0;
    message = e.what();
  }
  const double worst = comm.max(code);
  if (worst == 0.0) return;
  const int from = static_cast<int>(comm.min(code > 0.0 ? double(comm.rank()) : double(comm.size())));
  comm.broadcast(message, from);
  if (worst == 1.0) throw CaseError(message);
  throw std::runtime_error(message);
}

}  // namespace sphark::parallel
