// Verlet pair list with a skin, built from linked cells, and the per-particle incidence
// rows used by the averaging.
//
// Each candidate pair is stored once, in canonical orientation: `first` has the lower
// global id, and the pair is computed in first's frame (second is brought there by the
// wedge image `image`). The kernel stores one force per pair (on first, in first's frame);
// the force on second is its exact negative rotated into second's frame (`side_force`).
//
// Summation order. Pairs are stored in the order the force pass adds them up: grouped by
// first, the groups in increasing order key of first, within a group by (second's id,
// image). The order key of a particle is (cell of its position at the last rebuild in a
// global grid, global id) — the same on every rank and every decomposition — so the pass,
// which adds each contact's force to first and then to second in list order, sums every
// particle's force in an order fixed by ids and rebuild positions only. (Two copies of one
// particle, an owned one and a seam image, have the same key; the wedge must be wide enough
// that no particle touches both, as it must for a particle not to touch its own image.)
// The tangential spring of a pair lives in the list while it lasts; across rebuilds it is
// carried by its key (lower id, higher id, image) in the contact history
// (contact/history.hpp).
#pragma once
#include <cstdint>
#include <vector>

#include "sbdem/core/vec3.hpp"
#include "sbdem/geometry/wedge.hpp"
#include "sbdem/particles/particle_store.hpp"

namespace sbdem {

// The list proper; PairList adds the side-force view.
struct PairListData {
  std::vector<std::uint32_t> first, second;  // local indices; first has the lower global id
  std::vector<std::int8_t> image;            // wedge image of second in first's frame
  std::vector<Vec3> spring;                  // m, tangential spring in first's frame
  std::vector<Vec3> force;                   // N, force on first (its frame) of the last pass
                                             // (empty unless keeps_forces)
  std::vector<std::uint8_t> touching;        // 1: spring or force may be non-zero
  bool keeps_forces = true;  // the force passes keep each pair's force (the averaging reads
                             // them); a pass that does not empties `force` and clears this, so
                             // later rebuilds do not allocate it (24 bytes a pair)
  WedgeTransform wedge;      // the transform `image` refers to
  double rot_cos = 1.0, rot_sin = 0.0;  // 1, cos and sin of one image's rotation
  std::vector<Vec3> rolling;  // rad, rolling angle in first's frame (rolling laws: one per
                              // pair; else empty; last, so the other members keep their place)
  std::size_t size() const { return first.size(); }
};

// Force of each side of each pair, [2p] on first and [2p+1] on second, each in its own
// frame, computed on access from the pair's stored force (zero out of contact).
class SideForces {
 public:
  explicit SideForces(const PairListData& list) : list_(&list) {}
  std::size_t size() const { return 2 * list_->size(); }
  Vec3 operator[](std::size_t side) const {
    if (list_->force.empty()) throw_not_kept();
    const std::size_t p = side / 2;
    const Vec3 f = list_->force[p];
    return side % 2 == 0 ? f : list_->wedge.apply(-list_->image[p], -f);
  }

 private:
  [[noreturn]] static void throw_not_kept();
  const PairListData* list_;
};

struct PairList : PairListData {
  SideForces side_force{*this};
  PairList() = default;
  PairList(const PairList& o) : PairListData(o) {}
  PairList(PairList&& o) noexcept : PairListData(std::move(o)) {}
  PairList& operator=(const PairList& o) {
    PairListData::operator=(o);
    return *this;
  }
  PairList& operator=(PairList&& o) noexcept {
    PairListData::operator=(std::move(o));
    return *this;
  }
};

struct NeighborSettings {
  double skin_m;        // Verlet skin: pairs closer than a_i + a_j + skin are listed
  double max_radius_m;  // largest radius present over all ranks (sets the cell size)
  double cell() const { return 2.0 * max_radius_m + skin_m; }  // m, largest reach
};

// Rebuild `list` from the particles (owned and ghosts). bin_position[k] is particle k's
// position in the frame of this rank's cells (ghost images rotated), image_shift[k] the
// wedge image that produced it (0 for owned particles). Springs start at zero (the contact
// history restores them by key: contact/history.hpp). Owned particles must be in
// spatial_order (order keys increasing).
void build_pair_list(const ParticleStore& ps, const std::vector<Vec3>& bin_position,
                     const std::vector<std::int8_t>& image_shift, const NeighborSettings& cfg,
                     const WedgeTransform& wedge, PairList& list);

// Each owned particle's pairs, seen from it: the side indices (2p: it is first of pair p,
// 2p+1: it is second) of row k are side[begin[k]] .. side[begin[k+1]-1], sorted by (partner id,
// image seen from the row). Built from a list on demand: only the averaging and diagnostics
// read them, so a run without averaging never pays for them.
struct IncidenceRows {
  std::vector<std::uint32_t> begin;  // n_owned + 1 offsets into side
  std::vector<std::uint32_t> side;
};
void build_incidence_rows(const ParticleStore& ps, const PairList& list, IncidenceRows& rows);

// Cell of x in the global grid of edge cell_m, as its index along the Z-order (Morton) curve:
// the first part of the order key, the same on every rank. (Neighbouring cells are close on
// the curve, so a contact's two particles are close in memory.)
std::uint64_t order_cell(Vec3 x, double cell_m);

// Spatial order for owned particles: permutation sorting them by order key (the global cell
// of position_at_rebuild of edge cfg.cell(), then id).
std::vector<std::size_t> spatial_order(const ParticleStore& ps, const NeighborSettings& cfg);

}  // namespace sbdem
