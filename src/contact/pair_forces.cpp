// The contact passes: build kinematics per contact, call the one Hookean kernel, store.
#include "sbdem/contact/pair_forces.hpp"

#include <algorithm>

#include "sbdem/contact/hooke.hpp"

namespace sbdem {

namespace {

template <bool kFriction, bool kSeam>
void pair_range(const ContactParams& p, double dt_s, const WedgeTransform& wedge,
                const ParticleStore& ps, PairList& list, std::size_t begin, std::size_t end) {
  for (std::size_t q = begin; q < end; ++q) {
    const std::uint32_t i = list.first[q], j = list.second[q];
    const int img = kSeam ? list.image[q] : 0;
    auto to_first = [&](Vec3 v) { return kSeam ? wedge.apply(img, v) : v; };
    const Vec3 d = ps.position[i] - to_first(ps.position[j]);
    const double r2 = norm2(d);
    const double reach = ps.radius[i] + ps.radius[j];
    if (r2 >= reach * reach) {
      if constexpr (kFriction) list.spring[q] = Vec3{};
      list.side_force[2 * q] = list.side_force[2 * q + 1] = Vec3{};
      list.side_torque[2 * q] = list.side_torque[2 * q + 1] = Vec3{};
      continue;
    }
    const double dist = std::sqrt(r2);
    const double overlap = reach - dist;
    ContactKinematics c;
    c.normal = (1.0 / dist) * d;
    c.overlap = overlap;
    c.branch_i = ps.radius[i] - 0.5 * overlap;
    c.branch_j = ps.radius[j] - 0.5 * overlap;
    c.v_rel_pred = ps.velocity_pred[i] - to_first(ps.velocity_pred[j]);
    c.w_i_pred = ps.angular_velocity_pred[i];
    c.w_j_pred = to_first(ps.angular_velocity_pred[j]);
    if constexpr (kFriction) {
      c.v_rel_half = ps.velocity[i] - to_first(ps.velocity[j]);
      c.w_i_half = ps.angular_velocity[i];
      c.w_j_half = to_first(ps.angular_velocity[j]);
    }
    const ContactResult r = hooke_contact<kFriction>(p, c, dt_s, list.spring[q]);
    list.side_force[2 * q] = r.force_i;
    list.side_torque[2 * q] = r.torque_i;
    list.side_force[2 * q + 1] = kSeam ? wedge.apply(-img, -r.force_i) : -r.force_i;
    list.side_torque[2 * q + 1] = kSeam ? wedge.apply(-img, r.torque_j) : r.torque_j;
  }
}

}  // namespace

template <bool kFriction>
void compute_pair_forces(const ContactParams& p, double dt_s, const WedgeTransform& wedge,
                         const ParticleStore& ps, PairList& list) {
  pair_range<kFriction, false>(p, dt_s, wedge, ps, list, 0, list.n_plain);
  pair_range<kFriction, true>(p, dt_s, wedge, ps, list, list.n_plain, list.size());
}

void gather_pair_forces(const PairList& list, ParticleStore& ps) {
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    Vec3 f{}, t{};
    for (std::uint32_t s = list.row_begin[k]; s < list.row_begin[k + 1]; ++s) {
      f += list.side_force[list.row_side[s]];
      t += list.side_torque[list.row_side[s]];
    }
    ps.force[k] = f;
    ps.torque[k] = t;
  }
}

namespace {
template <bool kFriction, class WallT>
void wall_pass(const ContactParams& p, double dt_s, const WallT& wall, WallContacts& wc,
               ParticleStore& ps) {
  for (std::size_t q = 0; q < wc.particle.size(); ++q) {
    const std::uint32_t i = wc.particle[q];
    const WallHit hit = wall.hit(ps.position[i]);
    const double overlap = ps.radius[i] - hit.gap_m;
    if (overlap <= 0.0) {
      if constexpr (kFriction) wc.spring[q] = Vec3{};
      wc.force[q] = Vec3{};
      continue;
    }
    ContactKinematics c;
    c.normal = hit.normal;
    c.overlap = overlap;
    c.branch_i = ps.radius[i] - 0.5 * overlap;
    c.branch_j = 0.0;
    const Vec3 v_wall = wall.velocity_at(ps.position[i] - c.branch_i * hit.normal);
    c.v_rel_pred = ps.velocity_pred[i] - v_wall;
    c.w_i_pred = ps.angular_velocity_pred[i];
    if constexpr (kFriction) {
      c.v_rel_half = ps.velocity[i] - v_wall;
      c.w_i_half = ps.angular_velocity[i];
    }
    const ContactResult r = hooke_contact<kFriction>(p, c, dt_s, wc.spring[q]);
    wc.force[q] = r.force_i;
    ps.force[i] += r.force_i;
    ps.torque[i] += r.torque_i;
  }
}
}  // namespace

template <bool kFriction>
void add_wall_forces(const ContactParams& p, double dt_s, const Wall& wall, WallContacts& contacts,
                     ParticleStore& ps) {
  std::visit([&](const auto& w) { wall_pass<kFriction>(p, dt_s, w, contacts, ps); }, wall);
}

Vec3 WallSpringArchive::find(std::int64_t gid) const {
  auto it = std::lower_bound(ids.begin(), ids.end(), gid);
  if (it == ids.end() || *it != gid) return {};
  return springs[static_cast<std::size_t>(it - ids.begin())];
}

void build_wall_contacts(const Wall& wall, const ParticleStore& ps, double skin_m,
                         const WallSpringArchive& archive, WallContacts& contacts) {
  contacts.particle.clear();
  contacts.spring.clear();
  contacts.force.clear();
  std::visit(
      [&](const auto& w) {
        for (std::size_t k = 0; k < ps.n_owned; ++k) {
          if (ps.motion[k] != static_cast<std::uint8_t>(Motion::free)) continue;
          if (w.hit(ps.position[k]).gap_m >= ps.radius[k] + skin_m) continue;
          contacts.particle.push_back(static_cast<std::uint32_t>(k));
          contacts.spring.push_back(archive.ids.empty() ? Vec3{} : archive.find(ps.id[k]));
          contacts.force.push_back(Vec3{});
        }
      },
      wall);
}

WallSpringArchive archive_wall_springs(const ParticleStore& ps, const WallContacts& contacts) {
  std::vector<std::pair<std::int64_t, Vec3>> live;
  for (std::size_t q = 0; q < contacts.particle.size(); ++q)
    if (!(contacts.spring[q] == Vec3{})) live.push_back({ps.id[contacts.particle[q]], contacts.spring[q]});
  std::sort(live.begin(), live.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  WallSpringArchive a;
  for (auto& e : live) {
    a.ids.push_back(e.first);
    a.springs.push_back(e.second);
  }
  return a;
}

void merge_wall_springs(WallSpringArchive& archive, std::vector<std::pair<std::int64_t, Vec3>>& extra) {
  if (extra.empty()) return;
  for (std::size_t e = 0; e < archive.ids.size(); ++e) extra.push_back({archive.ids[e], archive.springs[e]});
  std::sort(extra.begin(), extra.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  extra.erase(std::unique(extra.begin(), extra.end(), [](const auto& a, const auto& b) { return a.first == b.first; }),
              extra.end());
  archive.ids.clear();
  archive.springs.clear();
  for (auto& e : extra) {
    archive.ids.push_back(e.first);
    archive.springs.push_back(e.second);
  }
}

template void compute_pair_forces<true>(const ContactParams&, double, const WedgeTransform&,
                                        const ParticleStore&, PairList&);
template void compute_pair_forces<false>(const ContactParams&, double, const WedgeTransform&,
                                         const ParticleStore&, PairList&);
template void add_wall_forces<true>(const ContactParams&, double, const Wall&, WallContacts&,
                                    ParticleStore&);
template void add_wall_forces<false>(const ContactParams&, double, const Wall&, WallContacts&,
                                     ParticleStore&);

}  // namespace sbdem
