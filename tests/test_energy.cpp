// Energy conservation of the elastic, frictionless model (e = 1: eta_n = 0, friction off):
// velocity Verlet is symplectic for the conservative Hookean forces, so the total energy
// (translational + rotational kinetic + gravity potential + elastic, Simulation::energies())
// of a bouncing cluster must not drift; its deviation from the initial value is the bounded
// O(dt^2) error of the scheme during the contacts, plus what the force switching on and off
// inside a step adds (the force is continuous at delta = 0, its derivative is not).
//
// Reference energy: the initial total mechanical energy with the gravity potential measured
// from the floor of the box (z = 0 is the floor here, so it is energies().total() at t = 0).
// That is the energy the cluster can exchange between motion, springs and height: within a
// few collision times the particles fall and the potential energy becomes kinetic energy, so
// the initial kinetic energy alone (~3 % of it here) is no measure of what the collisions
// carry; and the absolute total would depend on the arbitrary origin of z.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <vector>

#include "sbdem/contact/contact_params.hpp"
#include "sbdem/engine/simulation.hpp"
#include "sbdem/particles/sphere.hpp"

namespace {

using namespace sbdem;

constexpr double kDensity = 2000.0;   // kg/m^3
constexpr double kStiffness = 100.0;  // N/m
constexpr double kBox = 9.0e-3;       // m, cube [0, kBox]^3
constexpr int kParticles = 64;
constexpr double kGravity = 9.81;  // m/s^2

// Mean-pair contact time (radius 1 mm, m_r = m/2), undamped.
double mean_contact_time() {
  const double m = sphere_mass(1e-3, kDensity);
  return contact_time(kStiffness, 0.0, 0.5 * m);
}

// Random non-overlapping spheres (radii uniform in [0.8, 1.2] mm) in the box, random
// velocities of ~0.05 m/s, random spins.
ParticleStore cluster(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0), u(-1.0, 1.0);
  ParticleStore ps;
  std::vector<Vec3> x;
  std::vector<double> r;
  while (static_cast<int>(x.size()) < kParticles) {
    const double a = 0.8e-3 + 0.4e-3 * u01(rng);
    const Vec3 c{a + (kBox - 2 * a) * u01(rng), a + (kBox - 2 * a) * u01(rng),
                 a + (kBox - 2 * a) * u01(rng)};
    bool free = true;
    for (std::size_t k = 0; k < x.size() && free; ++k) free = norm(c - x[k]) > a + r[k] + 1e-6;
    if (!free) continue;
    x.push_back(c);
    r.push_back(a);
  }
  for (int k = 0; k < kParticles; ++k) {
    const Vec3 v{0.05 * u(rng), 0.05 * u(rng), 0.05 * u(rng)};
    const Vec3 w{20.0 * u(rng), 20.0 * u(rng), 20.0 * u(rng)};
    ps.push_back(k, x[k], v, w, r[k], sphere_mass(r[k], kDensity), Motion::free);
  }
  return ps;
}

std::vector<Wall> box_walls() {
  return {PlaneWall{{0, 0, 0}, {0, 0, 1}, {}}, PlaneWall{{0, 0, kBox}, {0, 0, -1}, {}},
          PlaneWall{{0, 0, 0}, {1, 0, 0}, {}}, PlaneWall{{kBox, 0, 0}, {-1, 0, 0}, {}},
          PlaneWall{{0, 0, 0}, {0, 1, 0}, {}}, PlaneWall{{0, kBox, 0}, {0, -1, 0}, {}}};
}

struct Drift {
  double max_rel_dev;    // max over steps of |E(t) - E(0)| / E(0)
  double final_rel_dev;  // (E(end) - E(0)) / E(0)
  double initial_kinetic_fraction;
  std::int64_t contacts_seen;  // sum over steps of pair + wall contacts
  double max_overlap_rel;      // largest overlap / 1 mm seen at the sampled steps
  double seconds;              // wall-clock time of the run
};

Drift run(double fraction, double duration_s, std::uint64_t seed) {
  EngineConfig cfg;
  cfg.contact = {kStiffness, 0.0, 2.0 / 7.0 * kStiffness, 0.0, 0.0};
  cfg.dt_s = mean_contact_time() / fraction;
  cfg.skin_m = 0.2e-3;
  cfg.gravity_m_s2 = {0, 0, -kGravity};
  cfg.friction = false;
  Simulation sim(MPI_COMM_WORLD, cfg, cluster(seed), box_walls());
  const Energies e0 = sim.energies();
  const double ref = e0.total();
  const auto steps = static_cast<std::int64_t>(std::llround(duration_s / cfg.dt_s));
  Drift d{0.0, 0.0, (e0.kinetic_translational + e0.kinetic_rotational) / ref, 0, 0.0, 0.0};
  const auto t0 = std::chrono::steady_clock::now();
  for (std::int64_t n = 0; n < steps; ++n) {
    sim.step();
    d.max_rel_dev = std::max(d.max_rel_dev, std::fabs(sim.energies().total() - ref) / ref);
    if (n % 100 == 0) {
      const ContactStats cs = sim.contact_stats();
      d.contacts_seen += cs.pair_contacts + cs.wall_contacts;
      d.max_overlap_rel = std::max(d.max_overlap_rel, cs.max_overlap_m / 1e-3);
    }
  }
  d.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  d.final_rel_dev = (sim.energies().total() - ref) / ref;
  return d;
}

// 1e5 steps at t_c/50: the total energy stays within 1e-3 of the reference at every step.
TEST(Energy, ConservedOverHundredThousandSteps) {
  const double fraction = 50.0;
  const double duration = 1e5 * mean_contact_time() / fraction;
  const Drift d = run(fraction, duration, 2024);
  std::printf(
      "e = 1, %d spheres, box %.1f mm, t_c/50, 1e5 steps (%.3f s simulated):\n"
      "  initial kinetic / total = %.3f, contacts per sampled step %.1f, max overlap %.2e a\n"
      "  max |E - E0|/E0 = %.3e, final (E - E0)/E0 = %+.3e  [%.2f s wall]\n",
      kParticles, kBox * 1e3, duration, d.initial_kinetic_fraction,
      static_cast<double>(d.contacts_seen) / 1000.0, d.max_overlap_rel, d.max_rel_dev,
      d.final_rel_dev, d.seconds);
  RecordProperty("max_rel_dev_tc50", std::to_string(d.max_rel_dev));
  RecordProperty("final_rel_dev_tc50", std::to_string(d.final_rel_dev));
  // Contacts must be frequent for the test to mean anything (several per step on average).
  EXPECT_GT(d.contacts_seen, 1000 * 5);
  EXPECT_LT(d.max_rel_dev, 1e-3);
}

// The same simulated time (2e4 steps of t_c/50) at t_c/25, t_c/50, t_c/100: the max deviation
// shrinks at order >= 1.5 (second-order scheme). The runs are chaotic, so one trajectory's max
// deviation is a statistical figure (a random walk of per-contact O(dt^2) errors, scatter of a
// factor ~2 between trajectories); the figure used is the mean over 8 random clusters of the
// max deviation of each (measured order 1.8-2.1 for several sets of 8 seeds).
TEST(Energy, DeviationConvergesWithDt) {
  const double duration = 2e4 * mean_contact_time() / 50.0;
  constexpr int kSeeds = 8;
  std::printf("mean over %d clusters of max |E - E0|/E0 over %.3f s simulated:\n", kSeeds,
              duration);
  std::vector<double> dev;
  const std::vector<double> fractions = {25.0, 50.0, 100.0};
  for (double f : fractions) {
    double mean = 0.0, lo = 1e300, hi = 0.0, seconds = 0.0;
    for (int s = 0; s < kSeeds; ++s) {
      const Drift d = run(f, duration, 7000 + s);
      mean += d.max_rel_dev / kSeeds;
      lo = std::min(lo, d.max_rel_dev);
      hi = std::max(hi, d.max_rel_dev);
      seconds += d.seconds;
    }
    dev.push_back(mean);
    std::printf("  t_c/%-4g mean %.3e  (range %.3e .. %.3e)  [%.2f s wall]\n", f, mean, lo, hi,
                seconds);
  }
  const double order_coarse = std::log(dev[0] / dev[1]) / std::log(2.0);
  const double order_fine = std::log(dev[1] / dev[2]) / std::log(2.0);
  const double order_all = std::log(dev[0] / dev[2]) / std::log(4.0);
  std::printf("  order t_c/25->50 %.3f, t_c/50->100 %.3f, t_c/25->100 %.3f\n", order_coarse,
              order_fine, order_all);
  RecordProperty("energy_order_25_100", std::to_string(order_all));
  RecordProperty("energy_order_50_100", std::to_string(order_fine));
  EXPECT_GE(order_all, 1.5);
  // Each halving separately, with room for the statistical scatter.
  EXPECT_GE(order_coarse, 1.3);
  EXPECT_GE(order_fine, 1.3);
}

}  // namespace

// ---------------------------------------------------------------- energy balance (issue 7)
// With damping, friction and moving boundaries the energy is not conserved but balanced:
// E(t) - E(0) = W_walls - D_damping - D_sliding, the terms tracked by the engine's ledger
// (Simulation::energy_balance()). The residual is the integration error: it must be a small
// fraction of the energy that went through the system, shrink with dt, and the tracked terms
// must be the right size (a missing or doubled term would leave a residual of its size).

namespace balance {

struct Figures {
  double rel_error;  // max over the sampled steps of |relative_error()|
  double damping_J, sliding_J, walls_J, delta_E_J;
};

// The cluster of 64 spheres in the box, with restitution e, friction mu_p, and the floor
// moving sideways at floor_speed (m/s), for duration_s at t_c/fraction.
Figures box_run(double fraction, double e, double mu_p, double floor_speed, double duration_s,
                std::uint64_t seed) {
  const double m_r = 0.5 * sphere_mass(1e-3, kDensity);
  const double eta_n = damping_from_restitution(kStiffness, e, m_r);
  EngineConfig cfg;
  cfg.contact = {kStiffness, eta_n, 2.0 / 7.0 * kStiffness, 2.0 / 7.0 * eta_n, mu_p};
  cfg.dt_s = contact_time(kStiffness, eta_n, m_r) / fraction;
  cfg.skin_m = 0.2e-3;
  cfg.gravity_m_s2 = {0, 0, -kGravity};
  cfg.friction = mu_p > 0.0;
  std::vector<Wall> walls = box_walls();
  std::get<PlaneWall>(walls[0]).velocity_m_s = {floor_speed, 0.0, 0.0};
  Simulation sim(MPI_COMM_WORLD, cfg, cluster(seed), walls);
  sim.reset_energy_ledger();
  const auto steps = static_cast<std::int64_t>(std::llround(duration_s / cfg.dt_s));
  Figures f{0.0, 0.0, 0.0, 0.0, 0.0};
  for (std::int64_t n = 1; n <= steps; ++n) {
    sim.step();
    if (n % 50 == 0 || n == steps)
      f.rel_error = std::max(f.rel_error, std::fabs(sim.energy_balance().relative_error()));
  }
  const EnergyBalance b = sim.energy_balance();
  f.damping_J = b.dissipated_damping_J, f.sliding_J = b.dissipated_sliding_J;
  f.walls_J = b.work_walls_J, f.delta_E_J = b.now.total() - b.start.total();
  return f;
}

void print(const char* what, double fraction, const Figures& f) {
  std::printf(
      "  %-28s t_c/%-4g max |rel. error| %.3e  dE %+.3e J  W %+.3e J  D_damp %.3e J"
      "  D_slide %.3e J\n",
      what, fraction, f.rel_error, f.delta_E_J, f.walls_J, f.damping_J, f.sliding_J);
}

}  // namespace balance

// A damped, frictional cluster falling and colliding in the box (static walls): what is lost
// is dissipated, by the dashpots and by sliding, and the books close to a few 1e-3 at t_c/50
// (measured 1.7e-3; frictionless 1.1e-3, order 2; e = 0.99 with friction 3e-4, order 2.3).
TEST(EnergyBalance, DampedFrictionalClusterInBox) {
  const double duration = 1e4 * mean_contact_time() / 50.0;
  const balance::Figures f = balance::box_run(50.0, 0.5, 0.5, 0.0, duration, 11);
  balance::print("e 0.5, mu 0.5, static box", 50.0, f);
  EXPECT_LT(f.delta_E_J, 0.0);
  EXPECT_GT(f.damping_J, 0.0);
  EXPECT_GT(f.sliding_J, 0.0);
  EXPECT_EQ(f.walls_J, 0.0);  // static walls do no work
  // The books close far below the size of either dissipation term.
  EXPECT_LT(f.rel_error, 3e-3);
}

// The floor moves sideways under frictional spheres: it does work on them (W > 0), which
// friction turns into motion and heat.
TEST(EnergyBalance, MovingFloorDoesWork) {
  const double duration = 1e4 * mean_contact_time() / 50.0;
  const balance::Figures f = balance::box_run(50.0, 0.5, 0.5, 0.05, duration, 12);
  balance::print("e 0.5, mu 0.5, floor 0.05 m/s", 50.0, f);
  EXPECT_GT(f.walls_J, 0.0);
  EXPECT_GT(f.sliding_J, 0.0);
  EXPECT_LT(f.rel_error, 3e-3);  // measured 2.0e-3
}

// The residual is the integration error: it shrinks when dt does (measured order 1.47 for
// e = 0.5 with friction: strongly damped sliding contacts keep a first-order part).
TEST(EnergyBalance, ResidualShrinksWithDt) {
  const double duration = 4e3 * mean_contact_time() / 50.0;
  std::vector<double> err;
  for (double fraction : {25.0, 50.0, 100.0}) {
    double mean = 0.0;
    for (int s = 0; s < 4; ++s) {
      const balance::Figures f = balance::box_run(fraction, 0.5, 0.5, 0.05, duration, 40 + s);
      mean += 0.25 * f.rel_error;
      if (s == 0) balance::print("e 0.5, mu 0.5, floor 0.05 m/s", fraction, f);
    }
    err.push_back(mean);
  }
  const double order = std::log(err[0] / err[2]) / std::log(4.0);
  std::printf("  mean max |rel. error| over 4 clusters: %.3e %.3e %.3e, order %.2f\n", err[0],
              err[1], err[2], order);
  RecordProperty("energy_balance_order", std::to_string(order));
  EXPECT_GE(order, 1.2);
}

// Glued particles rotating about z (as the rotating part of the split-bottom cell) drag the
// free particles lying on them: their work on the free particles enters the balance.
TEST(EnergyBalance, RotatingGluedParticlesDoWork) {
  const double m = sphere_mass(1e-3, kDensity);
  const double eta_n = damping_from_restitution(kStiffness, 0.5, 0.5 * m);
  EngineConfig cfg;
  cfg.contact = {kStiffness, eta_n, 2.0 / 7.0 * kStiffness, 2.0 / 7.0 * eta_n, 0.5};
  cfg.dt_s = contact_time(kStiffness, eta_n, 0.5 * m) / 50.0;
  cfg.skin_m = 0.2e-3;
  cfg.gravity_m_s2 = {0, 0, -kGravity};
  ParticleStore ps;
  std::int64_t id = 0;
  for (int i = -3; i <= 3; ++i)  // a glued floor, 7 x 7 spheres of 1 mm touching
    for (int j = -3; j <= 3; ++j)
      ps.push_back(id++, {2e-3 * i, 2e-3 * j, 1e-3}, {}, {}, 1e-3, m, Motion::rotating);
  for (int i = -2; i <= 2; ++i)  // free spheres in the hollows above it
    for (int j = -2; j <= 2; ++j)
      ps.push_back(id++, {2e-3 * i + 1e-3, 2e-3 * j + 1e-3, 2.45e-3}, {}, {}, 0.9e-3,
                   sphere_mass(0.9e-3, kDensity), Motion::free);
  Simulation sim(MPI_COMM_WORLD, cfg, std::move(ps), {PlaneWall{{0, 0, 0}, {0, 0, 1}, {}}});
  sim.run_steps(2000);  // settle into the hollows
  sim.start_drive(3.0);
  sim.reset_energy_ledger();
  double worst = 0.0;
  for (int n = 1; n <= 20000; ++n) {
    sim.step();
    if (n % 100 == 0) worst = std::max(worst, std::fabs(sim.energy_balance().relative_error()));
  }
  const EnergyBalance b = sim.energy_balance();
  std::printf(
      "  rotating glued floor, 3 rad/s: max |rel. error| %.3e  dE %+.3e J  W %+.3e J  "
      "D_damp %.3e J  D_slide %.3e J\n",
      worst, b.now.total() - b.start.total(), b.work_walls_J, b.dissipated_damping_J,
      b.dissipated_sliding_J);
  EXPECT_GT(b.work_walls_J, 0.0);
  EXPECT_GT(b.now.kinetic_translational, 0.0);
  EXPECT_LT(worst, 1e-3);  // measured 5.8e-4
}
