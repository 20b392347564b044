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
#include <cstdint>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "sbdem/app/simulation.hpp"
#include "sbdem/contact/contact_params.hpp"

namespace {

using namespace sbdem;

constexpr double kDensity = 2000.0;   // kg/m^3
constexpr double kStiffness = 100.0;  // N/m
constexpr double kBox = 9.0e-3;       // m, cube [0, kBox]^3
constexpr int kParticles = 64;
constexpr double kGravity = 9.81;     // m/s^2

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
    const Vec3 c{a + (kBox - 2 * a) * u01(rng), a + (kBox - 2 * a) * u01(rng), a + (kBox - 2 * a) * u01(rng)};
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
  return {PlaneWall{{0, 0, 0}, {0, 0, 1}, {}},     PlaneWall{{0, 0, kBox}, {0, 0, -1}, {}},
          PlaneWall{{0, 0, 0}, {1, 0, 0}, {}},     PlaneWall{{kBox, 0, 0}, {-1, 0, 0}, {}},
          PlaneWall{{0, 0, 0}, {0, 1, 0}, {}},     PlaneWall{{0, kBox, 0}, {0, -1, 0}, {}}};
}

struct Drift {
  double max_rel_dev;   // max over steps of |E(t) - E(0)| / E(0)
  double final_rel_dev; // (E(end) - E(0)) / E(0)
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
  std::printf("e = 1, %d spheres, box %.1f mm, t_c/50, 1e5 steps (%.3f s simulated):\n"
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
  std::printf("mean over %d clusters of max |E - E0|/E0 over %.3f s simulated:\n", kSeeds, duration);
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
    std::printf("  t_c/%-4g mean %.3e  (range %.3e .. %.3e)  [%.2f s wall]\n", f, mean, lo, hi, seconds);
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
