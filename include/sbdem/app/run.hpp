// A run of a scene: the driver (app/driver.cpp) takes the validated scene, its derived
// parameters and the files it starts from, runs the protocol table (protocol/sequence.hpp)
// and writes its outputs into out_dir.
#pragma once
#include <mpi.h>

#include <cstdint>
#include <string>

#include "sbdem/app/provenance.hpp"
#include "sbdem/io/checkpoint.hpp"
#include "sbdem/io/lammps_data.hpp"
#include "sbdem/model/derived.hpp"
#include "sbdem/scene/scene.hpp"

namespace sbdem {

struct RunContext {
  MPI_Comm comm;
  const Scene& scene;
  const DerivedParameters& derived;
  std::string out_dir;
  bool quiet = false;
  // --restart: continue this checkpoint (validated against the scene by the caller). The
  // snapshots of the continued run are appended to out_dir/particles.h5.
  const Checkpoint* restart = nullptr;
  // [preparation] packing of a split_bottom scene (when not restarting): start from this
  // prepared packing instead of filling and settling (validated by the caller).
  const Checkpoint* packing = nullptr;
  // Tests: stop after this step as if the run were killed there (>= 0), after writing
  // checkpoint.h5 of that step; run_scene then throws RunInterrupted.
  std::int64_t interrupt_at_step = -1;
  // [preparation] packing given as a LAMMPS data file: its particles replace the fill (then
  // settle, glue, shear).
  const ImportedPacking* imported = nullptr;
  // Command line, hosts and start time for run.json (null: tests; run.json then says less).
  const RunProvenance* provenance = nullptr;
  // --new-window: the checkpoint's averages are discarded, a new window begins.
  bool new_window = false;
};

// Runs the scene's whole protocol and writes its outputs into ctx.out_dir. Collective
// outcomes (InputError, RunStopped, RunInterrupted, RunFailure after run.json says why)
// unwind on every rank; any other failure on one rank aborts the job with its message.
void run_scene(const RunContext& ctx);

}  // namespace sbdem
