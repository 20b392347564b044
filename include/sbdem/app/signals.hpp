// SIGTERM and SIGINT (what Slurm at its time limit and a user's Ctrl-C send), and SIGUSR1
// (which Open MPI's mpirun and Slurm's srun pass on to the ranks unchanged, whereas mpirun
// turns its own SIGTERM into a kill of the job and srun a kill of the step): the first one
// only records the request,
// which the run loop polls (collectively, every few steps) to checkpoint and stop cleanly
// (exit status 3); a second one, a second or more after the first, exits at once, leaving the
// last good checkpoint (checkpoints are written to a temporary name and renamed, so none is
// ever half written). Signals within that second are one request (a time limit's SIGTERM to
// every process, then forwarded by the launcher). Installed by `run` before the scene is read.
#pragma once
#include "sbdem/core/error.hpp"

namespace sbdem {

// announce: this process prints the notes of a stop (rank 0 only: one line per job).
void install_stop_handlers(bool announce = true);
// The signal number of the first stop request, 0 when none came.
int stop_signal();
const char* signal_name(int sig);

}  // namespace sbdem
