// Whole-step benchmark on the peers' settled 37,000-sphere split-bottom packing
// (../shared/bench/settled_N37000.data.gz, or $SBDEM_PACKING): full-ring cell with radii
// 7.35 / 42.5 / 55 mm, k_n = 100 N/m, e = 0.45 for a mean pair (eta_n = 0.011633 kg/s),
// k_t = 2/7 k_n, eta_t = 2/7 eta_n, mu_p = 0.01, dt = t_c/50 = 15.31 us, skin 0.44 mm —
// the parameters of the LAMMPS and LIGGGHTS scripts. Variants show what each scene pays:
//   Shear        friction on, outer cylinder and outer bottom rotating (the full step)
//   Frictionless no tangential springs (the settling phase)
//   StaticWalls  friction on, no rotating walls
// Counter `particle_steps_per_s` is the figure compared with the peers (slowest rank).
#include <benchmark/benchmark.h>
#include <mpi.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <numbers>
#include <string>

#include "sbdem/app/simulation.hpp"
#include "sbdem/contact/contact_params.hpp"
#include "sbdem/geometry/split_bottom.hpp"
#include "sbdem/io/lammps_data.hpp"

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

std::unique_ptr<Simulation> make_simulation(bool friction, bool rotating) {
  ImportedPacking pk = read_lammps_data(packing_path());
  const double a_mean = 1.1e-3, k_n = 100.0;
  const double m = sphere_mass(a_mean, pk.density_kg_m3);
  const double eta_n = damping_from_restitution(k_n, 0.45, 0.5 * m);
  EngineConfig cfg;
  cfg.contact = {k_n, eta_n, 2.0 / 7.0 * k_n, 2.0 / 7.0 * eta_n, 0.01};
  cfg.dt_s = contact_time(k_n, eta_n, 0.5 * m) / 50.0;
  cfg.skin_m = 0.44e-3;
  cfg.gravity_m_s2 = {0, 0, -9.81};
  cfg.friction = friction;
  cfg.sector_degrees = 360.0;
  GeometrySpec g{0.00735, 0.0425, 0.055, 360.0, 0.01, 0.04};
  const double omega = rotating ? 2.0 * std::numbers::pi * g.rotation_hz : 0.0;
  auto sim = std::make_unique<Simulation>(MPI_COMM_WORLD, cfg, std::move(pk.particles), split_bottom_walls(g, omega));
  sim->run_steps(env_steps("SBDEM_BENCH_WARMUP", 200));  // untimed: lists in their steady state
  return sim;
}

void run(benchmark::State& state, bool friction, bool rotating) {
  static std::unique_ptr<Simulation> sim;
  sim = make_simulation(friction, rotating);
  const std::int64_t steps = env_steps("SBDEM_BENCH_STEPS", state.range(0));
  double total_s = 0.0;
  for (auto _ : state) {
    MPI_Barrier(MPI_COMM_WORLD);
    const auto t0 = std::chrono::steady_clock::now();
    sim->run_steps(steps);
    double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    MPI_Allreduce(MPI_IN_PLACE, &s, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
    state.SetIterationTime(s);
    total_s += s;
  }
  const double n = static_cast<double>(sim->total_particles());
  state.counters["particles"] = n;
  state.counters["particle_steps_per_s"] =
      n * static_cast<double>(steps) * static_cast<double>(state.iterations()) / total_s;
  state.counters["rebuilds"] = static_cast<double>(sim->rebuild_count());
  const ContactStats cs = sim->contact_stats();
  state.counters["listed_pairs_per_particle"] =
      static_cast<double>(sim->domain().sum(static_cast<std::int64_t>(sim->pairs().size()))) / n;
  state.counters["pair_contacts_per_particle"] = static_cast<double>(cs.pair_contacts) / n;
  state.counters["wall_contacts_per_particle"] = static_cast<double>(cs.wall_contacts) / n;
  sim.reset();
}

void Shear(benchmark::State& s) { run(s, true, true); }
void Frictionless(benchmark::State& s) { run(s, false, true); }
void StaticWalls(benchmark::State& s) { run(s, true, false); }

BENCHMARK(Shear)->Arg(1000)->Iterations(2)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(Frictionless)->Arg(1000)->Iterations(2)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(StaticWalls)->Arg(1000)->Iterations(2)->UseManualTime()->Unit(benchmark::kMillisecond);

}  // namespace
