// Reading an HDF5 file that may be corrupt without risking the process (issue 15).
//
// libhdf5 (Debian's 1.10.8) trusts what a file states: on some corrupt files it reads past its
// buffers, crashes or loses memory inside its own calls (tests/fuzz/findings/README.md), and
// no caller can prevent that. With isolated reads on, read_output and read_initial_particles
// first read the file in a forked child process: if the child fails with a message, that
// message is the caller's (the parent never opens the file); if the child dies of a signal,
// or does not finish in time, the file is refused with a message that says so; only a file
// the child read completely is then read by the process itself (the file is read twice: the
// price of isolation, a fraction of a second for a 10^6-particle output).
//
// Off by default (a library should not fork behind its caller's back: threads, MPI); the
// `sphark` command turns it on.
#pragma once

namespace sphark::io {

void set_isolated_reads(bool on);
bool isolated_reads();

}  // namespace sphark::io
