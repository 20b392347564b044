// Whole-step benchmark on the peers' settled 37,000-sphere split-bottom packing
// (../shared/bench/settled_N37000.data.gz, or $SBDEM_PACKING): full-ring cell with radii
// 7.35 / 42.5 / 55 mm, k_n = 100 N/m, e = 0.45 for a mean pair (eta_n = 0.011633 kg/s),
// k_t = 2/7 k_n, eta_t = 2/7 eta_n, mu_p = 0.01, dt = t_c/50 = 15.31 us, skin 0.44 mm —
// the parameters of the LAMMPS and LIGGGHTS scripts. Variants show what each scene pays:
//   Shear        friction on, outer cylinder and outer bottom rotating (the full step)
//   Frictionless no tangential springs (the settling phase)
//   StaticWalls  friction on, no rotating walls
//   ForcePass    the force evaluation alone, repeated on the sheared state
//   CostVsN      the full step on 1e4 to 1e6 particles (the packing cut, or stacked in z)
//   Averaging    one toroidal-averaging sample (volume binning, free surface, surface layer)
//                against one shear step: us_per_sample, us_per_step and the sampling
//                interval in steps at which the averaging costs 1 % and 5 % of a run
//   Digest       not a timing: a fingerprint of the state (every state field, force and torque
//                of every particle, order-free sum over ranks of per-particle hashes) after
//                SBDEM_BENCH_STEPS shear steps, counter `digest_lo/hi` (to check that a change
//                of layout or schedule keeps the bits: compare with the build before it)
//   Scene        the shear step of a scene file's prepared packing ($SBDEM_BENCH_SCENE, whose
//                [preparation] packing names a prepared.h5 of the same k_n and gravity): the
//                engine alone, without the run driver's output, guards and averaging
// Counter `particle_steps_per_s` is the figure compared with the peers (slowest rank); the
// us_* counters are microseconds per step in each phase (slowest rank per phase);
// `cpu_particle_steps_per_s` divides by the CPU time of the slowest rank instead of the wall
// time (less sensitive to other jobs on a shared machine, blind to waits in MPI); balance_*
// are the largest rank's share over the mean (owned particles, touching pairs, pair-pass
// time, busy time: 1 is an even split).
// Environment: SBDEM_BENCH_STEPS (steps per iteration, default 1000), SBDEM_BENCH_WARMUP
// (untimed steps, 200), SBDEM_SIMD (sse2|avx2|avx512: pack width of the contact passes),
// SBDEM_BENCH_SKIN_MM (neighbour skin, default 0.44 as the peers), SBDEM_BENCH_SCALE_STEPS,
// SBDEM_BENCH_R_SCALE (the cell's radii 7.35 / 42.5 / 55 mm times this, for $SBDEM_PACKING
// made by bench/make_packing.py at another size: sqrt(N / 37000); default 1; a particle
// outside the scaled cell is an error).
// Shear, Frictionless and StaticWalls also report `resident_bytes_per_particle`: the growth of
// the resident memory of the ranks (summed) from before the packing is read to the end of the
// timed steps, per particle (the engine with its lists, ghosts and the rebuild's work arrays
// kept in the heap; one benchmark per process for a clean figure), and
// `heap_bytes_per_particle`: the growth of the bytes allocated and not freed (glibc's
// mallinfo2, summed over the ranks): the live data without the freed heap kept for reuse.
#include <benchmark/benchmark.h>
#include <malloc.h>
#include <mpi.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <memory>
#include <numbers>
#include <numeric>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "sbdem/averaging/toroidal.hpp"
#include "sbdem/contact/contact_params.hpp"
#include "sbdem/engine/simulation.hpp"
#include "sbdem/geometry/split_bottom.hpp"
#include "sbdem/io/checkpoint.hpp"
#include "sbdem/io/lammps_data.hpp"
#include "sbdem/io/scene_file.hpp"
#include "sbdem/particles/sphere.hpp"
#include "sbdem/protocol/setup.hpp"
#include "sbdem/scene/scene.hpp"

namespace {

using namespace sbdem;

std::string packing_path() {
  if (const char* p = std::getenv("SBDEM_PACKING")) return p;
  return std::string(SBDEM_SOURCE_DIR) + "/../shared/bench/settled_N37000.data.gz";
}

std::int64_t env_steps(const char* name, std::int64_t fallback) {
  const char* v = std::getenv(name);
  return v ? std::atoll(v) : fallback;
}
double env_value(const char* name, double fallback) {
  const char* v = std::getenv(name);
  return v ? std::atof(v) : fallback;
}

// The packing with n particles: the n lowest of the file's (n < 37,000), or the file's packing
// stacked on itself in z until n are reached (copies of the settled bed, each 0.1 mm above
// the top of the one below, inside the same walls: about the same contacts per particle, for
// the cost against N; the copies above the first settle by up to a particle radius).
ParticleStore packing_of_size(ParticleStore file, std::int64_t n) {
  const std::size_t m = file.size();
  double top = 0.0, a_max = 0.0;
  for (std::size_t k = 0; k < m; ++k)
    top = std::max(top, file.position[k].z), a_max = std::max(a_max, file.radius[k]);
  std::vector<std::size_t> by_z(m);
  std::iota(by_z.begin(), by_z.end(), 0);
  std::sort(by_z.begin(), by_z.end(),
            [&](std::size_t a, std::size_t b) { return file.position[a].z < file.position[b].z; });
  ParticleStore out;
  for (std::int64_t id = 0; id < n; ++id) {
    const std::size_t copy = static_cast<std::size_t>(id) / m,
                      k = by_z[static_cast<std::size_t>(id) % m];
    const Vec3 x =
        file.position[k] + Vec3{0.0, 0.0, static_cast<double>(copy) * (top + a_max + 1e-4)};
    out.push_back(id, x, file.velocity[k], file.angular_velocity[k], file.radius[k], file.mass[k],
                  Motion::free);
  }
  return out;
}

// n = 0: the file's packing as it is.
std::unique_ptr<Simulation> make_simulation(bool friction, bool rotating, std::int64_t n = 0,
                                            bool store_pair_forces = false) {
  ImportedPacking pk = read_lammps_data(packing_path());
  const double a_mean = 1.1e-3, k_n = 100.0;
  const double m = sphere_mass(a_mean, pk.density_kg_m3);
  const double eta_n = damping_from_restitution(k_n, 0.45, 0.5 * m);
  EngineConfig cfg;
  cfg.contact = {k_n, eta_n, 2.0 / 7.0 * k_n, 2.0 / 7.0 * eta_n, 0.01};
  cfg.dt_s = contact_time(k_n, eta_n, 0.5 * m) / 50.0;
  cfg.skin_m = 1e-3 * env_value("SBDEM_BENCH_SKIN_MM", 0.44);
  cfg.gravity_m_s2 = {0, 0, -9.81};
  cfg.friction = friction;
  cfg.store_pair_forces = store_pair_forces;  // off but for the Averaging case (as the peers)
  cfg.sector_degrees = 360.0;
  const double scale = env_value("SBDEM_BENCH_R_SCALE", 1.0);
  GeometrySpec g{0.00735 * scale, 0.0425 * scale, 0.055 * scale, 360.0, 0.01, 0.04};
  for (std::size_t k = 0; k < pk.particles.size(); ++k) {
    const Vec3 x = pk.particles.position[k];
    const double r = std::hypot(x.x, x.y);
    if (n == 0 && (r < g.r_inner_m || r > g.r_outer_m))  // a wrong scale, not an overlap
      throw std::runtime_error(packing_path() + ": particle " + std::to_string(k) +
                               " lies outside the cell of radii x" + std::to_string(scale) +
                               " (set SBDEM_BENCH_R_SCALE to the packing's scale)");
  }
  const double omega = rotating ? 2.0 * std::numbers::pi * g.rotation_hz : 0.0;
  ParticleStore particles =
      n > 0 ? packing_of_size(std::move(pk.particles), n) : std::move(pk.particles);
  auto sim = std::make_unique<Simulation>(MPI_COMM_WORLD, cfg, std::move(particles),
                                          split_bottom_walls(g, omega));
  sim->run_steps(env_steps("SBDEM_BENCH_WARMUP", 200));  // untimed: lists in their steady state
  return sim;
}

// Resident memory of this process, bytes.
double resident_bytes() {
  std::ifstream statm("/proc/self/statm");
  double pages = 0.0, resident = 0.0;
  statm >> pages >> resident;
  return resident * static_cast<double>(sysconf(_SC_PAGESIZE));
}

// Bytes allocated and not freed in this process (glibc's count).
double heap_bytes() {
  return static_cast<double>(mallinfo2().uordblks);
}

// CPU time of this process, seconds.
double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// SBDEM_SIMD=sse2|avx2|avx512 forces the pack width of the pair pass (default: widest).
void select_simd() {
  const char* v = std::getenv("SBDEM_SIMD");
  if (!v) return;
  for (SimdLevel l : {SimdLevel::sse2, SimdLevel::avx2, SimdLevel::avx512})
    if (std::string(v) == simd_name(l)) set_simd_level(l);
}

// Largest over ranks against the mean: 1 is a perfect balance.
double max_over_mean(double x) {
  double max = x, sum = x;
  MPI_Allreduce(MPI_IN_PLACE, &max, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &sum, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  int ranks = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  return sum > 0.0 ? max * ranks / sum : 1.0;
}

// How evenly the ranks share the work (largest rank / mean): owned particles, touching listed
// pairs (the pair pass's work; seam pairs count on both ranks) and the busy time per step (all
// phases but the rebuild vote, where a rank waits for the slowest).
void report_balance(benchmark::State& state, const Simulation& sim) {
  const PhaseTimes& t = sim.phase_times();
  const auto& touching = sim.pairs().touching;
  const double contacts = static_cast<double>(std::count(touching.begin(), touching.end(), 1));
  state.counters["balance_owned"] = max_over_mean(static_cast<double>(sim.particles().n_owned));
  state.counters["balance_contacts"] = max_over_mean(contacts);
  state.counters["balance_pairs_time"] = max_over_mean(t.pair_contacts);
  state.counters["balance_busy_time"] = max_over_mean(t.total() - t.rebuild_check);
}

// Counters of a stepping benchmark: rate, contacts, rebuilds and the time per phase.
void report(benchmark::State& state, const Simulation& sim, std::int64_t steps, double total_s) {
  const double n = static_cast<double>(sim.total_particles());
  state.counters["particles"] = n;
  state.counters["particle_steps_per_s"] =
      n * static_cast<double>(steps) * static_cast<double>(state.iterations()) / total_s;
  state.counters["rebuilds"] = static_cast<double>(sim.rebuild_count());
  const ContactStats cs = sim.contact_stats();
  state.counters["listed_pairs_per_particle"] =
      static_cast<double>(sim.domain().sum(static_cast<std::int64_t>(sim.pairs().size()))) / n;
  state.counters["pair_contacts_per_particle"] = static_cast<double>(cs.pair_contacts) / n;
  state.counters["wall_contacts_per_particle"] = static_cast<double>(cs.wall_contacts) / n;
  state.counters["ghosts_per_particle"] =
      static_cast<double>(sim.domain().sum(static_cast<std::int64_t>(sim.particles().n_ghost()))) /
      n;
  // Time per step of each phase, microseconds, slowest rank.
  const PhaseTimes& t = sim.phase_times();
  const std::pair<const char*, double> phases[] = {
      {"us_integrate", t.integrate}, {"us_rebuild_check", t.rebuild_check},
      {"us_rebuild", t.rebuild},     {"us_ghosts", t.ghosts},
      {"us_pairs", t.pair_contacts}, {"us_walls", t.wall_contacts}};
  for (const auto& [name, seconds] : phases) {
    double s = seconds;
    MPI_Allreduce(MPI_IN_PLACE, &s, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
    state.counters[name] = 1e6 * s / static_cast<double>(std::max<std::int64_t>(t.steps, 1));
  }
  report_balance(state, sim);
}

// The timed iterations of `steps` steps each: wall seconds in total (slowest rank per
// iteration); counter cpu_particle_steps_per_s from the CPU time of the slowest rank.
double timed_steps(benchmark::State& state, Simulation& sim, std::int64_t steps) {
  sim.reset_phase_times();
  double total_s = 0.0, cpu_s = 0.0;
  for (auto _ : state) {
    MPI_Barrier(MPI_COMM_WORLD);
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = cpu_seconds();
    sim.run_steps(steps);
    double s[2] = {std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
                   cpu_seconds() - c0};
    MPI_Allreduce(MPI_IN_PLACE, s, 2, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
    state.SetIterationTime(s[0]);
    total_s += s[0];
    cpu_s += s[1];
  }
  report(state, sim, steps, total_s);
  state.counters["cpu_particle_steps_per_s"] = static_cast<double>(sim.total_particles()) *
                                               static_cast<double>(steps) *
                                               static_cast<double>(state.iterations()) / cpu_s;
  return total_s;
}

void run(benchmark::State& state, bool friction, bool rotating) {
  static std::unique_ptr<Simulation> sim;
  select_simd();
  const double rss0 = resident_bytes(), heap0 = heap_bytes();
  try {
    sim = make_simulation(friction, rotating);
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return;
  }
  timed_steps(state, *sim, env_steps("SBDEM_BENCH_STEPS", state.range(0)));
  double grown[2] = {resident_bytes() - rss0, heap_bytes() - heap0};
  MPI_Allreduce(MPI_IN_PLACE, grown, 2, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  const double n = static_cast<double>(sim->total_particles());
  state.counters["resident_bytes_per_particle"] = grown[0] / n;
  state.counters["heap_bytes_per_particle"] = grown[1] / n;
  sim.reset();
}

// The force evaluation alone (ghost refresh, pair and wall passes, accelerations), repeated
// on the sheared state: particle evaluations per second.
void ForcePass(benchmark::State& state) {
  select_simd();
  std::unique_ptr<Simulation> sim = make_simulation(true, true);
  const std::int64_t passes = env_steps("SBDEM_BENCH_STEPS", state.range(0));
  double total_s = 0.0;
  for (auto _ : state) {
    MPI_Barrier(MPI_COMM_WORLD);
    const auto t0 = std::chrono::steady_clock::now();
    for (std::int64_t k = 0; k < passes; ++k) sim->recompute_forces();
    double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    MPI_Allreduce(MPI_IN_PLACE, &s, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
    state.SetIterationTime(s);
    total_s += s;
  }
  const double n = static_cast<double>(sim->total_particles());
  state.counters["particle_passes_per_s"] =
      n * static_cast<double>(passes) * static_cast<double>(state.iterations()) / total_s;
}

// Cost against N: the full step on the packing cut or stacked to N = range(0) particles,
// SBDEM_BENCH_SCALE_STEPS (default 200) steps; also the resident memory per particle.
void CostVsN(benchmark::State& state) {
  select_simd();
  const double rss0 = resident_bytes();
  std::unique_ptr<Simulation> sim = make_simulation(true, true, state.range(0));
  const std::int64_t steps = env_steps("SBDEM_BENCH_SCALE_STEPS", 200);
  const double total_s = timed_steps(state, *sim, steps);
  const double n = static_cast<double>(sim->total_particles());
  state.counters["ns_per_particle_step"] =
      1e9 * total_s / (n * static_cast<double>(steps) * static_cast<double>(state.iterations()));
  double rss = resident_bytes() - rss0;
  MPI_Allreduce(MPI_IN_PLACE, &rss, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  state.counters["resident_bytes_per_particle"] = rss / n;
}

// One averaging sample against one step of the sheared 37k ring (grid dr = dz = 4.4 mm).
void Averaging(benchmark::State& state) {
  select_simd();
  std::unique_ptr<Simulation> sim = make_simulation(true, true, 0, true);
  AveragerConfig c;
  c.r_inner_m = 0.00735, c.r_outer_m = 0.055, c.z_top_m = 0.05, c.dr_m = 4.4e-3, c.dz_m = 4.4e-3;
  c.sector_degrees = 360.0, c.diameter_mean_m = 2.2e-3, c.density_kg_m3 = 2000.0;
  c.stiffness_N_m = 100.0;
  c.binning = state.range(0) == 0   ? Binning::volume
              : state.range(0) == 1 ? Binning::branch
                                    : Binning::centre;
  ToroidalAverager avg(c);
  avg.set_walls(*sim, MPI_COMM_WORLD);
  const std::int64_t steps = 200, samples = 20;
  double sample_s = 0.0, step_s = 0.0;
  for (auto _ : state) {
    MPI_Barrier(MPI_COMM_WORLD);
    auto t0 = std::chrono::steady_clock::now();
    sim->run_steps(steps);
    double a = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    MPI_Barrier(MPI_COMM_WORLD);
    t0 = std::chrono::steady_clock::now();
    for (std::int64_t k = 0; k < samples; ++k) avg.sample(*sim, MPI_COMM_WORLD);
    double b = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    MPI_Allreduce(MPI_IN_PLACE, &a, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
    MPI_Allreduce(MPI_IN_PLACE, &b, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
    state.SetIterationTime(b);
    step_s += a / steps, sample_s += b / samples;
  }
  const double it = static_cast<double>(state.iterations());
  state.counters["us_per_sample"] = 1e6 * sample_s / it;
  state.counters["us_per_step"] = 1e6 * step_s / it;
  state.counters["steps_per_sample_for_1pct"] = sample_s / (0.01 * step_s);
  state.counters["steps_per_sample_for_5pct"] = sample_s / (0.05 * step_s);
}

// The shear phase of $SBDEM_BENCH_SCENE from its prepared packing, as `sbdem run` enters it
// (rotating walls, friction as the scene says, drive started), SBDEM_BENCH_WARMUP untimed steps.
std::unique_ptr<Simulation> scene_simulation(const std::string& path) {
  const Scene scene = read_scene_file(path);
  const DerivedParameters d = derive_parameters(scene);
  const Checkpoint c = read_checkpoint(scene.preparation.packing);
  const Scene own = parse_scene(c.info.scene_text, c.path + ":/run/scene");
  if (own.material.stiffness_N_m != scene.material.stiffness_N_m ||
      !(own.gravity_m_s2 == scene.gravity_m_s2))
    return nullptr;  // sbdem run would re-settle first
  const RestartState rs = restart_state(c);
  EngineConfig cfg = engine_config(scene, d);
  cfg.friction = false;
  auto sim = std::make_unique<Simulation>(MPI_COMM_WORLD, cfg, c.particles,
                                          split_bottom_walls(scene.geometry, 0.0), rs);
  sim->set_walls(split_bottom_walls(scene.geometry, d.omega_rad_s));
  sim->set_friction(scene.material.friction > 0.0);
  sim->start_drive(d.omega_rad_s);
  sim->run_steps(env_steps("SBDEM_BENCH_WARMUP", 200));
  return sim;
}

void SceneShear(benchmark::State& state) {
  select_simd();
  std::unique_ptr<Simulation> sim = scene_simulation(std::getenv("SBDEM_BENCH_SCENE"));
  if (!sim) {
    state.SkipWithError("the prepared packing has another k_n or gravity (sbdem run re-settles)");
    return;
  }
  timed_steps(state, *sim, env_steps("SBDEM_BENCH_STEPS", state.range(0)));
}

// FNV-1a over bytes, continuing from h.
std::uint64_t fnv1a(const void* data, std::size_t n, std::uint64_t h = 1469598103934665603ull) {
  const auto* b = static_cast<const unsigned char*>(data);
  for (std::size_t k = 0; k < n; ++k) h = (h ^ b[k]) * 1099511628211ull;
  return h;
}

void Digest(benchmark::State& state) {
  select_simd();
  std::unique_ptr<Simulation> sim = make_simulation(true, true);
  const std::int64_t steps = env_steps("SBDEM_BENCH_STEPS", state.range(0));
  std::uint64_t digest = 0;
  for (auto _ : state) {
    sim->run_steps(steps);
    const ParticleStore& ps = sim->particles();
    std::vector<unsigned char> row(ParticleStore::state_bytes());
    std::uint64_t sum = 0;
    for (std::size_t k = 0; k < ps.n_owned; ++k) {
      ps.pack_state(k, row.data());
      std::uint64_t h = fnv1a(row.data(), row.size());
      h = fnv1a(&ps.force[k], sizeof(Vec3), h);
      sum += fnv1a(&ps.torque[k], sizeof(Vec3), h);
    }
    MPI_Allreduce(&sum, &digest, 1, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
    state.SetIterationTime(1.0);
  }
  state.counters["digest_hi"] = static_cast<double>(digest >> 32);
  state.counters["digest_lo"] = static_cast<double>(digest & 0xffffffffu);
  state.counters["steps"] = static_cast<double>(sim->step_count());
  state.counters["rebuilds"] = static_cast<double>(sim->rebuild_count());
}

void Shear(benchmark::State& s) {
  run(s, true, true);
}
void Frictionless(benchmark::State& s) {
  run(s, false, true);
}
void StaticWalls(benchmark::State& s) {
  run(s, true, false);
}

BENCHMARK(ForcePass)->Arg(1000)->Iterations(2)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(Shear)->Arg(1000)->Iterations(2)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(Frictionless)->Arg(1000)->Iterations(2)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(StaticWalls)->Arg(1000)->Iterations(2)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(Digest)->Arg(1000)->Iterations(1)->UseManualTime();
BENCHMARK(Averaging)->Arg(0)->Arg(1)->Arg(2)->Iterations(2)->UseManualTime()->Unit(
    benchmark::kMillisecond);
BENCHMARK(CostVsN)
    ->Arg(10000)
    ->Arg(37000)
    ->Arg(111000)
    ->Arg(370000)
    ->Arg(1000000)
    ->Iterations(1)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

// Registered only when $SBDEM_BENCH_SCENE names a scene.
const bool scene_registered = [] {
  if (std::getenv("SBDEM_BENCH_SCENE") == nullptr) return false;
  benchmark::RegisterBenchmark("Scene", SceneShear)
      ->Arg(1000)
      ->Iterations(2)
      ->UseManualTime()
      ->Unit(benchmark::kMillisecond);
  return true;
}();

}  // namespace
