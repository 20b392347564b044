// Derived parameters and the initial state of explicit-particle scenes.
#include "sbdem/app/setup.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <unistd.h>

#include "sbdem/app/report.hpp"
#include "sbdem/domain/domain.hpp"
#include "sbdem/domain/ownership.hpp"
#include "sbdem/geometry/split_bottom.hpp"

namespace sbdem {

namespace {
void radius_range(const Scene& s, DerivedParameters& d) {
  d.radius_mean_m = s.particles.radius_mean_m;
  if (s.kind == SceneKind::particles && !s.particles.list.empty()) {
    d.radius_min_m = d.radius_max_m = s.particles.list.front().radius_m;
    for (const auto& p : s.particles.list) {
      d.radius_min_m = std::min(d.radius_min_m, p.radius_m);
      d.radius_max_m = std::max(d.radius_max_m, p.radius_m);
    }
    return;
  }
  d.radius_min_m = 2.0 * d.radius_mean_m / (1.0 + s.particles.radius_ratio);
  d.radius_max_m = s.particles.radius_ratio * d.radius_min_m;
}

// Velocity Verlet is stable for omega dt < 2. The stiffest mode is the smallest particle
// held by about 12 contacts: omega^2 = 12 k_n / m_min (the tangential springs with the
// rotational inertia of a sphere give the same frequency for k_t/k_n = 2/7).
void check_time_step(const Scene& s, DerivedParameters& d) {
  d.dt_stable_s = 2.0 / std::sqrt(12.0 * s.material.stiffness_N_m / d.mass_min_kg);
  std::ostringstream m;
  if (d.dt_s > d.dt_stable_s && !s.time.allow_unstable_dt) {
    m << s.source_path << ": time.dt_fraction: dt = t_c/" << s.time.dt_fraction << " = " << d.dt_s
      << " s is above the stability bound " << d.dt_stable_s << " s = 2/sqrt(12 k_n/m_min) of the smallest "
      << "particle; use dt_fraction >= " << std::ceil(d.contact_time_s / d.dt_stable_s)
      << " (50 is the default), or set time.allow_unstable_dt = true to run anyway";
    throw InputError(m.str());
  }
  if (d.steps_per_contact_min < 10.0) {
    m << s.source_path << ": time.dt_fraction: dt = " << d.dt_s << " s resolves the contact of the smallest pair (t_c = "
      << d.contact_time_min_s << " s) with only " << d.steps_per_contact_min
      << " steps (fewer than 10): restitution and contact forces of small particles lose accuracy";
    d.warnings.push_back(m.str());
  }
}

void run_length(const Scene& s, DerivedParameters& d) {
  if (s.time.steps) {
    d.steps = *s.time.steps;
    d.duration_s = static_cast<double>(d.steps) * d.dt_s;
    return;
  }
  double duration = 0.0;
  if (s.time.duration_s) {
    duration = *s.time.duration_s;
  } else if (s.kind == SceneKind::split_bottom && s.geometry.rotation_hz > 0.0) {
    // The spin-up turns the drive half as far as the full rate would in the same time.
    duration = s.time.rotation_degrees.value_or(180.0) / 360.0 / s.geometry.rotation_hz +
               0.5 * d.spinup_s;
  }
  d.steps = static_cast<std::int64_t>(std::ceil(duration / d.dt_s - 1e-9));
  d.duration_s = static_cast<double>(d.steps) * d.dt_s;
}
}  // namespace

// The cell must hold particles: an annulus a few particles wide, a fill a few layers deep.
void check_cell_fits(const Scene& s, const DerivedParameters& d) {
  if (s.kind != SceneKind::split_bottom) return;
  const GeometrySpec& g = s.geometry;
  std::ostringstream m;
  if (!(g.r_outer_m - g.r_inner_m >= 4.0 * d.radius_max_m))
    m << s.source_path << ": geometry.r_outer, geometry.r_inner: the annulus is " << g.r_outer_m - g.r_inner_m
      << " m wide, narrower than two of the largest particles (" << 4.0 * d.radius_max_m << " m)";
  else if (!(g.fill_height_m >= 2.0 * d.radius_max_m) || !std::isfinite(g.fill_height_m))
    m << s.source_path << ": geometry.fill_height: " << g.fill_height_m
      << " m does not hold one layer of the largest particles (" << 2.0 * d.radius_max_m << " m)";
  if (!m.str().empty()) throw InputError(m.str());
}

DerivedParameters derive_parameters(const Scene& s) {
  DerivedParameters d{};
  radius_range(s, d);
  check_cell_fits(s, d);
  const double rho = s.material.density_kg_m3;
  d.mass_mean_kg = sphere_mass(d.radius_mean_m, rho);
  d.mass_min_kg = sphere_mass(d.radius_min_m, rho);
  d.reduced_mass_kg = 0.5 * d.mass_mean_kg;
  ContactParams& c = d.contact;
  c.k_n = s.material.stiffness_N_m;
  c.eta_n = damping_from_restitution(c.k_n, s.material.restitution, d.reduced_mass_kg);
  c.k_t = s.material.tangential_stiffness_ratio * c.k_n;
  c.eta_t = s.material.tangential_damping_ratio * c.eta_n;
  c.mu_p = s.material.friction;
  d.contact_time_s = contact_time(c.k_n, c.eta_n, d.reduced_mass_kg);
  d.contact_time_min_s = contact_time(c.k_n, c.eta_n, 0.5 * d.mass_min_kg);
  if (!std::isfinite(d.contact_time_s) || !std::isfinite(d.contact_time_min_s)) {
    std::ostringstream m;
    m << s.source_path << ": material.restitution, material.stiffness: the smallest pair is "
      << "overdamped (no real contact time) with eta_n = " << c.eta_n << " kg/s";
    throw InputError(m.str());
  }
  d.dt_s = d.contact_time_s / s.time.dt_fraction;
  d.steps_per_contact_min = d.contact_time_min_s / d.dt_s;
  check_time_step(s, d);
  d.gravity_m_s2 = norm(s.gravity_m_s2);
  d.omega_rad_s = s.kind == SceneKind::split_bottom ? 2.0 * std::numbers::pi * s.geometry.rotation_hz : 0.0;
  d.spinup_s = d.omega_rad_s > 0.0 ? 2.0 * s.time.spinup_degrees * std::numbers::pi / 180.0 / d.omega_rad_s
                                   : 0.0;
  d.skin_m = s.neighbors.skin_fraction * 2.0 * d.radius_mean_m;
  const double diameter = 2.0 * d.radius_mean_m;
  const double inf = std::numeric_limits<double>::infinity();
  d.T_k_s = std::sqrt(d.mass_mean_kg / c.k_n);
  d.T_eta_s = c.eta_n > 0.0 ? d.mass_mean_kg / c.eta_n : inf;
  d.T_g_s = d.gravity_m_s2 > 0.0 ? std::sqrt(diameter / d.gravity_m_s2) : inf;
  d.T_omega_s = d.omega_rad_s > 0.0 ? 2.0 * std::numbers::pi / d.omega_rad_s : inf;
  d.kappa_g = d.T_k_s / d.T_g_s;
  d.kappa = d.kappa_g * d.kappa_g;
  run_length(s, d);
  return d;
}

double scene_particle_count(const Scene& s, const DerivedParameters& d) {
  if (s.kind == SceneKind::particles) return static_cast<double>(s.particles.list.size());
  return split_bottom_count_estimate(s, d.radius_min_m, d.radius_max_m);
}

void check_decomposition(const Scene& s, const DerivedParameters& d, int ranks) {
  if (ranks <= 1 || s.parallel.decomposition != "sectors") return;
  double r_min = s.geometry.r_inner_m + d.radius_min_m;
  if (s.kind == SceneKind::particles) {
    r_min = 1e300;
    for (const ParticleEntry& p : s.particles.list) r_min = std::min(r_min, std::hypot(p.position_m.x, p.position_m.y));
  }
  const WedgeTransform wedge(s.kind == SceneKind::split_bottom ? s.geometry.sector_degrees : 360.0);
  const int max_ranks = SectorMap::max_ranks(wedge, r_min, 2.0 * d.radius_max_m + d.skin_m);
  if (ranks > max_ranks) throw InputError(s.source_path + ": " + sectors_limit_message(ranks, max_ranks));
}

void check_memory(const Scene& s, const DerivedParameters& d, int ranks) {
  const double n = scene_particle_count(s, d);
  const double machine = static_cast<double>(sysconf(_SC_PHYS_PAGES)) * static_cast<double>(sysconf(_SC_PAGE_SIZE));
  // Every rank builds the initial set before keeping its share: the full set must fit once.
  const double need = n * (static_cast<double>(ParticleStore::bytes_per_particle()) +
                           memory_per_particle_bytes() / std::max(1, ranks));
  if (std::isfinite(need) && need < 0.8 * machine) return;
  std::ostringstream m;
  m << s.source_path << ": " << (s.particles.count ? "particles.count" : "geometry.fill_height") << ": " << n
    << " particles need about " << need / 1e9 << " GB per rank, more than this machine's " << machine / 1e9
    << " GB; use fewer particles or more ranks on more nodes";
  throw InputError(m.str());
}

EngineConfig engine_config(const Scene& s, const DerivedParameters& d) {
  EngineConfig e;
  e.contact = d.contact;
  e.dt_s = d.dt_s;
  e.skin_m = d.skin_m;
  e.gravity_m_s2 = s.gravity_m_s2;
  e.friction = s.material.friction > 0.0;
  e.store_pair_forces = s.averaging.enabled;  // only the averaging reads the pairs' forces
  e.sector_degrees = s.kind == SceneKind::split_bottom ? s.geometry.sector_degrees : 360.0;
  e.decomposition = s.parallel.decomposition == "metis"     ? DecompositionKind::metis
                    : s.parallel.decomposition == "sectors" ? DecompositionKind::sectors
                                                            : DecompositionKind::automatic;
  return e;
}

InitialState particles_scene_state(const Scene& s) {
  InitialState st;
  const double rho = s.material.density_kg_m3;
  std::int64_t gid = 0;
  for (const ParticleEntry& p : s.particles.list) {
    const Motion m = p.fixed ? Motion::fixed : Motion::free;
    const Vec3 v = p.fixed ? Vec3{} : p.velocity_m_s;
    const Vec3 w = p.fixed ? Vec3{} : p.angular_velocity_rad_s;
    st.particles.push_back(gid++, p.position_m, v, w, p.radius_m, sphere_mass(p.radius_m, rho), m);
  }
  for (const WallEntry& w : s.walls) st.walls.push_back(PlaneWall{w.point_m, w.normal, w.velocity_m_s});
  return st;
}

RestartState restart_state(const Checkpoint& c) {
  RestartState rs;
  rs.pair_springs = c.springs.pairs;
  rs.wall_springs = c.springs.walls;
  rs.time_s = c.info.time_s;
  rs.step = c.info.step;
  rs.drive = Drive{c.info.drive_omega_rad_s, c.info.drive_start_time_s};
  return rs;
}

}  // namespace sbdem
