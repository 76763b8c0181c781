/* The C API on MPI ranks (issue 13; installed when sphark is built with MPI). A system made
 * with a communicator decomposes the case's particles over its ranks (README "MPI": the same
 * cases, results bitwise those of one process for rk2 and ARKODE fixed-step).
 *
 *   MPI_Init(&argc, &argv);       (or MPI_Init_thread, at least MPI_THREAD_FUNNELED)
 *   sphark_system* s = sphark_create_mpi("cases/shock_tube_2d.toml", NULL, 0, MPI_COMM_WORLD);
 *   sphark_open_output(s, "out.h5", 1);          every rank writes its rows of the one file
 *   for (k ...) { sphark_advance(s, sphark_output_time(s, k)); sphark_write_snapshot(s, sphark_step_count(s)); }
 *   sphark_destroy(s);
 *   MPI_Finalize();
 *
 * Every function of sphark.h on such a system is collective — every rank calls it, in the
 * same order — but the queries of one rank's values (sphark_dimension, sphark_particle_count,
 * sphark_state_size, sphark_time, sphark_get_state, ...) and sphark_destroy (collective too
 * while an output is open: it closes the file, which every rank writes with parallel HDF5;
 * sphark_close_output first makes it one rank's). A failure is every rank's: the same status
 * and message on each (none waits for another).
 *
 * The state (sphark_get_state, sphark_set_state, sphark_state_size, sphark_particle_count) is
 * the rank's own particles in the layout of sphark.h; sphark_global_particle_count counts every
 * rank's. sphark_advance moves particles between ranks as they cross the cuts. An integrator of
 * the caller's own calls the Rhs (sphark_rhs_function) on every rank together, on the rank's
 * state held in an MPI vector (N_VMake_MPIPlusX over a serial one) so that its norms are global;
 * the CFL step (sphark_cfl_step, sphark_step_towards) is the same on every rank. Its particles
 * stay on the ranks they started on: the halo follows them, so the results are the same, only
 * the balance between the ranks drifts.
 */
#ifndef SPHARK_SPHARK_MPI_H
#define SPHARK_SPHARK_MPI_H

#include <mpi.h>

#include "sphark.h"

#ifdef __cplusplus
extern "C" {
#endif

/* sphark_create on the ranks of comm (collective; the caller keeps comm valid while the system
 * lives). NULL on failure, on every rank (sphark_last_error() says why). */
sphark_system* sphark_create_mpi(const char* case_path, const char* const* overrides, int n_overrides, MPI_Comm comm);
/* The particles of every rank (collective); sphark_particle_count is this rank's. */
size_t sphark_global_particle_count(const sphark_system* s);
/* The rank of this process in the system's communicator and their number (0 and 1 for a
 * system of sphark_create). */
int sphark_rank(const sphark_system* s);
int sphark_rank_count(const sphark_system* s);

#ifdef __cplusplus
}
#endif

#endif /* SPHARK_SPHARK_MPI_H */
