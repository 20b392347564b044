// Engine setups and initial states (see the header).
#include "sbdem/protocol/setup.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "sbdem/particles/sphere.hpp"

namespace sbdem {

EngineConfig engine_config(const Scene& s, const DerivedParameters& d) {
  EngineConfig e;
  e.contact = d.contact;
  e.dt_s = d.dt_s;
  e.skin_m = d.skin_m;
  e.gravity_m_s2 = s.gravity_m_s2;
  e.friction = s.material.friction > 0.0;
  e.store_pair_forces = s.averaging.enabled;  // only the averaging reads the pairs' forces
  e.sector_degrees = s.kind == SceneKind::split_bottom ? s.geometry.sector_degrees : 360.0;
  using D = ParallelSpec::Decomposition;
  e.decomposition = s.parallel.decomposition == D::metis     ? DecompositionKind::metis
                    : s.parallel.decomposition == D::sectors ? DecompositionKind::sectors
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
  for (const WallEntry& w : s.walls) {
    if (w.kind == WallEntry::Kind::cylinder)
      st.walls.push_back(CylinderWall{w.radius_m, w.side == WallEntry::Side::inside, 0.0});
    else
      st.walls.push_back(PlaneWall{w.point_m, w.normal, w.velocity_m_s});
  }
  return st;
}

RestartState restart_state(const Checkpoint& c) {
  RestartState rs;
  rs.springs = c.springs;
  rs.time_s = c.info.time_s;
  rs.step = c.info.step;
  rs.drive = Drive{c.info.drive_omega_rad_s, c.info.drive_start_time_s};
  return rs;
}

PackingReport packing_report(const Scene& scene, const DerivedParameters& d, const Simulation& sim,
                             const GlueCounts& glued) {
  const GeometrySpec& g = scene.geometry;
  const ParticleStore& ps = sim.particles();
  double zmax = 0.0, volume = 0.0;
  for (std::size_t k = 0; k < ps.n_owned; ++k)
    zmax = std::max(zmax, ps.position[k].z + ps.radius[k]);
  zmax = sim.domain().max(zmax);
  // Bulk region: away from the walls by twice the glued shell, from the surface by two diameters.
  const double shell = 2.0 * d.radius_mean_m * scene.preparation.shell_radii;
  const double r0 = g.r_inner_m + shell, r1 = g.r_outer_m - shell, z0 = shell,
               z1 = zmax - 4.0 * d.radius_mean_m;
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    const Vec3 x = ps.position[k];
    const double r = std::hypot(x.x, x.y);
    if (r > r0 && r < r1 && x.z > z0 && x.z < z1)
      volume += 4.0 / 3.0 * std::numbers::pi * std::pow(ps.radius[k], 3);
  }
  volume = sim.domain().sum(volume);
  const double wedge = g.sector_degrees * std::numbers::pi / 180.0;
  const double region = 0.5 * wedge * (r1 * r1 - r0 * r0) * std::max(0.0, z1 - z0);
  const Domain& dm = sim.domain();
  return {zmax,
          region > 0 ? volume / region : 0.0,
          dm.sum(glued.inner),
          dm.sum(glued.outer),
          dm.sum(glued.bottom_static),
          dm.sum(glued.bottom_rotating)};
}

std::vector<Wall> phase_walls(const Scene& scene, double omega_rad_s) {
  if (scene.kind == SceneKind::particles) return particles_scene_state(scene).walls;
  return split_bottom_walls(scene.geometry, omega_rad_s);
}

EngineConfig phase_config(const Scene& scene, const DerivedParameters& d, bool friction) {
  EngineConfig cfg = engine_config(scene, d);
  cfg.friction = friction;
  return cfg;
}

std::unique_ptr<Simulation> fresh_simulation(MPI_Comm comm, const Scene& scene,
                                             const DerivedParameters& d,
                                             const std::function<bool()>& stop) {
  if (scene.kind == SceneKind::particles) {
    InitialState st = particles_scene_state(scene);
    return std::make_unique<Simulation>(comm, phase_config(scene, d, scene.material.friction > 0.0),
                                        std::move(st.particles), std::move(st.walls));
  }
  const std::int64_t count = split_bottom_count(scene, d.radius_min_m, d.radius_max_m);
  ParticleStore ps = fill_split_bottom(scene, d.radius_min_m, d.radius_max_m, count, stop);
  int cut = static_cast<std::int64_t>(ps.size()) < count ? 1 : 0;  // a stop came during the fill
  MPI_Allreduce(MPI_IN_PLACE, &cut, 1, MPI_INT, MPI_MAX, comm);
  if (cut != 0) return nullptr;
  return std::make_unique<Simulation>(comm, phase_config(scene, d, false), std::move(ps),
                                      phase_walls(scene, 0.0));
}

std::unique_ptr<Simulation> imported_simulation(MPI_Comm comm, const Scene& scene,
                                                const DerivedParameters& d,
                                                const ParticleStore& particles) {
  return std::make_unique<Simulation>(comm, phase_config(scene, d, false), particles,
                                      phase_walls(scene, 0.0));
}

std::unique_ptr<Simulation> continued_simulation(MPI_Comm comm, const Scene& scene,
                                                 const DerivedParameters& d, const Checkpoint& c,
                                                 bool friction, double walls_omega_rad_s) {
  RestartState rs = restart_state(c);
  if (rs.drive.omega_rad_s != 0.0) rs.drive.spinup_s = d.spinup_s;
  return std::make_unique<Simulation>(comm, phase_config(scene, d, friction), c.particles,
                                      phase_walls(scene, walls_omega_rad_s), rs);
}

bool packing_needs_resettle(const Scene& scene, const Scene& own) {
  const Vec3 g0 = own.gravity_m_s2, g1 = scene.gravity_m_s2;
  return !(g0 == g1) || own.material.contact_law != scene.material.contact_law ||
         linear_stiffness_N_m(own) != linear_stiffness_N_m(scene);
}

}  // namespace sbdem
