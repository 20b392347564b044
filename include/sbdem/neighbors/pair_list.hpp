// Verlet pair list with a skin, built from linked cells, and the per-particle incidence
// rows that make force sums independent of how particles are spread over ranks.
//
// Each candidate pair is stored once, in canonical orientation: `first` has the lower
// global id, and the pair is computed in first's frame (second is brought there by the
// wedge image `image`). The kernel writes one result per side ([2p] acts on first, [2p+1]
// on second, each in its own frame); an owned particle's force is then the sum over its
// incidence row, ordered by partner global id, so the bits do not depend on local order.
// The tangential spring is keyed by (lower id, higher id, image) and carried across
// rebuilds by that key.
#pragma once
#include <cstdint>
#include <vector>

#include "sbdem/core/vec3.hpp"
#include "sbdem/particles/particle_store.hpp"

namespace sbdem {

struct PairKey {
  std::int64_t lo, hi;  // global ids, lo < hi
  std::int8_t image;    // rotation bringing hi into lo's frame
  auto operator<=>(const PairKey&) const = default;
};

// Springs of the contacts alive at the end of a list's life, sorted by key.
struct SpringArchive {
  std::vector<PairKey> keys;
  std::vector<Vec3> springs;  // m, in lo's frame
  // Spring stored for key, or zero when the pair had none.
  Vec3 find(const PairKey& key) const;
};

struct PairList {
  std::vector<std::uint32_t> first, second;  // local indices; first has the lower global id
  std::vector<std::int8_t> image;            // wedge image of second in first's frame
  std::vector<Vec3> spring;                  // m, tangential spring in first's frame
  std::size_t n_plain = 0;                   // [0, n_plain): image 0; [n_plain, size): seam
  std::vector<Vec3> side_force;              // N, [2p] on first, [2p+1] on second
  std::vector<Vec3> side_torque;             // N m, same layout
  std::vector<std::uint32_t> row_begin;      // n_owned + 1 offsets into row_side
  std::vector<std::uint32_t> row_side;       // side indices, by partner id within a row
  std::size_t size() const { return first.size(); }
};

struct NeighborSettings {
  double skin_m;         // Verlet skin: pairs closer than a_i + a_j + skin are listed
  double max_radius_m;   // largest radius present (sets the cell size)
};

// Rebuild `list` from the particles (owned and ghosts). bin_position[k] is particle k's
// position in the frame of this rank's cells (ghost images rotated), image_shift[k] the
// wedge image that produced it (0 for owned particles). Springs are taken from `archive`.
void build_pair_list(const ParticleStore& ps, const std::vector<Vec3>& bin_position,
                     const std::vector<std::int8_t>& image_shift, const NeighborSettings& cfg,
                     const SpringArchive& archive, PairList& list);

// Springs of the pairs currently in contact (non-zero spring), for the next rebuild.
SpringArchive archive_springs(const ParticleStore& ps, const PairList& list);

// Add springs received with migrating particles (a key seen twice carries the same bits).
void merge_springs(SpringArchive& archive, std::vector<std::pair<PairKey, Vec3>>& extra);

// Spatial order for owned particles: permutation sorting them by linked cell (then id).
std::vector<std::size_t> spatial_order(const ParticleStore& ps, double cell_size_m);

}  // namespace sbdem
