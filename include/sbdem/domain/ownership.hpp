// Ownership maps: which rank owns a point, and which ranks (with which wedge image) need a
// particle at that point as a ghost. Two maps share the one ghost/migration mechanism of
// Domain:
//  - SectorMap: the wedge cut into equal azimuthal sectors; ghosts go to a neighbouring
//    sector when the particle lies within the interaction range of the half-plane between
//    them. Sector 0 and sector N-1 meet at the periodic seam (image +1 / -1).
//  - CellMap: cylindrical cells (theta, r, z) at least one range wide, weighted by particle
//    count and partitioned by METIS; ghosts go to the owners of the 26 neighbouring cells.
// Both are pure functions of positions, so every rank agrees who owns a particle.
#pragma once
#include <cstdint>
#include <variant>
#include <vector>

#include "sbdem/core/vec3.hpp"
#include "sbdem/geometry/wedge.hpp"

namespace sbdem {

struct GhostTarget {
  int rank;
  int image;  // wedge image under which the receiving rank sees the particle
  bool operator==(const GhostTarget&) const = default;
};

// Azimuth in [0, 2 pi).
double azimuth_0_2pi(Vec3 x);

class SectorMap {
 public:
  SectorMap(const WedgeTransform& wedge, int n_ranks);
  int owner(Vec3 x) const;
  void ghost_targets(Vec3 x, int me, double range_m, std::vector<GhostTarget>& out) const;
  // Largest rank count whose sectors are at least range_m wide at r_inner_m.
  static int max_ranks(const WedgeTransform& wedge, double r_inner_m, double range_m);

 private:
  WedgeTransform wedge_;
  int n_ = 1;
  double width_rad_ = 0.0;
};

class CellMap {
 public:
  // Cells from the global bounds of the particles; weights = particles per cell (global).
  // part[c] comes from METIS (the same on every rank: computed on rank 0, broadcast).
  struct Grid {
    int n_theta = 1, n_r = 1, n_z = 1;
    double r_lo = 0.0, r_hi = 1.0, z_lo = 0.0, z_hi = 1.0, theta_span = 0.0;
  };
  CellMap(const WedgeTransform& wedge, const Grid& grid, std::vector<int> part);
  int owner(Vec3 x) const { return part_[cell_of(x)]; }
  void ghost_targets(Vec3 x, int me, double range_m, std::vector<GhostTarget>& out) const;
  const Grid& grid() const { return grid_; }
  std::size_t cell_of(Vec3 x) const;

 private:
  void indices(Vec3 x, int& it, int& ir, int& iz) const;
  WedgeTransform wedge_;
  Grid grid_;
  std::vector<int> part_;
};

// The cells of a CellMap over particles whose axis distances span [r_lo, r_hi] and heights
// [z_lo, z_hi]: at least range_m wide in r and z, and in theta at r_lo.
CellMap::Grid cell_grid_for(const WedgeTransform& wedge, double r_lo, double r_hi, double z_lo,
                            double z_hi, double range_m);

using OwnershipMap = std::variant<SectorMap, CellMap>;

// METIS partition of the cell graph of `grid` (26-neighbour edges, theta periodic) with
// vertex weights `weight` into n_parts parts.
std::vector<int> partition_cells(const CellMap::Grid& grid, bool periodic_theta,
                                 const std::vector<std::int64_t>& weight, int n_parts);

}  // namespace sbdem
