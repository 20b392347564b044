// Timing the engine for `sbdem info` (see the header): build the probe, warm up, time a
// fixed number of steps and one rebuild, slowest rank.
#include "sbdem/app/rate_probe.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "sbdem/contact/contact_params.hpp"
#include "sbdem/engine/simulation.hpp"
#include "sbdem/particles/sphere.hpp"
#include "sbdem/protocol/setup.hpp"

namespace sbdem {

namespace {

constexpr int kWarmup = 20, kTimed = 200;

// A body-centred cubic block of n spheres of radius a, nearest neighbours (8) overlapping by
// 0.1 % of 2a, the next ones (6) at 1.15 diameters, inside the skin: 4 contacts and 7 listed
// pairs per particle, as in a settled bed. Beside the z axis, so any decomposition can cut it.
ParticleStore probe_lattice(std::int64_t n, double a, double rho) {
  const auto cells = static_cast<std::int64_t>(std::ceil(std::cbrt(0.5 * static_cast<double>(n))));
  const double side = 2.0 * (2.0 * a * (1.0 - 1e-3)) / std::sqrt(3.0);  // cube edge
  const double x0 = 2.0 * static_cast<double>(cells) * side;
  ParticleStore ps;
  for (std::int64_t id = 0; id < n; ++id) {
    const std::int64_t c = id / 2, i = c % cells, j = (c / cells) % cells, k = c / (cells * cells);
    const double h = id % 2 == 0 ? 0.0 : 0.5 * side;  // corner or centre of the cell
    const Vec3 x{x0 + static_cast<double>(i) * side + h, static_cast<double>(j) * side + h,
                 a + static_cast<double>(k) * side + h};
    ps.push_back(id, x, {}, {}, a, sphere_mass(a, rho), Motion::free);
  }
  return ps;
}

// Wall seconds of f() on the slowest rank.
template <class F>
double timed(MPI_Comm comm, F f) {
  MPI_Barrier(comm);
  const auto t0 = std::chrono::steady_clock::now();
  f();
  double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  MPI_Allreduce(MPI_IN_PLACE, &s, 1, MPI_DOUBLE, MPI_MAX, comm);
  return s;
}

std::unique_ptr<Simulation> probe_simulation(MPI_Comm comm, const Scene& s,
                                             const DerivedParameters& d, int ranks,
                                             MeasuredRate& r) {
  EngineConfig cfg = engine_config(s, d);
  if (s.kind == SceneKind::particles) {
    InitialState st = particles_scene_state(s);
    r.particles = static_cast<std::int64_t>(st.particles.size());
    r.what = "the scene's own first steps";
    return std::make_unique<Simulation>(comm, cfg, std::move(st.particles), std::move(st.walls));
  }
  const double n = std::min<double>(scene_particle_count(s, d), kMaxProbeParticles);
  r.particles = std::max<std::int64_t>(1, static_cast<std::int64_t>(n));
  cfg.gravity_m_s2 = Vec3{};
  cfg.sector_degrees = 360.0;
  cfg.decomposition = ranks > 1 ? DecompositionKind::metis : DecompositionKind::sectors;
  cfg.friction = s.material.friction > 0.0;
  r.what =
      "a lattice bed of " + std::to_string(r.particles) +
      " spheres of the mean radius (4 contacts and 7 listed pairs each, the scene's contact law" +
      (cfg.friction ? ", friction on" : "") + ")";
  const double omega_r = d.omega_rad_s * s.geometry.r_outer_m;
  r.rebuild_every_steps = omega_r > 0.0 ? 0.5 * d.skin_m / (omega_r * d.dt_s) : 0.0;
  return std::make_unique<Simulation>(
      comm, cfg, probe_lattice(r.particles, d.radius_mean_m, s.material.density_kg_m3),
      std::vector<Wall>{});
}

}  // namespace

double MeasuredRate::seconds(double n_particles, double n_steps) const {
  if (!(particle_steps_per_s > 0.0)) return 0.0;
  const double scale = particles > 0 ? n_particles / static_cast<double>(particles) : 1.0;
  const double rebuilds = rebuild_every_steps > 0.0 ? n_steps / rebuild_every_steps : 0.0;
  return n_particles * n_steps / particle_steps_per_s + rebuilds * rebuild_s * scale;
}

MeasuredRate measure_rate(MPI_Comm comm, const Scene& s, const DerivedParameters& d) {
  MeasuredRate r;
  MPI_Comm_size(comm, &r.ranks);
  std::unique_ptr<Simulation> sim = probe_simulation(comm, s, d, r.ranks, r);
  const bool own_steps = s.kind == SceneKind::particles && d.steps > 0;  // the scene itself
  const auto available = own_steps ? d.steps : std::int64_t{kWarmup + kTimed};
  const std::int64_t warmup = std::min<std::int64_t>(kWarmup, available / 4);
  r.steps = std::max<std::int64_t>(1, std::min<std::int64_t>(kTimed, available - warmup));
  sim->run_steps(warmup);
  const double step_s = timed(comm, [&] { sim->run_steps(r.steps); });
  r.rebuild_s = timed(comm, [&] { sim->repartition(); });
  r.particle_steps_per_s =
      static_cast<double>(r.particles) * static_cast<double>(r.steps) / std::max(step_s, 1e-9);
  return r;
}

}  // namespace sbdem
