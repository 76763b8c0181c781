/* The C API of sphark: an SPH system built from a case file, for solvers written in C (or
 * anything with a C FFI), with their own time integrator or the case's (sphark_advance).
 *
 *   sphark_system* s = sphark_create("cases/shock_tube_1d.toml", overrides, n_overrides);
 *   if (!s) { fprintf(stderr, "%s\n", sphark_last_error()); ... }
 *   N_Vector y = N_VNew_Serial(sphark_state_size(s), ctx);
 *   sphark_get_state(s, N_VGetArrayPointer(y), sphark_state_size(s));   initial conditions
 *   ARKStepCreate(sphark_rhs_function(), NULL, 0.0, y, ctx); ARKStepSetUserData(mem, sphark_rhs_user_data(s));
 *   ... after each evaluation at (t, y): dt = sphark_step_towards(s, t, t_stop)  (the CFL step (22))
 *   sphark_set_state(s, N_VGetArrayPointer(y), n, t); sphark_write_snapshot(s, step);
 *   sphark_destroy(s);
 *
 * The state is the one contiguous vector of include/sphark/state.hpp (positions D·n,
 * velocities D·n, density n, internal energy n of the particles that move, then density and
 * energy of the Morris wall particles, if any). Functions returning int give SPHARK_OK (0)
 * or a negative sphark_status; the message of the last failure in the calling thread is
 * sphark_last_error(). Nothing here throws.
 */
#ifndef SPHARK_SPHARK_H
#define SPHARK_SPHARK_H

#include <stddef.h>
#include <sundials/sundials_nvector.h>
#include <sundials/sundials_types.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sphark_system sphark_system;

enum sphark_status {
  SPHARK_OK = 0,
  SPHARK_ERR_RUN = -1,      /* sphark_advance: the integration stopped (the message gives time, step, particle) */
  SPHARK_ERR_CASE = -2,     /* bad case file or override (the message names the key) */
  SPHARK_ERR_IO = -3,       /* output cannot be written */
  SPHARK_ERR_ARGUMENT = -4, /* NULL system, wrong array length, no output open, ... */
  SPHARK_ERR_INTERNAL = -5
};

/* SUNDIALS' right-hand-side signature (ARKRhsFn, CVRhsFn): 0 ok, > 0 recoverable (a
 * non-physical state: the integrator may retry a smaller step), < 0 fatal. */
typedef int (*sphark_rhs_fn)(sunrealtype t, N_Vector y, N_Vector ydot, void* user_data);

/* A system from a case file plus "KEY=VALUE" overrides (as `sphark run --set`); NULL on
 * failure (sphark_last_error() says why). The held state is the initial condition at t = 0. */
sphark_system* sphark_create(const char* case_path, const char* const* overrides, int n_overrides);
void sphark_destroy(sphark_system* s); /* NULL is fine; closes an open output */

/* The message of the last failed call in this thread ("" if none), and a status name. */
const char* sphark_last_error(void);
const char* sphark_status_string(int status);

int sphark_dimension(const sphark_system* s);
size_t sphark_particle_count(const sphark_system* s);
size_t sphark_state_size(const sphark_system* s);
double sphark_gamma(const sphark_system* s);
double sphark_smoothing_length(const sphark_system* s);

/* The Rhs entry point and the user data to pass with it (valid until sphark_destroy). */
sphark_rhs_fn sphark_rhs_function(void);
void* sphark_rhs_user_data(sphark_system* s);
/* Why the last evaluation refused its state ("" if it did not). */
const char* sphark_rhs_failure(const sphark_system* s);

/* The held state (n == sphark_state_size) and its time; setting it restarts the case's
 * integrator from (t, y). */
int sphark_get_state(const sphark_system* s, double* y, size_t n);
int sphark_set_state(sphark_system* s, const double* y, size_t n, double t);
double sphark_time(const sphark_system* s);

/* Integrates the held state to t_end with the case's integrator, through sphark's simulation
 * loop (the CFL step, the boundaries' actions between steps), as `sphark run` does; the steps
 * taken so far. On SPHARK_ERR_RUN the held state is the last accepted one. */
int sphark_advance(sphark_system* s, double t_end);
long sphark_step_count(const sphark_system* s);

/* Step limits: the CFL step K·min(Δt_1, Δt_2) (22)–(24) of the state of the most recent
 * successful Rhs evaluation (+inf before any), and that step cut to land on t_stop from t. */
double sphark_courant(const sphark_system* s);
double sphark_cfl_step(const sphark_system* s);
double sphark_step_towards(const sphark_system* s, double t, double t_stop);

/* The case's output schedule: output.times[k], k < sphark_output_count. */
size_t sphark_output_count(const sphark_system* s);
double sphark_output_time(const sphark_system* s, size_t k);

/* Output in sphark's HDF5 format (+ XDMF for ParaView). path NULL: the case's output.file.
 * An existing file is replaced only if overwrite != 0. write_snapshot writes the held state
 * at sphark_time() and flushes the file. */
int sphark_open_output(sphark_system* s, const char* path, int overwrite);
int sphark_write_snapshot(sphark_system* s, long step);
int sphark_close_output(sphark_system* s);

#ifdef __cplusplus
}
#endif

#endif /* SPHARK_SPHARK_H */
