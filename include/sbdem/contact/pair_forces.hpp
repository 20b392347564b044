// Particle-particle and particle-wall force passes over the contact lists.
//
// Pairs: each listed pair is evaluated once in canonical orientation (lower global id first,
// in its frame) by the Hookean kernel; seam pairs bring the partner in and the result back
// through the wedge transform. Results go to the pair's two side slots; gather_pair_forces
// then sums each owned particle's row in partner-id order. Walls are added after the pairs,
// in wall order, so every particle's force has one fixed summation order.
// kFriction is a template parameter chosen once per phase: no branch per contact.
#pragma once
#include <vector>

#include "sbdem/contact/contact_params.hpp"
#include "sbdem/geometry/walls.hpp"
#include "sbdem/geometry/wedge.hpp"
#include "sbdem/neighbors/pair_list.hpp"
#include "sbdem/particles/particle_store.hpp"

namespace sbdem {

// Contacts of one wall with owned particles, listed at rebuild with their springs.
struct WallContacts {
  std::vector<std::uint32_t> particle;  // local index (owned)
  std::vector<Vec3> spring;             // m, tangential spring in the particle's frame
  std::vector<Vec3> force;              // N, force of the wall on the particle (last pass)
};

// Springs of wall contacts kept across rebuilds, keyed by particle id (sorted).
struct WallSpringArchive {
  std::vector<std::int64_t> ids;
  std::vector<Vec3> springs;
  Vec3 find(std::int64_t id) const;
};

template <bool kFriction>
void compute_pair_forces(const ContactParams& p, double dt_s, const WedgeTransform& wedge,
                         const ParticleStore& ps, PairList& list);

// force/torque of owned particles := sum of their pair sides in partner-id order.
void gather_pair_forces(const PairList& list, ParticleStore& ps);

template <bool kFriction>
void add_wall_forces(const ContactParams& p, double dt_s, const Wall& wall, WallContacts& contacts,
                     ParticleStore& ps);

// List owned particles within skin of the wall, taking springs from the archive.
void build_wall_contacts(const Wall& wall, const ParticleStore& ps, double skin_m,
                         const WallSpringArchive& archive, WallContacts& contacts);
WallSpringArchive archive_wall_springs(const ParticleStore& ps, const WallContacts& contacts);
// Add springs received with migrating particles.
void merge_wall_springs(WallSpringArchive& archive, std::vector<std::pair<std::int64_t, Vec3>>& extra);

}  // namespace sbdem
