/* A C solver on sphark's C API across MPI ranks (sphark/sphark_mpi.h), in one of two ways:
 *   own      its own explicit-midpoint Runge–Kutta (the paper's RK2 (13)–(21)) on an MPIPlusX
 *            vector over each rank's state, calling the Rhs on every rank together, with the
 *            global CFL step of sphark_step_towards;
 *   advance  the case's integrator (sphark_advance), which also moves particles between ranks.
 * Snapshots (one file, written by rank 0) at the case's output times.
 *
 *   mpirun -np P consumer_mpi own|advance CASE OUTPUT.h5 [KEY=VALUE ...]
 */
#include <mpi.h>
#include <nvector/nvector_mpiplusx.h>
#include <nvector/nvector_serial.h>
#include <sphark/sphark_mpi.h>
#include <stdio.h>
#include <string.h>
#include <sundials/sundials_context.h>

static int stop(sphark_system* s, int status, const char* what) {
  if (sphark_rank(s) == 0) fprintf(stderr, "consumer_mpi: %s: %s: %s\n", what, sphark_status_string(status), sphark_last_error());
  return 1;
}

/* The midpoint rule from 0 to each output time on the rank's state; 0 or 1. */
static int own_integrator(sphark_system* s, long* steps) {
  MPI_Comm comm = MPI_COMM_WORLD;
  SUNContext ctx = NULL;
  SUNContext_Create(&comm, &ctx);
  const size_t n = sphark_state_size(s);
  N_Vector local = N_VNew_Serial((sunindextype)n, ctx);
  N_Vector y = N_VMake_MPIPlusX(comm, local, ctx), f0 = N_VClone(y), f1 = N_VClone(y), mid = N_VClone(y);
  double* data_y = N_VGetArrayPointer(N_VGetLocalVector_MPIPlusX(y));
  sphark_get_state(s, data_y, n);
  sphark_rhs_fn rhs = sphark_rhs_function();
  void* data = sphark_rhs_user_data(s);
  double t = 0.0;
  int failed = 0;
  for (size_t k = 0; k < sphark_output_count(s) && !failed; ++k) {
    const double t_out = sphark_output_time(s, k);
    while (t < t_out) { /* the same t and dt on every rank: the step limits are global */
      if (rhs(t, y, f0, data) != 0) {
        if (sphark_rank(s) == 0) fprintf(stderr, "consumer_mpi: refused state: %s\n", sphark_rhs_failure(s));
        failed = 1;
        break;
      }
      const double dt = sphark_step_towards(s, t, t_out);
      N_VLinearSum(1.0, y, 0.5 * dt, f0, mid);
      if (rhs(t + 0.5 * dt, mid, f1, data) != 0) {
        if (sphark_rank(s) == 0) fprintf(stderr, "consumer_mpi: refused state: %s\n", sphark_rhs_failure(s));
        failed = 1;
        break;
      }
      N_VLinearSum(1.0, y, dt, f1, y);
      t += dt;
      ++*steps;
    }
    if (failed) break;
    int status = sphark_set_state(s, data_y, n, t);
    if (status == SPHARK_OK) status = sphark_write_snapshot(s, *steps);
    if (status != SPHARK_OK) failed = stop(s, status, "snapshot");
  }
  N_VDestroy(f0);
  N_VDestroy(f1);
  N_VDestroy(mid);
  N_VDestroy(y);
  N_VDestroy(local);
  SUNContext_Free(&ctx);
  return failed;
}

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  if (argc < 4 || (strcmp(argv[1], "own") != 0 && strcmp(argv[1], "advance") != 0)) {
    fprintf(stderr, "usage: mpirun -np P consumer_mpi own|advance CASE OUTPUT.h5 [KEY=VALUE ...]\n");
    MPI_Finalize();
    return 2;
  }
  sphark_system* s = sphark_create_mpi(argv[2], (const char* const*)(argv + 4), argc - 4, MPI_COMM_WORLD);
  if (!s) { /* on every rank */
    int rank = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    if (rank == 0) fprintf(stderr, "consumer_mpi: %s\n", sphark_last_error());
    MPI_Finalize();
    return 2;
  }
  const size_t total = sphark_global_particle_count(s);
  int failed = 0;
  long steps = 0;
  int status = sphark_open_output(s, argv[3], 1);
  if (status == SPHARK_OK) status = sphark_write_snapshot(s, 0);
  if (status != SPHARK_OK) {
    failed = stop(s, status, "output");
  } else if (strcmp(argv[1], "own") == 0) {
    failed = own_integrator(s, &steps);
  } else {
    for (size_t k = 0; k < sphark_output_count(s) && !failed; ++k) {
      status = sphark_advance(s, sphark_output_time(s, k));
      if (status == SPHARK_OK) status = sphark_write_snapshot(s, sphark_step_count(s));
      if (status != SPHARK_OK) failed = stop(s, status, "advance");
    }
    steps = sphark_step_count(s);
  }
  if (!failed && (status = sphark_close_output(s)) != SPHARK_OK) failed = stop(s, status, "close");
  if (!failed && sphark_rank(s) == 0)
    printf("consumer_mpi %s: %zu particles on %d ranks, D = %d, %ld steps, t = %g -> %s\n", argv[1], total,
           sphark_rank_count(s), sphark_dimension(s), steps, sphark_time(s), argv[3]);
  sphark_destroy(s);
  MPI_Finalize();
  return failed;
}
