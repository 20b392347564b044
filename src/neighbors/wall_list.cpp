// The wall list (see the header): one pass over the owned particles per wall and rebuild.
#include "sbdem/neighbors/wall_list.hpp"

#include <variant>

namespace sbdem {

void build_wall_contacts(const Wall& wall, const ParticleStore& ps, double skin_m,
                         WallContacts& contacts) {
  contacts.particle.clear();
  contacts.spring.clear();
  contacts.force.clear();
  std::visit(
      [&](const auto& w) {
        for (std::size_t k = 0; k < ps.n_owned; ++k) {
          if (ps.motion[k] != static_cast<std::uint8_t>(Motion::free)) continue;
          if (w.hit(ps.position[k]).gap_m >= ps.radius[k] + skin_m) continue;
          contacts.particle.push_back(static_cast<std::uint32_t>(k));
          contacts.spring.push_back(Vec3{});
          contacts.force.push_back(Vec3{});
        }
      },
      wall);
}

}  // namespace sbdem
