// The communicator (include/sphark/parallel/communicator.hpp).
#include "sphark/parallel/communicator.hpp"

#include <algorithm>
#include <cstdlib>
#include <initializer_list>
#include <stdexcept>
#include <vector>

namespace sphark::parallel {

std::string more_than_one_rank_message(int size) {
  return "launched on " + std::to_string(size) +
         " MPI ranks: only `sphark run` is domain-decomposed (issue 13); the other commands need domain decomposition "
         "of their own, not implemented: run them on one rank (without mpirun, or mpirun -np 1), with --threads for "
         "the cores of one node";
}

bool launched_by_mpi() {
  // Open MPI's mpirun, PMIx launchers (srun --mpi=pmix, prterun), PMI-1/2 ones (MPICH's hydra,
  // srun --mpi=pmi2).
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"})
    if (std::getenv(name)) return true;
  return false;
}

LauncherRanks launcher_ranks() {
  auto first = [](std::initializer_list<const char*> names) -> int {
    for (const char* name : names)
      if (const char* v = std::getenv(name)) return std::atoi(v);
    return -1;
  };
  LauncherRanks r;
  r.size = std::max(0, first({"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "SLURM_NTASKS"}));
  r.rank = std::max(0, first({"OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_RANK", "SLURM_PROCID"}));
  return r;
}

#ifdef SPHARK_HAVE_MPI

namespace {

bool mpi_active() {
  int initialised = 0, finalised = 0;
  MPI_Initialized(&initialised);
  MPI_Finalized(&finalised);
  return initialised && !finalised;
}

template <class T>
T all_reduce(const Communicator& c, T local, MPI_Datatype type, MPI_Op op) {
  if (!c.is_mpi()) return local;
  T global = local;
  MPI_Allreduce(&local, &global, 1, type, op, c.mpi_comm());
  return global;
}

}  // namespace

Communicator::Communicator(MPI_Comm comm) : comm_(comm), mpi_(true) {
  if (comm == MPI_COMM_NULL || !mpi_active())
    throw std::invalid_argument("sphark::parallel::Communicator: MPI is not initialised or the communicator is MPI_COMM_NULL");
  MPI_Comm_rank(comm_, &rank_);
  MPI_Comm_size(comm_, &size_);
}

Communicator Communicator::world() { return mpi_active() ? Communicator(MPI_COMM_WORLD) : Communicator(); }

double Communicator::min(double local) const { return all_reduce(*this, local, MPI_DOUBLE, MPI_MIN); }
double Communicator::max(double local) const { return all_reduce(*this, local, MPI_DOUBLE, MPI_MAX); }

double Communicator::sum(double local) const {
  if (!mpi_ || size_ == 1) return local;
  // Gathered and added in rank order: the same total on every rank and in every run.
  std::vector<double> all(static_cast<std::size_t>(size_));
  MPI_Allgather(&local, 1, MPI_DOUBLE, all.data(), 1, MPI_DOUBLE, comm_);
  double total = 0.0;
  for (double v : all) total += v;
  return total;
}

long long Communicator::sum(long long local) const { return all_reduce(*this, local, MPI_LONG_LONG, MPI_SUM); }

void Communicator::sum(std::span<double> values) const {
  if (!mpi_ || size_ == 1) return;
  const std::size_t n = values.size();
  std::vector<double> all(n * static_cast<std::size_t>(size_));
  MPI_Allgather(values.data(), static_cast<int>(n), MPI_DOUBLE, all.data(), static_cast<int>(n), MPI_DOUBLE, comm_);
  for (std::size_t k = 0; k < n; ++k) {
    double total = 0.0;
    for (int r = 0; r < size_; ++r) total += all[static_cast<std::size_t>(r) * n + k];
    values[k] = total;
  }
}

void Communicator::broadcast(std::span<double> values, int root) const {
  if (mpi_) MPI_Bcast(values.data(), static_cast<int>(values.size()), MPI_DOUBLE, root, comm_);
}

void Communicator::broadcast(std::string& text, int root) const {
  if (!mpi_) return;
  unsigned long long n = text.size();
  MPI_Bcast(&n, 1, MPI_UNSIGNED_LONG_LONG, root, comm_);
  text.resize(static_cast<std::size_t>(n));
  MPI_Bcast(text.data(), static_cast<int>(n), MPI_CHAR, root, comm_);
}

void Communicator::abort(int status) const {
  if (mpi_) MPI_Abort(comm_, status);
  std::exit(status);
}

Session::Session(int& argc, char**& argv) {
  if (!launched_by_mpi()) return;
  int provided = MPI_THREAD_SINGLE;
  if (MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS)
    throw std::runtime_error("MPI_Init_thread failed (launched by mpirun or srun: check the MPI installation)");
  initialised_ = true;
  if (provided < MPI_THREAD_FUNNELED) {
    MPI_Finalize();
    initialised_ = false;
    throw std::runtime_error(
        "the MPI library does not provide MPI_THREAD_FUNNELED, which the Rhs's OpenMP threads need; use an MPI "
        "built with thread support (Debian's Open MPI has it)");
  }
}

Session::~Session() {
  if (initialised_ && mpi_active()) MPI_Finalize();
}

#else  // built without MPI: the serial communicator only

Communicator Communicator::world() { return Communicator(); }
double Communicator::min(double local) const { return local; }
double Communicator::max(double local) const { return local; }
double Communicator::sum(double local) const { return local; }
long long Communicator::sum(long long local) const { return local; }
void Communicator::sum(std::span<double>) const {}
void Communicator::broadcast(std::span<double>, int) const {}
void Communicator::broadcast(std::string&, int) const {}
void Communicator::abort(int status) const { std::exit(status); }
Session::Session(int&, char**&) {}
Session::~Session() = default;

#endif

}  // namespace sphark::parallel
