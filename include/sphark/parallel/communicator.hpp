// The one place that knows about MPI (issue 13, step 1): who the ranks are, the reductions the
// run needs across them (the CFL step is a global minimum; totals and diagnostics are sums), a
// broadcast and an abort. Built without MPI (SPHARK_HAVE_MPI undefined), or with MPI not
// initialised, a Communicator is the serial one: one rank, every reduction the identity.
//
//   parallel::Session session(argc, argv);         // the command: MPI_Init_thread if launched by mpirun
//   const auto comm = parallel::Communicator::world();
//   const double dt = comm.min(local_dt);          // the same value on every rank
//
// Runs on more than one rank: `sphark run` and Simulation decompose the particles
// (src/parallel/domain.hpp); the other commands refuse them (src/cli/main.cpp).
#pragma once

#include <span>
#include <string>

#ifdef SPHARK_HAVE_MPI
#include <mpi.h>
#endif

namespace sphark::parallel {

class Communicator {
 public:
  // The serial communicator: rank 0 of 1, no MPI call.
  Communicator() = default;
  // MPI_COMM_WORLD when MPI is initialised (and not yet finalised), else the serial one.
  static Communicator world();
#ifdef SPHARK_HAVE_MPI
  // An MPI communicator the caller keeps valid while this object is used; MPI must be initialised.
  explicit Communicator(MPI_Comm comm);
  // MPI_COMM_NULL for the serial communicator.
  MPI_Comm mpi_comm() const { return comm_; }
#endif

  // Whether this is an MPI communicator (possibly of one rank), not the serial fallback.
  bool is_mpi() const { return mpi_; }
  int rank() const { return rank_; }
  int size() const { return size_; }
  bool is_root() const { return rank_ == 0; }

  // Reductions over all ranks; every rank must call them, with its own value.
  double min(double local) const;
  double max(double local) const;
  // Summed in rank order (MPI's reduction order is the implementation's): not bitwise the serial
  // sum of the concatenated values once there are several ranks (DESIGN.md "Under MPI").
  double sum(double local) const;
  long long sum(long long local) const;
  // Element by element, in rank order likewise: `values` become the sums (same size on every rank).
  void sum(std::span<double> values) const;

  // Rank `root`'s values on every rank (the span's size must be the same on all of them).
  void broadcast(std::span<double> values, int root = 0) const;
  // Rank `root`'s text on every rank.
  void broadcast(std::string& text, int root = 0) const;

  // Ends every rank of the communicator with `status` (MPI_Abort), or this process (std::exit)
  // when serial. For a failure the other ranks cannot learn of otherwise; never returns.
  [[noreturn]] void abort(int status) const;

 private:
#ifdef SPHARK_HAVE_MPI
  MPI_Comm comm_ = MPI_COMM_NULL;
#endif
  bool mpi_ = false;
  int rank_ = 0;
  int size_ = 1;
};

// `sphark run` is domain-decomposed (issue 13); the other commands are not and would each run the
// whole problem on every rank. The one text of their refusal (src/cli/main.cpp), for `size` ranks.
std::string more_than_one_rank_message(int size);

// Whether this process was started by an MPI launcher (mpirun/mpiexec, srun with PMIx or PMI):
// the environment variables those set for each rank. Without one, the command does not
// initialise MPI: Open MPI's singleton start-up costs ~0.4 s, for a one-process run that needs
// nothing of it (README "MPI").
bool launched_by_mpi();

// The number of ranks and this process's rank as a launcher's environment gives them
// (OMPI_COMM_WORLD_SIZE/RANK, PMI_SIZE/RANK, PMIX_RANK, SLURM_NTASKS/PROCID); size 0 when it
// gives none. What a sphark built without MPI can know of being started on several ranks.
struct LauncherRanks {
  int size = 0, rank = 0;
};
LauncherRanks launcher_ranks();

// MPI for the lifetime of a program (the command's main): MPI_Init_thread with
// MPI_THREAD_FUNNELED (the Rhs runs OpenMP threads; only the main thread calls MPI) when built
// with MPI and `launched_by_mpi()`, MPI_Finalize when destroyed — on every return from main,
// exceptions included. Otherwise nothing: world() is then the serial communicator.
class Session {
 public:
  Session(int& argc, char**& argv);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
  bool initialised() const { return initialised_; }

 private:
  bool initialised_ = false;
};

}  // namespace sphark::parallel
