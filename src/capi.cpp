// The C API (include/sphark/sphark.h, and sphark_mpi.h when built with MPI) over the C++
// library: every entry point catches and turns exceptions into a status and a thread-local
// message; on several ranks the collective ones agree on any rank's failure first.
#include "sphark/sphark.h"
#ifdef SPHARK_HAVE_MPI
#include "sphark/sphark_mpi.h"
#endif

#include <exception>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "sphark/config.hpp"
#include "sphark/io/hdf5_output.hpp"
#include "sphark/rhs.hpp"
#include "sphark/run.hpp"
#include "sphark/simulation.hpp"
#include "sphark/timestep.hpp"
#include "parallel/every_rank.hpp"

// The C handle: the scene's simulation (set-up, system, the case's integrator); the held state
// is the simulation's.
struct sphark_system {
  sphark::Scene scene;
  sphark::parallel::Communicator comm;  // one process for sphark_create
  std::unique_ptr<sphark::Simulation> sim;
  std::optional<sphark::io::SnapshotWriter> output;  // rank 0's
  bool output_open = false;                          // on every rank: rank 0 holds an output
  std::string failure;  // storage for sphark_rhs_failure
};

namespace {

thread_local std::string last_error;

int fail(int status, const std::string& message) {
  last_error = message;
  return status;
}

// Runs f, mapping exceptions to statuses.
template <class F>
int guarded(F&& f) {
  try {
    return f();
  } catch (const sphark::CaseError& e) {
    return fail(SPHARK_ERR_CASE, e.what());
  } catch (const std::invalid_argument& e) {
    return fail(SPHARK_ERR_ARGUMENT, e.what());
  } catch (const std::runtime_error& e) {
    return fail(SPHARK_ERR_IO, e.what());
  } catch (const std::exception& e) {
    return fail(SPHARK_ERR_INTERNAL, e.what());
  } catch (...) {
    return fail(SPHARK_ERR_INTERNAL, "unknown error");
  }
}

bool check_system(const sphark_system* s) {
  if (s) return true;
  last_error = "sphark: NULL system";
  return false;
}

// sphark_create on `comm`: each rank reads the case, and all agree on its errors before the
// simulation's collective set-up (whose refusals are the same on every rank).
sphark_system* create(const char* case_path, const char* const* overrides, int n_overrides,
                      const sphark::parallel::Communicator& comm) {
  std::unique_ptr<sphark_system> s;
  const int status = guarded([&] {
    if (!case_path) return fail(SPHARK_ERR_ARGUMENT, "sphark_create: NULL case path");
    std::vector<std::string> sets;
    for (int i = 0; i < n_overrides; ++i)
      if (overrides && overrides[i]) sets.emplace_back(overrides[i]);
    auto sys = std::make_unique<sphark_system>();
    sys->comm = comm;
    sphark::parallel::on_every_rank(comm, [&] { sys->scene = sphark::load_scene(case_path, sets); });
    // As `sphark run`: walls, inflow, ...; decomposed on several ranks.
    sys->sim = std::make_unique<sphark::Simulation>(sys->scene, 0, std::nullopt, comm);
    s = std::move(sys);
    return int{SPHARK_OK};
  });
  if (status != SPHARK_OK) return nullptr;
  last_error.clear();
  return s.release();
}

}  // namespace

extern "C" {

sphark_system* sphark_create(const char* case_path, const char* const* overrides, int n_overrides) {
  return create(case_path, overrides, n_overrides, sphark::parallel::Communicator{});
}

#ifdef SPHARK_HAVE_MPI
sphark_system* sphark_create_mpi(const char* case_path, const char* const* overrides, int n_overrides, MPI_Comm comm) {
  if (comm == MPI_COMM_NULL) {
    fail(SPHARK_ERR_ARGUMENT, "sphark_create_mpi: MPI_COMM_NULL");
    return nullptr;
  }
  int initialised = 0;
  MPI_Initialized(&initialised);
  if (!initialised) {
    fail(SPHARK_ERR_ARGUMENT, "sphark_create_mpi: MPI is not initialised (call MPI_Init first)");
    return nullptr;
  }
  return create(case_path, overrides, n_overrides, sphark::parallel::Communicator(comm));
}

size_t sphark_global_particle_count(const sphark_system* s) {
  if (!check_system(s)) return 0;
  const auto n = static_cast<long long>(s->sim->system().particle_count());
  return s->sim->system().distributed() ? static_cast<size_t>(s->comm.sum(n)) : static_cast<size_t>(n);
}

int sphark_rank(const sphark_system* s) { return check_system(s) ? s->comm.rank() : 0; }
int sphark_rank_count(const sphark_system* s) { return check_system(s) ? s->comm.size() : 0; }
#endif

void sphark_destroy(sphark_system* s) {
  if (!s) return;
  if (s->output) guarded([&] {
      s->output->close();
      return int{SPHARK_OK};
    });
  delete s;
}

const char* sphark_last_error(void) { return last_error.c_str(); }

const char* sphark_status_string(int status) {
  switch (status) {
    case SPHARK_OK: return "ok";
    case SPHARK_ERR_RUN: return "integration stopped";
    case SPHARK_ERR_CASE: return "bad case file";
    case SPHARK_ERR_IO: return "output error";
    case SPHARK_ERR_ARGUMENT: return "bad argument";
    case SPHARK_ERR_INTERNAL: return "internal error";
    default: return "unknown status";
  }
}

int sphark_dimension(const sphark_system* s) { return check_system(s) ? s->scene.dimension : 0; }
size_t sphark_particle_count(const sphark_system* s) { return check_system(s) ? s->sim->system().particle_count() : 0; }
size_t sphark_state_size(const sphark_system* s) { return check_system(s) ? s->sim->system().state_size() : 0; }
double sphark_gamma(const sphark_system* s) { return check_system(s) ? s->scene.gamma : 0.0; }
double sphark_smoothing_length(const sphark_system* s) { return check_system(s) ? s->sim->system().h() : 0.0; }

sphark_rhs_fn sphark_rhs_function(void) { return &sphark::rhs; }

void* sphark_rhs_user_data(sphark_system* s) {
  // sphark::rhs expects an OdeSystem*: convert explicitly (SphSystem derives from it).
  return check_system(s) ? static_cast<sphark::OdeSystem*>(&s->sim->system()) : nullptr;
}

const char* sphark_rhs_failure(const sphark_system* s) {
  if (!check_system(s)) return "";
  auto* self = const_cast<sphark_system*>(s);
  const auto& f = s->sim->system().failure();
  self->failure = f ? "particle id " + std::to_string(f->particle_id) + ": " + f->reason + " at t = " +
                          std::to_string(f->time)
                    : std::string();
  return self->failure.c_str();
}

int sphark_get_state(const sphark_system* s, double* y, size_t n) {
  if (!check_system(s)) return SPHARK_ERR_ARGUMENT;
  const auto state = s->sim->state();
  if (!y || n != state.size())
    return fail(SPHARK_ERR_ARGUMENT, "sphark_get_state: " + std::string(y ? "" : "NULL ") + "array of " +
                                         std::to_string(n) + " values, the state has " + std::to_string(state.size()));
  std::copy(state.begin(), state.end(), y);
  return SPHARK_OK;
}

int sphark_set_state(sphark_system* s, const double* y, size_t n, double t) {
  if (!check_system(s)) return SPHARK_ERR_ARGUMENT;
  const std::size_t size = s->sim->state().size();
  if (!y || n != size)
    return fail(SPHARK_ERR_ARGUMENT, "sphark_set_state: " + std::string(y ? "" : "NULL ") + "array of " +
                                         std::to_string(n) + " values, the state has " + std::to_string(size));
  return guarded([&] {
    s->sim->set_state(std::span<const double>(y, n), t);
    return int{SPHARK_OK};
  });
}

double sphark_time(const sphark_system* s) { return check_system(s) ? s->sim->time() : 0.0; }
long sphark_step_count(const sphark_system* s) { return check_system(s) ? s->sim->step() : 0; }
double sphark_courant(const sphark_system* s) { return check_system(s) ? s->scene.integrator.courant_number : 0.0; }

double sphark_cfl_step(const sphark_system* s) {
  return check_system(s) ? sphark::cfl_step(s->sim->system().last_limits(), s->scene.integrator.courant_number) : 0.0;
}

int sphark_advance(sphark_system* s, double t_end) {
  if (!check_system(s)) return SPHARK_ERR_ARGUMENT;
  if (!(t_end >= s->sim->time()))
    return fail(SPHARK_ERR_ARGUMENT, "sphark_advance: t_end = " + std::to_string(t_end) + " is before the current time " +
                                         std::to_string(s->sim->time()));
  return guarded([&] {
    try {
      s->sim->advance_to(t_end);
    } catch (const sphark::IntegrationError& e) {
      return fail(SPHARK_ERR_RUN, sphark::describe_failure(e, 0));
    }
    return int{SPHARK_OK};
  });
}

double sphark_step_towards(const sphark_system* s, double t, double t_stop) {
  return check_system(s) ? sphark::step_towards(t, t_stop, sphark_cfl_step(s)) : 0.0;
}

size_t sphark_output_count(const sphark_system* s) { return check_system(s) ? s->scene.output.times.size() : 0; }

double sphark_output_time(const sphark_system* s, size_t k) {
  if (!check_system(s) || k >= s->scene.output.times.size()) return std::numeric_limits<double>::quiet_NaN();
  return s->scene.output.times[k];
}

int sphark_open_output(sphark_system* s, const char* path, int overwrite) {
  if (!check_system(s)) return SPHARK_ERR_ARGUMENT;
  return guarded([&] {
    const std::string file = path                       ? std::string(path)
                             : !s->scene.output.file.empty() ? s->scene.output.file
                                                             : s->scene.name + ".h5";
    s->output.reset();
    s->output_open = false;
    sphark::parallel::on_every_rank(s->comm, [&] {  // the one file, every rank's rows (parallel HDF5)
      s->output.emplace(file, s->scene.dimension, s->scene.gamma, s->scene.case_text, overwrite != 0, s->comm);
    });
    s->output_open = true;
    return int{SPHARK_OK};
  });
}

int sphark_write_snapshot(sphark_system* s, long step) {
  if (!check_system(s)) return SPHARK_ERR_ARGUMENT;
  if (!s->output_open)  // the same on every rank (open_output agreed on it)
    return fail(SPHARK_ERR_ARGUMENT, "sphark_write_snapshot: no output open (sphark_open_output)");
  return guarded([&] {
    sphark::parallel::on_every_rank(s->comm, [&] {  // collective when decomposed
      sphark::write_state_snapshot(*s->output, s->sim->system(), s->sim->state(), s->sim->time(), step);
    });
    return int{SPHARK_OK};
  });
}

int sphark_close_output(sphark_system* s) {
  if (!check_system(s)) return SPHARK_ERR_ARGUMENT;
  return guarded([&] {
    sphark::parallel::on_every_rank(s->comm, [&] {
      if (s->output) s->output->close();
    });
    s->output.reset();
    s->output_open = false;
    return int{SPHARK_OK};
  });
}

}  // extern "C"
