// Counts of a decomposition from the partition alone, without MPI and without a run, for the
// scaling model (docs/SCALING.md, tools/scaling_model.py): for P ranks and the particles'
// positions, what each rank owns, the ghosts it receives, the records it sends per step, its
// neighbour ranks and its listed pairs. Ownership and the ghost rule are the code's own maps
// (SectorMap, CellMap over cell_grid_for() with partition_cells(), and Domain::make_ghosts'
// rule: a particle goes to every target of ghost_targets()); the one map added here is a
// model-only 2-D sector x radius split (sectors of the SectorMap cut into radial bands of equal
// particle count), the design the sectors would need past their limit.
// Listed pairs: closer than a_i + a_j + skin (NeighborSettings), from one global cell search;
// a pair of two ranks is listed on both (pairs crossing a boundary are computed twice).
#pragma once
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "sbdem/core/vec3.hpp"
#include "sbdem/geometry/wedge.hpp"

namespace sbdem {

enum class CensusMap { sectors, metis, sector_radius };
const char* census_map_name(CensusMap map);

struct RankCensus {
  std::int64_t owned = 0, ghosts = 0, pairs = 0;
  std::int64_t sent = 0;  // ghost records sent per step
  int send_peers = 0, recv_peers = 0;
};

struct PartitionCensus {
  bool feasible = true;  // false: the map cannot be built for P (reason says why)
  std::string reason;
  int n_theta = 0, n_r = 0;  // sectors and radial bands (sector maps)
  std::vector<RankCensus> rank;
  std::vector<int> owner;  // the owning rank of every particle (empty when not feasible)
};

// Pairs (i, j), i < j, with |x_i - x_j| < a_i + a_j + skin.
std::vector<std::pair<std::uint32_t, std::uint32_t>> listed_pairs(const std::vector<Vec3>& x,
                                                                  const std::vector<double>& a,
                                                                  double skin_m);

// The census of `map` on n_ranks ranks; range_m = 2 a_max + skin as the engine's Domain.
PartitionCensus take_partition_census(
    const std::vector<Vec3>& x, const std::vector<std::pair<std::uint32_t, std::uint32_t>>& pairs,
    const WedgeTransform& wedge, CensusMap map, int n_ranks, double range_m);

}  // namespace sbdem
