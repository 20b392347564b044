// The wall list: for one wall, the owned free particles within the skin of it, listed at each
// rebuild (as the pair list lists pairs), with the tangential spring and the force of each
// contact. The springs start at zero; the contact history restores them by particle id
// (contact/history.hpp).
#pragma once
#include <cstdint>
#include <vector>

#include "sbdem/core/vec3.hpp"
#include "sbdem/geometry/walls.hpp"
#include "sbdem/particles/particle_store.hpp"

namespace sbdem {

// Contacts of one wall with owned particles.
struct WallContacts {
  std::vector<std::uint32_t> particle;  // local index (owned)
  std::vector<Vec3> spring;             // m, tangential spring in the particle's frame
  std::vector<Vec3> force;              // N, force of the wall on the particle (last pass)
  std::vector<Vec3> rolling;            // rad, rolling angle (rolling laws; else empty)
};

// List the owned free particles whose surface is within skin_m of the wall.
void build_wall_contacts(const Wall& wall, const ParticleStore& ps, double skin_m,
                         WallContacts& contacts);

}  // namespace sbdem
