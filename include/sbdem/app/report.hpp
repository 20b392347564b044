// What a run tells its user: the `info` page, the progress line and run.json, plus the
// driver that runs a scene from prolog to epilog.
#pragma once
#include <mpi.h>

#include <cstdio>
#include <string>

#include "sbdem/app/setup.hpp"
#include "sbdem/io/json.hpp"
#include "sbdem/io/scene.hpp"

namespace sbdem {

struct RunContext {
  MPI_Comm comm;
  const Scene& scene;
  const DerivedParameters& derived;
  std::string out_dir;
  bool quiet = false;
};

// Runs the scene's whole protocol and writes its outputs into ctx.out_dir.
void run_scene(const RunContext& ctx);

// Human-readable derived parameters, time scales and cost (sbdem info).
void print_info(const Scene& scene, const DerivedParameters& d, std::FILE* out);

// JSON blocks of run.json.
JsonValue parameters_json(const Scene& scene, const DerivedParameters& d);
JsonValue energies_json(const Energies& e);

// Estimated memory per particle (store, pair list with springs, ghosts), bytes.
double memory_per_particle_bytes();

}  // namespace sbdem
