/* A C solver on sphark's C API: its own explicit-midpoint Runge–Kutta (the paper's RK2
 * (13)–(21)) written with SUNDIALS serial vectors, calling the Rhs through the function
 * pointer and user data the API hands out, the CFL step from sphark_step_towards, and
 * snapshots through sphark_write_snapshot at the case's output times.
 *
 *   consumer_c CASE OUTPUT.h5 [KEY=VALUE ...]
 */
#include <nvector/nvector_serial.h>
#include <sphark/sphark.h>
#include <stdio.h>
#include <sundials/sundials_context.h>

int main(int argc, char** argv) {
  if (argc < 3) {
    fprintf(stderr, "usage: consumer_c CASE OUTPUT.h5 [KEY=VALUE ...]\n");
    return 2;
  }
  sphark_system* s = sphark_create(argv[1], (const char* const*)(argv + 3), argc - 3);
  if (!s) {
    fprintf(stderr, "consumer_c: %s\n", sphark_last_error());
    return 2;
  }
  SUNContext ctx = NULL;
  SUNContext_Create(NULL, &ctx);
  const size_t n = sphark_state_size(s);
  N_Vector y = N_VNew_Serial((sunindextype)n, ctx), f0 = N_VClone(y), f1 = N_VClone(y), mid = N_VClone(y);
  sphark_get_state(s, N_VGetArrayPointer(y), n);
  sphark_rhs_fn rhs = sphark_rhs_function();
  void* data = sphark_rhs_user_data(s);

  int status = sphark_open_output(s, argv[2], 1);
  if (status == SPHARK_OK) status = sphark_write_snapshot(s, 0);
  double t = 0.0;
  long steps = 0;
  for (size_t k = 0; k < sphark_output_count(s) && status == SPHARK_OK; ++k) {
    const double t_out = sphark_output_time(s, k);
    while (t < t_out) {
      if (rhs(t, y, f0, data) != 0) {
        fprintf(stderr, "consumer_c: refused state: %s\n", sphark_rhs_failure(s));
        return 1;
      }
      const double dt = sphark_step_towards(s, t, t_out);
      N_VLinearSum(1.0, y, 0.5 * dt, f0, mid);
      if (rhs(t + 0.5 * dt, mid, f1, data) != 0) {
        fprintf(stderr, "consumer_c: refused state: %s\n", sphark_rhs_failure(s));
        return 1;
      }
      N_VLinearSum(1.0, y, dt, f1, y);
      t += dt;
      ++steps;
    }
    status = sphark_set_state(s, N_VGetArrayPointer(y), n, t);
    if (status == SPHARK_OK) status = sphark_write_snapshot(s, steps);
  }
  if (status == SPHARK_OK) status = sphark_close_output(s);
  if (status != SPHARK_OK) {
    fprintf(stderr, "consumer_c: %s: %s\n", sphark_status_string(status), sphark_last_error());
    return 1;
  }
  printf("consumer_c: %zu particles, D = %d, %ld steps, t = %g -> %s\n", sphark_particle_count(s),
         sphark_dimension(s), steps, t, argv[2]);
  N_VDestroy(y);
  N_VDestroy(f0);
  N_VDestroy(f1);
  N_VDestroy(mid);
  SUNContext_Free(&ctx);
  sphark_destroy(s);
  return 0;
}
