// What a run tells its user: the `info` page, the progress line and run.json, plus the
// driver that runs a scene from prolog to epilog.
#pragma once
#include <mpi.h>

#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "sbdem/app/compatibility.hpp"
#include "sbdem/app/rate_probe.hpp"
#include "sbdem/app/provenance.hpp"
#include "sbdem/app/setup.hpp"
#include "sbdem/averaging/band_centre.hpp"
#include "sbdem/io/checkpoint.hpp"
#include "sbdem/io/json.hpp"
#include "sbdem/io/lammps_data.hpp"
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
};

// Runs the scene's whole protocol and writes its outputs into ctx.out_dir.
void run_scene(const RunContext& ctx);

// Human-readable derived parameters, time scales, cost and the time estimate from the speed
// measured on this machine (sbdem info).
void print_info(const Scene& scene, const DerivedParameters& d, const MeasuredRate& rate,
                std::FILE* out);

// JSON blocks of run.json.
JsonValue parameters_json(const Scene& scene, const DerivedParameters& d);
JsonValue energies_json(const Energies& e);
JsonValue energy_balance_json(const EnergyBalance& b, const std::string& phase);
JsonValue band_centre_json(const BandCentre& b);
// The error figures of the progress line: energy balance, then (when there is one) the
// band centre's mu, p and nu with their standard errors.
std::string progress_errors(const EnergyBalance& b, const BandCentre* band);

// Estimated memory per particle (store, pair list with springs, ghosts), bytes.
double memory_per_particle_bytes();

}  // namespace sbdem
