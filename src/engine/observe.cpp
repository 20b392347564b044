// What is measured of the engine's state between steps: the energies (energies(), the energy
// balance's), the contact statistics and the observables (observe()). The energy sums are one
// template over the accumulator, so energies() (double per rank, then summed over the ranks)
// and observe() (ExactSum: the same bits on any number of ranks) add the same terms in the
// same order. Torques about +z on the cell's parts (see Observed): a smooth wall gets
// -(c x F)_z of each contact, F the wall's stored force on the particle (WallContacts::force of
// the last pass, zero out of contact) and c the contact point x - (radius - overlap/2) n as the
// pass takes it; a glued particle gets (x x F)_z + T_z of its own force and torque from the
// free particles (the pair pass, which lists no pair of two glued particles).
#include <variant>

#include "sbdem/contact/laws.hpp"
#include "sbdem/core/exact_sum.hpp"
#include "sbdem/domain/collective.hpp"
#include "sbdem/engine/simulation.hpp"

namespace sbdem {

namespace {
double cross_z(Vec3 a, Vec3 b) {
  return a.x * b.y - a.y * b.x;
}
}  // namespace

template <class Sum>
void Simulation::add_energies(Sum& kinetic_t, Sum& kinetic_r, Sum& gravity, Sum& elastic) const {
  for (std::size_t k = 0; k < ps_.n_owned; ++k) {
    if (ps_.motion[k] != static_cast<std::uint8_t>(Motion::free)) continue;
    const double m = ps_.mass[k];
    kinetic_t += 0.5 * m * norm2(ps_.velocity[k]);
    kinetic_r += 0.5 * 0.4 * m * ps_.radius[k] * ps_.radius[k] * norm2(ps_.angular_velocity[k]);
    gravity += -(m * dot(cfg_.gravity_m_s2, ps_.position[k]));
  }
  const ContactParams& c = cfg_.contact;
  visit_law(c.law, has_rolling(c), [&](auto law) {  // the law's stored energy of each contact
    using Law = decltype(law);
    auto stored = [&](double overlap, double r_eff, const auto& list, std::size_t q) {
      if constexpr (Law::kRolling)
        return Law::stored_energy_J(c, overlap, r_eff, list.spring[q], list.rolling[q]);
      else
        return Law::stored_energy_J(c, overlap, r_eff, list.spring[q]);
    };
    for (std::size_t q = 0; q < pairs_.size(); ++q) {
      const std::uint32_t i = pairs_.first[q], j = pairs_.second[q];
      if (i >= ps_.n_owned) continue;  // counted by the rank that owns the lower id
      const Vec3 xj = wedge_.apply(pairs_.image[q], ps_.position[j]);
      const double overlap = ps_.radius[i] + ps_.radius[j] - norm(ps_.position[i] - xj);
      const double r_eff = ps_.radius[i] * ps_.radius[j] / (ps_.radius[i] + ps_.radius[j]);
      if (overlap > 0.0) elastic += stored(overlap, r_eff, pairs_, q);
    }
    for (std::size_t w = 0; w < walls_.size(); ++w) {
      const WallContacts& wc = wall_contacts_[w];
      for (std::size_t q = 0; q < wc.particle.size(); ++q) {
        const std::uint32_t i = wc.particle[q];
        const double overlap =
            ps_.radius[i] -
            std::visit([&](const auto& wl) { return wl.hit(ps_.position[i]).gap_m; }, walls_[w]);
        if (overlap > 0.0) elastic += stored(overlap, ps_.radius[i], wc, q);
      }
    }
  });
}

template <class Sum>
void Simulation::add_torques(Sum& rotating, Sum& fixed) const {
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    const WallContacts& wc = wall_contacts_[w];
    std::visit(
        [&](const auto& wall) {
          for (std::size_t q = 0; q < wc.particle.size(); ++q) {
            if (wc.force[q] == Vec3{}) continue;  // out of contact
            const std::uint32_t i = wc.particle[q];
            const WallHit hit = wall.hit(ps_.position[i]);
            const double overlap = ps_.radius[i] - hit.gap_m;
            const Vec3 c = ps_.position[i] - (ps_.radius[i] - 0.5 * overlap) * hit.normal;
            (rotating_part(wall, c) ? rotating : fixed) += -cross_z(c, wc.force[q]);
          }
        },
        walls_[w]);
  }
  for (std::size_t k = 0; k < ps_.n_owned; ++k) {
    if (ps_.motion[k] == static_cast<std::uint8_t>(Motion::free)) continue;
    const double t = cross_z(ps_.position[k], ps_.force[k]) + ps_.torque[k].z;
    (ps_.motion[k] == static_cast<std::uint8_t>(Motion::rotating) ? rotating : fixed) += t;
  }
}

Energies Simulation::energies() const {
  complete_kick();
  Energies e;
  add_energies(e.kinetic_translational, e.kinetic_rotational, e.potential_gravity, e.elastic);
  return {domain_.sum(e.kinetic_translational), domain_.sum(e.kinetic_rotational),
          domain_.sum(e.potential_gravity), domain_.sum(e.elastic)};
}

Observed Simulation::observe() const {
  complete_kick();
  std::vector<ExactSum> s(6);
  add_energies(s[0], s[1], s[2], s[3]);
  add_torques(s[4], s[5]);
  sum_in_place(domain_.comm(), s);
  return {s[0].value(), s[1].value(), s[2].value(), s[3].value(), s[4].value(), s[5].value()};
}

ContactStats Simulation::contact_stats() const {
  ContactStats s;
  for (std::size_t q = 0; q < pairs_.size(); ++q) {
    const std::uint32_t i = pairs_.first[q], j = pairs_.second[q];
    if (i >= ps_.n_owned) continue;
    const Vec3 xj = wedge_.apply(pairs_.image[q], ps_.position[j]);
    const double overlap = ps_.radius[i] + ps_.radius[j] - norm(ps_.position[i] - xj);
    if (overlap > 0.0) ++s.pair_contacts, s.max_overlap_m = std::max(s.max_overlap_m, overlap);
  }
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    const WallContacts& wc = wall_contacts_[w];
    for (std::uint32_t i : wc.particle) {
      const double overlap =
          ps_.radius[i] -
          std::visit([&](const auto& wl) { return wl.hit(ps_.position[i]).gap_m; }, walls_[w]);
      if (overlap > 0.0) ++s.wall_contacts, s.max_overlap_m = std::max(s.max_overlap_m, overlap);
    }
  }
  return {domain_.sum(s.pair_contacts), domain_.sum(s.wall_contacts), domain_.max(s.max_overlap_m)};
}

}  // namespace sbdem
