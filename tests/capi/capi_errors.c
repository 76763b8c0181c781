/* The C API's failures, seen from C (include/sphark/sphark.h only, compiled as C11):
 * sphark_create on a NULL path, a missing file and a bad case; every entry point on a NULL
 * system; sphark_get_state/sphark_set_state on a NULL array and a wrong length; snapshots
 * without an output; sphark_open_output on an existing file (with and without overwrite)
 * and into a missing directory; the Rhs entry point on a refused state and a wrong length;
 * built with MPI, sphark_create_mpi before MPI_Init and on MPI_COMM_NULL (sphark_mpi.h).
 * Each check prints what it tested; the program lists every failure and exits 1 if any.
 *
 *   capi_errors SOURCE_DIR      (cases/shock_tube_1d.toml is read from there)
 */
#define _POSIX_C_SOURCE 200809L /* mkdtemp, fork, waitpid, unlink, rmdir */

#include <math.h>
#include <nvector/nvector_serial.h>
#include <signal.h>
#include <sphark/sphark.h>
#ifdef SPHARK_HAVE_MPI
#include <sphark/sphark_mpi.h>
#endif
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sundials/sundials_context.h>
#include <sys/wait.h>
#include <unistd.h>

enum { max_failures = 256 };
static char failures[max_failures][256];
static int failure_count = 0, check_count = 0;

/* One check: prints "ok" or "FAIL" with what was tested, and remembers the failures. */
static void check(int ok, const char* what) {
  ++check_count;
  printf("%s: %s\n", ok ? "ok  " : "FAIL", what);
  if (!ok && failure_count < max_failures) snprintf(failures[failure_count++], sizeof failures[0], "%s", what);
}

static int contains(const char* haystack, const char* needle) {
  return haystack != NULL && strstr(haystack, needle) != NULL;
}

/* The message of the last failure holds `needle`; prints the message either way. */
static void check_message(const char* needle, const char* what) {
  char text[512];
  const char* msg = sphark_last_error();
  snprintf(text, sizeof text, "%s: sphark_last_error() names \"%s\" (it is \"%s\")", what, needle, msg);
  check(contains(msg, needle), text);
}

/* Sets sphark_last_error() to a known other message, so that the next check sees the
 * message of the call under test and not a stale one. */
static void provoke_other_error(void) {
  if (sphark_create(NULL, NULL, 0) != NULL || !contains(sphark_last_error(), "NULL case path")) {
    check(0, "test set-up: sphark_create(NULL) sets its own message");
  }
}

static int read_file(const char* path, char* buf, size_t size, size_t* length) {
  FILE* f = fopen(path, "rb");
  if (!f) return 0;
  *length = fread(buf, 1, size, f);
  fclose(f);
  return 1;
}

static int file_exists(const char* path) {
  FILE* f = fopen(path, "rb");
  if (f) fclose(f);
  return f != NULL;
}

/* ---------------------------------------------------------------------------------------- */

static void create_failures(const char* case_path, const char* dir) {
  sphark_system* s = sphark_create(NULL, NULL, 0);
  check(s == NULL, "sphark_create(NULL path) returns NULL");
  check_message("NULL case path", "sphark_create(NULL path)");

  char missing[1024];
  snprintf(missing, sizeof missing, "%s/no_such_case.toml", dir);
  s = sphark_create(missing, NULL, 0);
  check(s == NULL, "sphark_create(missing file) returns NULL");
  check_message(missing, "sphark_create(missing file)");

  const char* zero[] = {"particles.count=0"};
  s = sphark_create(case_path, zero, 1);
  check(s == NULL, "sphark_create(shock_tube_1d, particles.count=0) returns NULL");
  check_message("particles.count", "sphark_create(particles.count=0)");

  const char* unknown[] = {"particles.cuont=200"};
  s = sphark_create(case_path, unknown, 1);
  check(s == NULL, "sphark_create(shock_tube_1d, particles.cuont=200) returns NULL");
  check_message("particles.cuont", "sphark_create(unknown key particles.cuont)");
}

static void null_system(void) {
  /* Status functions: SPHARK_ERR_ARGUMENT; the others: a value no system gives (0, NaN,
   * NULL, ""). Each must set the NULL-system message (it was something else before). */
  double y[4] = {0.0, 0.0, 0.0, 0.0};
  char what[160];
#define EXPECT_NULL_SYSTEM(call, ok)                                             \
  do {                                                                           \
    provoke_other_error();                                                       \
    snprintf(what, sizeof what, "%s on a NULL system: no crash, no answer", #call); \
    check(ok, what);                                                             \
    check_message("NULL system", #call);                                         \
  } while (0)

  EXPECT_NULL_SYSTEM(sphark_dimension(NULL), sphark_dimension(NULL) == 0);
  EXPECT_NULL_SYSTEM(sphark_particle_count(NULL), sphark_particle_count(NULL) == 0);
  EXPECT_NULL_SYSTEM(sphark_state_size(NULL), sphark_state_size(NULL) == 0);
  EXPECT_NULL_SYSTEM(sphark_gamma(NULL), sphark_gamma(NULL) == 0.0);
  EXPECT_NULL_SYSTEM(sphark_smoothing_length(NULL), sphark_smoothing_length(NULL) == 0.0);
  EXPECT_NULL_SYSTEM(sphark_rhs_user_data(NULL), sphark_rhs_user_data(NULL) == NULL);
  EXPECT_NULL_SYSTEM(sphark_rhs_failure(NULL), strcmp(sphark_rhs_failure(NULL), "") == 0);
  EXPECT_NULL_SYSTEM(sphark_time(NULL), sphark_time(NULL) == 0.0);
  EXPECT_NULL_SYSTEM(sphark_courant(NULL), sphark_courant(NULL) == 0.0);
  EXPECT_NULL_SYSTEM(sphark_cfl_step(NULL), sphark_cfl_step(NULL) == 0.0);
  EXPECT_NULL_SYSTEM(sphark_step_towards(NULL, 0.0, 1.0), sphark_step_towards(NULL, 0.0, 1.0) == 0.0);
  EXPECT_NULL_SYSTEM(sphark_output_count(NULL), sphark_output_count(NULL) == 0);
  EXPECT_NULL_SYSTEM(sphark_output_time(NULL, 0), isnan(sphark_output_time(NULL, 0)));
  EXPECT_NULL_SYSTEM(sphark_get_state(NULL, y, 4), sphark_get_state(NULL, y, 4) == SPHARK_ERR_ARGUMENT);
  EXPECT_NULL_SYSTEM(sphark_set_state(NULL, y, 4, 0.0), sphark_set_state(NULL, y, 4, 0.0) == SPHARK_ERR_ARGUMENT);
  EXPECT_NULL_SYSTEM(sphark_open_output(NULL, "never.h5", 1), sphark_open_output(NULL, "never.h5", 1) == SPHARK_ERR_ARGUMENT);
  EXPECT_NULL_SYSTEM(sphark_write_snapshot(NULL, 0), sphark_write_snapshot(NULL, 0) == SPHARK_ERR_ARGUMENT);
  EXPECT_NULL_SYSTEM(sphark_close_output(NULL), sphark_close_output(NULL) == SPHARK_ERR_ARGUMENT);
#undef EXPECT_NULL_SYSTEM
  check(!file_exists("never.h5"), "sphark_open_output(NULL system, \"never.h5\") created no file");
  sphark_destroy(NULL); /* documented: NULL is fine (a crash ends the program: failure) */
}

static void status_strings(void) {
  check(strcmp(sphark_status_string(SPHARK_OK), "ok") == 0, "sphark_status_string(SPHARK_OK) is \"ok\"");
  const int statuses[] = {SPHARK_ERR_CASE, SPHARK_ERR_IO, SPHARK_ERR_ARGUMENT, SPHARK_ERR_INTERNAL};
  for (int i = 0; i < 4; ++i) {
    char what[128];
    snprintf(what, sizeof what, "sphark_status_string(%d) is a name of its own (\"%s\")", statuses[i],
             sphark_status_string(statuses[i]));
    check(strcmp(sphark_status_string(statuses[i]), "unknown status") != 0, what);
    for (int j = i + 1; j < 4; ++j) {
      snprintf(what, sizeof what, "sphark_status_string(%d) and (%d) differ", statuses[i], statuses[j]);
      check(strcmp(sphark_status_string(statuses[i]), sphark_status_string(statuses[j])) != 0, what);
    }
  }
  check(strcmp(sphark_status_string(-99), "unknown status") == 0, "sphark_status_string(-99) is \"unknown status\"");
}

/* The state accessors on a NULL array and on a wrong length: SPHARK_ERR_ARGUMENT, the
 * message names both lengths, and nothing is read, written or changed. */
static void state_arguments(sphark_system* s) {
  const size_t n = sphark_state_size(s);
  double* y = malloc(n * sizeof *y);
  double* held = malloc(n * sizeof *held);
  check(y && held && sphark_get_state(s, held, n) == SPHARK_OK, "sphark_get_state with the right length: SPHARK_OK");
  const double t0 = sphark_time(s);
  char what[256], lengths[128];

  provoke_other_error();
  check(sphark_get_state(s, NULL, n) == SPHARK_ERR_ARGUMENT, "sphark_get_state(NULL array): SPHARK_ERR_ARGUMENT");
  check_message("sphark_get_state", "sphark_get_state(NULL array)");
  /* The message of a NULL array says so (with the right n the lengths alone would not). */
  check_message("NULL array", "sphark_get_state(NULL array)");
  provoke_other_error();
  check(sphark_set_state(s, NULL, n, 1.0) == SPHARK_ERR_ARGUMENT, "sphark_set_state(NULL array): SPHARK_ERR_ARGUMENT");
  check_message("sphark_set_state", "sphark_set_state(NULL array)");
  check_message("NULL array", "sphark_set_state(NULL array)");

  for (size_t k = 0; k < n; ++k) y[k] = -12345.0; /* a sentinel no state value is */
  snprintf(lengths, sizeof lengths, "array of %zu values, the state has %zu", n - 1, n);
  provoke_other_error();
  check(sphark_get_state(s, y, n - 1) == SPHARK_ERR_ARGUMENT, "sphark_get_state(n - 1 values): SPHARK_ERR_ARGUMENT");
  check_message(lengths, "sphark_get_state(n - 1 values)");
  int untouched = 1;
  for (size_t k = 0; k < n; ++k) untouched = untouched && y[k] == -12345.0;
  check(untouched, "sphark_get_state(n - 1 values) wrote nothing into the array");

  snprintf(lengths, sizeof lengths, "array of %zu values, the state has %zu", n + 1, n);
  provoke_other_error();
  check(sphark_set_state(s, y, n + 1, 2.0) == SPHARK_ERR_ARGUMENT, "sphark_set_state(n + 1 values): SPHARK_ERR_ARGUMENT");
  check_message(lengths, "sphark_set_state(n + 1 values)");

  /* None of the refused calls changed the held state or its time. */
  check(sphark_get_state(s, y, n) == SPHARK_OK && memcmp(y, held, n * sizeof *y) == 0,
        "after the refused sphark_set_state calls the held state is unchanged");
  snprintf(what, sizeof what, "after the refused sphark_set_state calls sphark_time is still %g", t0);
  check(sphark_time(s) == t0, what);
  free(y);
  free(held);
}

/* Output: snapshots without an open output, an existing file, a missing directory. */
static void output_failures(sphark_system* s, const char* dir) {
  char path[1024], xmf[1024], missing[1024], what[1200];
  snprintf(path, sizeof path, "%s/existing.h5", dir);
  snprintf(xmf, sizeof xmf, "%s/existing.xmf", dir);
  snprintf(missing, sizeof missing, "%s/no/such/dir/out.h5", dir);

  provoke_other_error();
  check(sphark_write_snapshot(s, 0) == SPHARK_ERR_ARGUMENT, "sphark_write_snapshot with no output open: SPHARK_ERR_ARGUMENT");
  check_message("no output open", "sphark_write_snapshot with no output open");

  const char keep[] = "not an HDF5 file: keep me\n";
  FILE* f = fopen(path, "wb");
  check(f && fwrite(keep, 1, sizeof keep - 1, f) == sizeof keep - 1 && fclose(f) == 0, "test set-up: existing.h5 written");
  provoke_other_error();
  check(sphark_open_output(s, path, 0) == SPHARK_ERR_IO, "sphark_open_output(existing file, overwrite = 0): SPHARK_ERR_IO");
  check_message(path, "sphark_open_output(existing file, overwrite = 0)");
  check_message("exists", "sphark_open_output(existing file, overwrite = 0)");
  char buf[256];
  size_t length = 0;
  check(read_file(path, buf, sizeof buf, &length) && length == sizeof keep - 1 && memcmp(buf, keep, length) == 0,
        "sphark_open_output(existing file, overwrite = 0) left the file unchanged");
  provoke_other_error();
  check(sphark_write_snapshot(s, 0) == SPHARK_ERR_ARGUMENT, "after the refused open: sphark_write_snapshot has no output");

  check(sphark_open_output(s, path, 1) == SPHARK_OK, "sphark_open_output(existing file, overwrite = 1): SPHARK_OK");
  check(sphark_write_snapshot(s, 0) == SPHARK_OK, "sphark_write_snapshot after sphark_open_output: SPHARK_OK");
  check(sphark_close_output(s) == SPHARK_OK, "sphark_close_output: SPHARK_OK");
  static const char hdf5_signature[8] = {'\211', 'H', 'D', 'F', '\r', '\n', '\032', '\n'};
  check(read_file(path, buf, sizeof buf, &length) && length >= 8 && memcmp(buf, hdf5_signature, 8) == 0,
        "with overwrite = 1 the file was replaced by an HDF5 file");
  check(file_exists(xmf), "with overwrite = 1 the snapshot's XDMF companion was written");
  provoke_other_error();
  check(sphark_write_snapshot(s, 1) == SPHARK_ERR_ARGUMENT, "sphark_write_snapshot after sphark_close_output: SPHARK_ERR_ARGUMENT");
  check_message("no output open", "sphark_write_snapshot after sphark_close_output");

  provoke_other_error();
  check(sphark_open_output(s, missing, 1) == SPHARK_ERR_IO, "sphark_open_output(missing directory): SPHARK_ERR_IO");
  check_message(missing, "sphark_open_output(missing directory)");
  check_message("does not exist", "sphark_open_output(missing directory)");
  snprintf(what, sizeof what, "%s/no", dir);
  check(!file_exists(what), "sphark_open_output(missing directory) created nothing");
  unlink(xmf);
  unlink(path);
}

/* The Rhs entry point through SUNDIALS serial vectors on the held state: accepted (0); with a
 * negative density refused as recoverable (> 0) and sphark_rhs_failure says why; with a
 * vector of the wrong length fatal (< 0). sphark_cfl_step follows successful evaluations only. */
static void rhs_failures(sphark_system* s) {
  SUNContext ctx = NULL;
  check(SUNContext_Create(NULL, &ctx) == 0, "test set-up: SUNContext_Create");
  const int D = sphark_dimension(s);
  const size_t n = sphark_particle_count(s), size = sphark_state_size(s);
  char what[512];
  snprintf(what, sizeof what, "state size %zu = (2 D + 2) n for D = %d, n = %zu (the documented layout)", size, D, n);
  check(size == (size_t)(2 * D + 2) * n, what);
  double* y = malloc(size * sizeof *y);
  double* ydot = malloc(size * sizeof *ydot);
  sphark_get_state(s, y, size);
  N_Vector vy = N_VMake_Serial((sunindextype)size, y, ctx), vydot = N_VMake_Serial((sunindextype)size, ydot, ctx);
  N_Vector shorter = N_VMake_Serial((sunindextype)size - 1, ydot, ctx);
  sphark_rhs_fn rhs = sphark_rhs_function();
  void* data = sphark_rhs_user_data(s);
  check(rhs != NULL && data != NULL, "sphark_rhs_function() and sphark_rhs_user_data(s) are not NULL");

  check(strcmp(sphark_rhs_failure(s), "") == 0, "before any evaluation sphark_rhs_failure is \"\"");
  check(isinf(sphark_cfl_step(s)) && sphark_cfl_step(s) > 0, "before any evaluation sphark_cfl_step is +inf");
  check(rhs(0.0, vy, vydot, data) == 0, "Rhs on the initial state: 0 (accepted)");
  const double cfl = sphark_cfl_step(s);
  snprintf(what, sizeof what, "after it sphark_cfl_step is finite and > 0 (%g)", cfl);
  check(isfinite(cfl) && cfl > 0, what);

  const size_t density = (size_t)(2 * D) * n; /* density block: after positions, velocities */
  y[density + n / 2] = -1.0;
  const int refused = rhs(0.25, vy, vydot, data);
  snprintf(what, sizeof what, "Rhs with density -1 at particle %zu: > 0 (recoverable), got %d", n / 2, refused);
  check(refused > 0, what);
  const char* why = sphark_rhs_failure(s);
  snprintf(what, sizeof what, "sphark_rhs_failure names the particle, the density and the time: \"%s\"", why);
  check(contains(why, "particle id ") && contains(why, "density -1") && contains(why, "<= 0") &&
            contains(why, "t = 0.25"),
        what);
  snprintf(what, sizeof what, "sphark_cfl_step is still that of the accepted state (%g, got %g)", cfl,
           sphark_cfl_step(s));
  check(sphark_cfl_step(s) == cfl, what);

  y[density + n / 2] = 1.0;
  check(rhs(0.25, vy, vydot, data) == 0 && strcmp(sphark_rhs_failure(s), "") == 0,
        "an accepted evaluation afterwards: 0, and sphark_rhs_failure is \"\" again");
  check(rhs(0.0, vy, shorter, data) < 0, "Rhs with a derivative vector one value short: < 0 (fatal)");
  check(rhs(0.0, shorter, vydot, data) < 0, "Rhs with a state vector one value short: < 0 (fatal)");

  /* sphark_rhs_user_data(NULL) is NULL; passing that NULL to the Rhs entry point (a solver
   * that did not check) must be a fatal error, not a crash. Run in a child so that a crash is
   * reported as a failure of this check and the remaining checks still run. */
  fflush(stdout);
  const pid_t child = fork();
  if (child == 0) _exit(rhs(0.0, vy, vydot, NULL) < 0 ? 0 : 42);
  int status = 0;
  check(child > 0 && waitpid(child, &status, 0) == child && WIFEXITED(status) && WEXITSTATUS(status) == 0,
        "Rhs with NULL user data: < 0 (fatal), no crash");

  N_VDestroy(shorter);
  N_VDestroy(vydot);
  N_VDestroy(vy);
  free(ydot);
  free(y);
  SUNContext_Free(&ctx);
}

#ifdef SPHARK_HAVE_MPI
/* sphark_create_mpi refuses, with a message, a communicator it cannot use: MPI_COMM_NULL, and
 * any before MPI_Init (this program never starts MPI). */
static void mpi_failures(const char* case_path) {
  check(sphark_create_mpi(case_path, NULL, 0, MPI_COMM_NULL) == NULL, "sphark_create_mpi(MPI_COMM_NULL) fails");
  check_message("MPI_COMM_NULL", "its message names MPI_COMM_NULL");
  check(sphark_create_mpi(case_path, NULL, 0, MPI_COMM_WORLD) == NULL, "sphark_create_mpi before MPI_Init fails");
  check_message("MPI_Init", "its message says to call MPI_Init first");
}
#endif

int main(int argc, char** argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: capi_errors SOURCE_DIR\n");
    return 2;
  }
  char case_path[1024], dir[512]; /* paths below dir fit the 1024-byte buffers */
  snprintf(case_path, sizeof case_path, "%s/cases/shock_tube_1d.toml", argv[1]);
  const char* tmp = getenv("TMPDIR");
  snprintf(dir, sizeof dir, "%s/sphark-capi-XXXXXX", tmp && *tmp ? tmp : "/tmp");
  if (!mkdtemp(dir)) {
    perror("capi_errors: mkdtemp");
    return 2;
  }

  create_failures(case_path, dir);
  null_system();
  status_strings();
#ifdef SPHARK_HAVE_MPI
  mpi_failures(case_path);
#endif

  const char* small[] = {"particles.count=200"};
  sphark_system* s = sphark_create(case_path, small, 1);
  check(s != NULL, "sphark_create(shock_tube_1d, particles.count=200) succeeds");
  if (s) {
    state_arguments(s);
    output_failures(s, dir);
    rhs_failures(s);
    sphark_destroy(s);
  }
  rmdir(dir);

  if (failure_count > 0) {
    printf("\n%d of %d checks failed:\n", failure_count, check_count);
    for (int i = 0; i < failure_count; ++i) printf("  %s\n", failures[i]);
    return 1;
  }
  printf("\nall %d checks passed\n", check_count);
  return 0;
}
