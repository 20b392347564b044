// The run driver: prolog (initial state, outputs opened), loop (phases of steps with the
// progress line and snapshots), epilog (final snapshot, run.json).
// Scenes of kind "particles" have one phase; "split_bottom" has the protocol of SPEC 3:
// settle frictionless under gravity, glue the wall shells, then shear with friction on.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <numbers>

#include "sbdem/app/report.hpp"
#include "sbdem/geometry/split_bottom.hpp"
#include "sbdem/io/h5md.hpp"

namespace sbdem {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Steps a phase, printing progress on rank 0 about every 2 s and writing snapshots.
class PhaseRunner {
 public:
  PhaseRunner(const RunContext& ctx, Simulation& sim, ParticleSnapshotWriter& writer)
      : ctx_(ctx), sim_(sim), writer_(writer) {
    const double interval = ctx.scene.output.snapshot_interval_s;
    snapshot_every_ = interval > 0.0 ? std::max<std::int64_t>(1, std::llround(interval / sim.config().dt_s)) : 0;
    MPI_Comm_rank(ctx.comm, &rank_);
  }
  // Runs n steps (or until stop() says so, checked every check_every steps).
  template <class Stop>
  void run(const char* phase, std::int64_t n, std::int64_t check_every, Stop stop) {
    const auto t0 = Clock::now();
    const std::int64_t start = sim_.step_count();
    for (std::int64_t s = 1; s <= n; ++s) {
      sim_.step();
      if (snapshot_every_ > 0 && sim_.step_count() % snapshot_every_ == 0) snapshot();
      if (s % check_every == 0 && stop()) break;
      if (s % 50 == 0 && progress_due()) print_progress(phase, sim_.step_count() - start, n, t0);
    }
    particle_steps_ += static_cast<double>(sim_.step_count() - start) * static_cast<double>(n_total());
  }
  void snapshot() {
    if (writer_.snapshots_written() > 0 && last_snapshot_step_ == sim_.step_count()) return;
    writer_.write(sim_.particles(), sim_.step_count(), sim_.time());
    last_snapshot_step_ = sim_.step_count();
  }
  double particle_steps() const { return particle_steps_; }
  std::int64_t n_total() const { return n_total_; }
  void set_total(std::int64_t n) { n_total_ = n; }

 private:
  bool progress_due() {
    int due = 0;
    if (rank_ == 0 && !ctx_.quiet && seconds_since(last_print_) > 2.0) due = 1;
    MPI_Bcast(&due, 1, MPI_INT, 0, ctx_.comm);
    return due != 0;
  }
  void print_progress(const char* phase, std::int64_t done, std::int64_t n, Clock::time_point t0) {
    const double ke = sim_.energies().kinetic_translational;
    last_print_ = Clock::now();
    if (rank_ != 0) return;
    const double wall = seconds_since(t0), rate = static_cast<double>(done) / wall;
    const double eta = rate > 0 ? static_cast<double>(n - done) / rate : 0.0;
    const double phi = sim_.drive().angle_rad(sim_.time()) * 180.0 / std::numbers::pi;
    std::printf("[%s] step %lld/%lld  phi %.2f deg  t %.5g s  %.0f steps/s  ETA %.0f s  KE %.4g J\n",
                phase, static_cast<long long>(done), static_cast<long long>(n), phi, sim_.time(), rate,
                eta, ke);
    std::fflush(stdout);
  }

  const RunContext& ctx_;
  Simulation& sim_;
  ParticleSnapshotWriter& writer_;
  std::int64_t snapshot_every_ = 0;
  std::int64_t last_snapshot_step_ = -1;
  std::int64_t n_total_ = 0;
  double particle_steps_ = 0.0;
  int rank_ = 0;
  Clock::time_point last_print_ = Clock::now();
};

std::int64_t global_count(MPI_Comm comm, const ParticleStore& ps) {
  std::int64_t n = static_cast<std::int64_t>(ps.n_owned), total = 0;
  MPI_Allreduce(&n, &total, 1, MPI_INT64_T, MPI_SUM, comm);
  return total;
}

// Settle frictionless under gravity until the mean kinetic energy per particle is below
// settle_ke_fraction * m g d (after at least the free-fall time from the top of the fill).
JsonValue settle(const RunContext& ctx, Simulation& sim, PhaseRunner& runner) {
  const DerivedParameters& d = ctx.derived;
  const PreparationSpec& prep = ctx.scene.preparation;
  const double threshold = prep.settle_ke_fraction * d.mass_mean_kg * d.gravity_m_s2 * 2.0 * d.radius_mean_m;
  double top = 0.0;
  for (std::size_t k = 0; k < sim.particles().n_owned; ++k) top = std::max(top, sim.particles().position[k].z);
  const double fall_s = d.gravity_m_s2 > 0 ? std::sqrt(2.0 * sim.domain().max(top) / d.gravity_m_s2) : 0.0;
  const auto n_total = static_cast<double>(runner.n_total());
  double ke_per_particle = 0.0;
  auto settled = [&]() {
    ke_per_particle = sim.energies().kinetic_translational / n_total;
    return sim.time() > fall_s && ke_per_particle < threshold;
  };
  const auto max_steps = static_cast<std::int64_t>(std::ceil(prep.settle_max_s / d.dt_s));
  runner.run("settle", max_steps, 200, settled);
  JsonValue j = JsonValue::object();
  j.set("steps", sim.step_count()).set("simulated_s", sim.time());
  j.set("ke_per_particle_J", ke_per_particle).set("threshold_J", threshold);
  j.set("criterion", "mean KE per particle < settle_ke_fraction * m g d");
  j.set("settled", ke_per_particle < threshold);
  return j;
}

// Packing fraction of the free particles below the fill height (over the wedge annulus).
JsonValue packing_report(const RunContext& ctx, const Simulation& sim, const GlueCounts& glued) {
  const GeometrySpec& g = ctx.scene.geometry;
  const ParticleStore& ps = sim.particles();
  double zmax = 0.0, volume = 0.0;
  for (std::size_t k = 0; k < ps.n_owned; ++k) zmax = std::max(zmax, ps.position[k].z + ps.radius[k]);
  zmax = sim.domain().max(zmax);
  // Bulk region: away from the walls by twice the glued shell, from the surface by two diameters.
  const double shell = 2.0 * ctx.derived.radius_mean_m * ctx.scene.preparation.shell_radii;
  const double r0 = g.r_inner_m + shell, r1 = g.r_outer_m - shell, z0 = shell, z1 = zmax - 4.0 * ctx.derived.radius_mean_m;
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    const Vec3 x = ps.position[k];
    const double r = std::hypot(x.x, x.y);
    if (r > r0 && r < r1 && x.z > z0 && x.z < z1) volume += 4.0 / 3.0 * std::numbers::pi * std::pow(ps.radius[k], 3);
  }
  volume = sim.domain().sum(volume);
  const double wedge = g.sector_degrees * std::numbers::pi / 180.0;
  const double region = 0.5 * wedge * (r1 * r1 - r0 * r0) * std::max(0.0, z1 - z0);
  JsonValue j = JsonValue::object();
  j.set("fill_height_m", zmax).set("packing_fraction_bulk", region > 0 ? volume / region : 0.0);
  j.set("glued_inner", sim.domain().sum(glued.inner)).set("glued_outer", sim.domain().sum(glued.outer));
  j.set("glued_bottom_static", sim.domain().sum(glued.bottom_static));
  j.set("glued_bottom_rotating", sim.domain().sum(glued.bottom_rotating));
  return j;
}

std::unique_ptr<Simulation> initial_simulation(const RunContext& ctx) {
  const EngineConfig cfg = engine_config(ctx.scene, ctx.derived);
  if (ctx.scene.kind == SceneKind::particles) {
    InitialState st = particles_scene_state(ctx.scene);
    return std::make_unique<Simulation>(ctx.comm, cfg, std::move(st.particles), std::move(st.walls));
  }
  const DerivedParameters& d = ctx.derived;
  const std::int64_t count = split_bottom_count(ctx.scene, d.radius_min_m, d.radius_max_m);
  ParticleStore ps = fill_split_bottom(ctx.scene, d.radius_min_m, d.radius_max_m, count);
  EngineConfig settle_cfg = cfg;
  settle_cfg.friction = false;
  return std::make_unique<Simulation>(ctx.comm, settle_cfg, std::move(ps), split_bottom_walls(ctx.scene.geometry, 0.0));
}

void write_run_json(const RunContext& ctx, const Simulation& sim, const PhaseRunner& runner,
                    const Energies& e0, double wall_s, JsonValue protocol) {
  int ranks = 1;
  MPI_Comm_size(ctx.comm, &ranks);
  const Energies e1 = sim.energies();
  const ContactStats cs = sim.contact_stats();
  JsonValue j = JsonValue::object();
  j.set("sbdem_version", SBDEM_VERSION).set("scene_file", ctx.scene.source_path);
  j.set("scene", ctx.scene.source_text).set("ranks", ranks).set("particles", runner.n_total());
  j.set("steps", sim.step_count()).set("simulated_time_s", sim.time()).set("wall_seconds", wall_s);
  j.set("particle_steps_per_second", wall_s > 0 ? runner.particle_steps() / wall_s : 0.0);
  j.set("neighbor_rebuilds", sim.rebuild_count());
  j.set("parameters", parameters_json(ctx.scene, ctx.derived));
  JsonValue energy = JsonValue::object();
  energy.set("initial", energies_json(e0)).set("final", energies_json(e1));
  j.set("energy", std::move(energy));
  JsonValue contacts = JsonValue::object();
  contacts.set("pair_contacts", cs.pair_contacts).set("wall_contacts", cs.wall_contacts);
  contacts.set("max_overlap_m", cs.max_overlap_m);
  contacts.set("max_overlap_over_mean_diameter", cs.max_overlap_m / (2.0 * ctx.derived.radius_mean_m));
  j.set("contacts", std::move(contacts));
  if (!protocol.is_null()) j.set("protocol", std::move(protocol));
  int rank = 0;
  MPI_Comm_rank(ctx.comm, &rank);
  if (rank == 0) write_json_file((std::filesystem::path(ctx.out_dir) / "run.json").string(), j);
}

}  // namespace

void run_scene(const RunContext& ctx) {
  const auto t0 = Clock::now();
  int rank = 0;
  MPI_Comm_rank(ctx.comm, &rank);
  if (rank == 0) std::filesystem::create_directories(ctx.out_dir);
  MPI_Barrier(ctx.comm);
  std::unique_ptr<Simulation> sim = initial_simulation(ctx);
  const std::int64_t n_total = global_count(ctx.comm, sim->particles());
  ParticleSnapshotWriter writer((std::filesystem::path(ctx.out_dir) / "particles.h5").string(), ctx.comm, n_total);
  PhaseRunner runner(ctx, *sim, writer);
  runner.set_total(n_total);
  runner.snapshot();
  JsonValue protocol;
  if (ctx.scene.kind == SceneKind::split_bottom) {
    protocol = JsonValue::object();
    protocol.set("settle", settle(ctx, *sim, runner));
    const double shell = ctx.scene.preparation.shell_radii * ctx.derived.radius_mean_m;
    const GlueCounts glued = glue_wall_shells(sim->particles(), ctx.scene.geometry, shell);
    protocol.set("packing", packing_report(ctx, *sim, glued));
    sim->set_walls(split_bottom_walls(ctx.scene.geometry, ctx.derived.omega_rad_s));
    sim->set_friction(ctx.scene.material.friction > 0.0);
    sim->start_drive(ctx.derived.omega_rad_s);
  }
  const Energies e0 = sim->energies();
  runner.run(ctx.scene.kind == SceneKind::split_bottom ? "shear" : "run", ctx.derived.steps, 1 << 30,
             [] { return false; });
  runner.snapshot();
  writer.close();
  write_run_json(ctx, *sim, runner, e0, seconds_since(t0), std::move(protocol));
  if (rank == 0 && !ctx.quiet)
    std::printf("sbdem: done: %lld particles, %lld steps, %.1f s wall; outputs in %s\n",
                static_cast<long long>(n_total), static_cast<long long>(sim->step_count()), seconds_since(t0),
                ctx.out_dir.c_str());
}

}  // namespace sbdem
