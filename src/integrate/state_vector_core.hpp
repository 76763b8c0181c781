// sphark's N_Vector (include/sphark/integrate/vectors.hpp, state_vector.cpp): what the
// operations of every instruction set share — the content of a vector, the queue of deferred
// element-wise operations of a family, timing — and the entry points of the three builds of the
// operations (state_vector_ops.hpp). Internal to the library. Everything here is compiled for
// the baseline instruction set (it is included before any target pragma).
#pragma once

#include <sundials/sundials_nvector.h>
#include <omp.h>

#include <chrono>
#include <cstddef>
#include <memory>
#include <vector>

#include "sphark/integrate/vectors.hpp"

namespace sphark::state_vector {

using Clock = std::chrono::steady_clock;

// Values per reduction block, and below which an operation stays on one thread (a parallel
// region costs microseconds; at ~30000 particles two serial linear sums of an rk2 step were 7%
// of a two-thread run).
constexpr std::size_t block = std::size_t{1} << 15;
constexpr std::size_t min_parallel = std::size_t{1} << 15;

// Values per chunk of a queue's run: the vectors of a CVODE step at order 5 (~12), 16 KiB each,
// stay in a core's L2 cache from one queued operation to the next.
constexpr std::size_t chunk = 2048;

// The queued element-wise operations of one family (see the top), in order. An operation is
// its element loop's body, f(i) for i in a range, copied here (trivially copyable lambdas of a
// few pointers and numbers).
struct Pending {
  static constexpr std::size_t capacity = 48;
  static constexpr std::size_t bytes = 96;
  struct Op {
    void (*run)(const void* f, std::size_t begin, std::size_t end);
    alignas(alignof(std::max_align_t)) unsigned char f[bytes];
  };
  std::size_t length = 0;  // of every vector of the family
  int threads = 1;
  std::size_t count = 0;
  VectorTimes* times = nullptr;
  Op ops[capacity];
};

struct Content {
  std::size_t length = 0;
  double* data = nullptr;
  bool own = false;
  int threads = 0;
  std::shared_ptr<VectorTimes> times;
  std::shared_ptr<Pending> pending;  // shared by the family
  std::vector<double> partial;       // block sums (scratch, reused)
  // error_weights' one pass, of the instruction set of the vector's operations.
  bool (*weights)(N_Vector y, double rtol, double atol, N_Vector w) = nullptr;
};

inline Content* C(N_Vector v) { return static_cast<Content*>(v->content); }
inline std::size_t N(N_Vector v) { return C(v)->length; }

// Runs the queued operations of a family, chunk by chunk, on the family's threads
// (state_vector.cpp); settle runs those of v's family.
void run_pending(Pending& p);
inline void settle(N_Vector v) {
  if (Pending* p = C(v)->pending.get(); p && p->count > 0) run_pending(*p);
}

// The data, its queued operations done first (every reading of a value goes through D), and
// the data as it is (for an operation that is queued behind them, or that settled first).
inline double* D(N_Vector v) {
  settle(v);
  return C(v)->data;
}
inline double* R(N_Vector v) { return C(v)->data; }

inline int threads_for(N_Vector v) {
  const std::size_t n = N(v);
  if (n < min_parallel) return 1;
  const int t = C(v)->threads;
  return t > 0 ? t : omp_get_max_threads();
}

// Times one operation (the outermost: an operation calling another is not counted twice).
class Timed {
 public:
  explicit Timed(N_Vector v) : times_(C(v)->times.get()) {
    if (times_ && times_->depth++ == 0) t0_ = Clock::now();
  }
  ~Timed() {
    if (times_ && --times_->depth == 0) {
      times_->seconds += std::chrono::duration<double>(Clock::now() - t0_).count();
      ++times_->calls;
    }
  }
  Timed(const Timed&) = delete;
  Timed& operator=(const Timed&) = delete;

 private:
  VectorTimes* times_;
  Clock::time_point t0_{};
};

// The operations every build shares (state_vector.cpp).
N_Vector_ID get_id(N_Vector v);
N_Vector clone(N_Vector w);
N_Vector clone_empty(N_Vector w);
void destroy(N_Vector v);
void space(N_Vector v, sunindextype* lrw, sunindextype* liw);
double* get_data(N_Vector v);
void set_data(double* data, N_Vector v);
void* get_communicator(N_Vector v);
sunindextype get_length(N_Vector v);

// One build of the operations (state_vector_ops.hpp): `attach` fills a vector's table with them
// (and the shared ones), `weights` is error_weights' pass. The AVX2 and AVX-512 builds are called
// only on a CPU that has the instruction set.
#define SPHARK_STATE_VECTOR_BUILD(isa)                                      \
  namespace isa {                                                           \
  void attach(N_Vector_Ops o);                                              \
  bool weights(N_Vector y, double rtol, double atol, N_Vector w);           \
  }
SPHARK_STATE_VECTOR_BUILD(baseline)
SPHARK_STATE_VECTOR_BUILD(avx2)
SPHARK_STATE_VECTOR_BUILD(avx512)
#undef SPHARK_STATE_VECTOR_BUILD

}  // namespace sphark::state_vector
