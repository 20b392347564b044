// log.txt of a run directory, written by rank 0: a header (version, command line, start time,
// hosts and ranks, the output directory, and the derived numbers `sbdem info` prints, without
// its speed measurement), then every line the terminal shows (core/log.hpp: warnings, the
// decomposition, progress lines, the stop or failure, "done"). A new run replaces the file; a
// restart appends to it after a marker line naming the checkpoint, its step and time, so one
// log holds the whole run across its restarts.
#pragma once
#include <mpi.h>

#include <string>

#include "sbdem/app/provenance.hpp"
#include "sbdem/io/checkpoint.hpp"
#include "sbdem/model/derived.hpp"
#include "sbdem/scene/scene.hpp"

namespace sbdem {

// The header of the log (restart: the checkpoint continued, else null).
std::string run_log_header(const Scene& scene, const DerivedParameters& d, int ranks,
                           const std::string& out_dir, const RunProvenance& prov,
                           const Checkpoint* restart);
// Collective (rank 0 opens it): out_dir/log.txt opened, its header written; a log that cannot
// be opened is a warning, the run goes on without it.
void open_run_log(MPI_Comm comm, const Scene& scene, const DerivedParameters& d,
                  const std::string& out_dir, const RunProvenance& prov, const Checkpoint* restart);

}  // namespace sbdem
