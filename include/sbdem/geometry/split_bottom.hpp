// The split-bottom ring shear cell (SPEC section 3): smooth walls (inner cylinder, outer
// cylinder, split bottom), the seeded lattice filling of the wedge, and the gluing of wall
// shells that makes the walls rough.
//
// Filling: sites on rings and layers of spacing 2.1 a_max inside the annulus, each ring with
// a whole number of sites over the wedge (so images across the seam do not overlap either),
// filled bottom-up; radii and a small jitter come from a hash of (seed, id, stream), never
// from the rank, so every decomposition builds the same packing.
#pragma once
#include <cstdint>
#include <functional>
#include <vector>

#include "sbdem/geometry/walls.hpp"
#include "sbdem/particles/particle_store.hpp"
#include "sbdem/scene/scene.hpp"

namespace sbdem {

// Walls of the cell; omega is the rotation rate of the outer cylinder and outer bottom.
std::vector<Wall> split_bottom_walls(const GeometrySpec& g, double omega_rad_s);

// Number of particles: [particles] count, or the fill height at the assumed packing fraction.
std::int64_t split_bottom_count(const Scene& s, double radius_min_m, double radius_max_m);
// The same as a real number (no overflow for absurd scenes, which check_memory refuses).
double split_bottom_count_estimate(const Scene& s, double radius_min_m, double radius_max_m);

// The fill lattice for the scene's particle count: sites per layer (0: the wedge is too
// narrow for one site on any ring), layers and the height of the top of the fill.
struct FillPlan {
  double sites_per_layer = 0.0;  // (a double: no overflow for absurd cells)
  double count = 0.0;            // particles to place
  double layers = 0.0;           // layers they need
  double top_m = 0.0;            // m, top of the highest particle of the lattice
};
FillPlan fill_plan(const Scene& s, double radius_min_m, double radius_max_m);

// The initial loose lattice packing (all particles free, at rest), ids 0..count-1. stop() is
// asked once per layer; when it says true the fill ends early (the caller then stops the run).
ParticleStore fill_split_bottom(
    const Scene& s, double radius_min_m, double radius_max_m, std::int64_t count,
    const std::function<bool()>& stop = [] { return false; });

struct GlueCounts {
  std::int64_t inner = 0, outer = 0, bottom_static = 0, bottom_rotating = 0;
  std::int64_t total() const { return inner + outer + bottom_static + bottom_rotating; }
};
// Glue the particles within shell_m of a wall (centre to wall surface): static at the inner
// cylinder and the inner bottom, rotating at the outer cylinder and the outer bottom.
// Bottom particles within shell_m of the split stay free: a glued static particle and a
// glued rotating one would pass through each other there and pinch the particles between
// them (the smooth split bottom carries that gap). Counts are of this rank's owned particles.
GlueCounts glue_wall_shells(ParticleStore& ps, const GeometrySpec& g, double shell_m);

// Uniform deviate in [0, 1) from (seed, id, stream): a splitmix64 hash, rank-independent.
double hashed_uniform(std::uint64_t seed, std::int64_t id, std::uint64_t stream);

}  // namespace sbdem
