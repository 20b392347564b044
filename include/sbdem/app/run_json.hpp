// Blocks of run.json about the run's cost and setup: the wall seconds of each part of the
// stepping (slowest rank, and min/mean/max over the ranks), the averaging grid as used and the
// decomposition asked for and used. The driver assembles run.json from these, the report's
// blocks (app/report.hpp) and the protocol record's (protocol/record.hpp).
#pragma once
#include <mpi.h>

#include <array>
#include <cstdint>
#include <string>

#include "sbdem/averaging/toroidal_grid.hpp"
#include "sbdem/domain/domain.hpp"
#include "sbdem/io/json.hpp"
#include "sbdem/scene/scene.hpp"

namespace sbdem {

// This rank's wall seconds of each part of the stepping, in kNames order.
struct PartSeconds {
  static constexpr int kParts = 8;
  static constexpr const char* kNames[kParts] = {
      "integrate", "rebuild_check", "rebuild", "ghosts", "pairs", "walls", "averaging", "output"};
  std::array<double, kParts> s{};
};

// Collective: slowest rank per part, with the steps timed.
Json phase_seconds_json(MPI_Comm comm, const PartSeconds& mine, std::int64_t steps);
// Collective: min, mean and max over the ranks of each part (LAMMPS' log).
Json phase_seconds_over_ranks_json(MPI_Comm comm, const PartSeconds& mine);
// The averaging grid as used: the bin sizes asked for and the ones that tile the extent.
Json grid_json(const AveragingSpec& asked, const ToroidalGrid& grid);
// What the scene asked for and what the engine uses.
Json decomposition_json(MPI_Comm comm, const std::string& requested, DecompositionKind used);

}  // namespace sbdem
