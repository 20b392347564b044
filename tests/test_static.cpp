// Exact or near-exact solutions of the integrator and the prescribed motions:
//   free fall: velocity Verlet is exact for a constant acceleration (x_{n+1} = x_n + dt v_n +
//     dt^2/2 g with v_n = v_0 + n dt g), so only round-off separates it from
//     x0 + v0 t - g t^2/2 (tolerance 1e-12 relative);
//   a sphere resting on a plane under gravity (damped, e = 0.5) settles to the overlap
//     m g / k_n (the dashpot carries nothing at rest), within 1e-6 relative;
//   a fixed particle never moves, whatever hits it; a rotating one follows
//     x = Rz(Omega (t - t_start)) x0 exactly (same arithmetic, tolerance 1e-15 relative), with
//     velocity Omega z x x and spin Omega z, unaffected by contacts and gravity.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "sbdem/contact/contact_params.hpp"
#include "sbdem/engine/simulation.hpp"
#include "sbdem/particles/sphere.hpp"

namespace {

using namespace sbdem;

constexpr double kRadius = 1.1e-3;    // m
constexpr double kDensity = 2000.0;   // kg/m^3
constexpr double kStiffness = 100.0;  // N/m
constexpr double kG = 9.81;           // m/s^2
// (The engine expects the global ids of a run to be 0..N-1: it checks the particle count by
// the sums of the ids.)

EngineConfig base_config(double e, double reduced_mass_kg) {
  const double eta = damping_from_restitution(kStiffness, e, reduced_mass_kg);
  EngineConfig cfg;
  cfg.contact = {kStiffness, eta, 2.0 / 7.0 * kStiffness, 0.25 * eta, 0.3};
  cfg.dt_s = contact_time(kStiffness, eta, reduced_mass_kg) / 50.0;
  cfg.skin_m = 0.4 * kRadius;
  cfg.gravity_m_s2 = {0, 0, -kG};
  cfg.friction = true;
  return cfg;
}

std::size_t index_of(const ParticleStore& p, std::int64_t id) {
  for (std::size_t k = 0; k < p.size(); ++k)
    if (p.id[k] == id) return k;
  ADD_FAILURE() << "particle " << id << " lost";
  return 0;
}

TEST(Static, FreeFallIsExact) {
  const double m = sphere_mass(kRadius, kDensity);
  EngineConfig cfg = base_config(0.875, 0.5 * m);
  cfg.dt_s = 1e-4;
  const Vec3 x0{1e-3, 2e-3, 0.5}, v0{0.1, -0.05, 0.2};
  const Vec3 w0{3.0, -2.0, 1.0};
  ParticleStore ps;
  ps.push_back(0, x0, v0, w0, kRadius, m, Motion::free);
  Simulation sim(MPI_COMM_WORLD, cfg, std::move(ps), {});
  double worst_x = 0.0, worst_v = 0.0;
  for (int n = 1; n <= 2000; ++n) {
    sim.step();
    const double t = n * cfg.dt_s;
    const Vec3 x_exact{x0.x + v0.x * t, x0.y + v0.y * t, x0.z + v0.z * t - 0.5 * kG * t * t};
    const Vec3 v_exact{v0.x, v0.y, v0.z - kG * t};
    const auto& p = sim.particles();
    const double ex = norm(p.position[0] - x_exact) / norm(x_exact);
    const double ev = norm(p.velocity[0] - v_exact) / norm(v_exact);
    worst_x = std::max(worst_x, ex);
    worst_v = std::max(worst_v, ev);
    ASSERT_LT(ex, 1e-12) << "step " << n;
    ASSERT_LT(ev, 1e-12) << "step " << n;
    ASSERT_TRUE(p.angular_velocity[0] == w0) << "free spin changed at step " << n;
  }
  std::printf("free fall, 2000 steps: max relative error position %.2e, velocity %.2e\n", worst_x,
              worst_v);
}

TEST(Static, SphereRestingOnPlaneSettlesToWeightOverStiffness) {
  const double m = sphere_mass(kRadius, kDensity);
  const EngineConfig cfg = base_config(0.5, m);  // sphere-wall: reduced mass m
  const double delta_eq = m * kG / kStiffness;
  ParticleStore ps;
  ps.push_back(0, {0, 0, kRadius}, {}, {}, kRadius, m, Motion::free);  // just touching, at rest
  Simulation sim(MPI_COMM_WORLD, cfg, std::move(ps), {PlaneWall{{0, 0, 0}, {0, 0, 1}, {}}});
  double max_overlap = 0.0;
  for (int n = 0; n < 5000; ++n) {
    sim.step();
    max_overlap = std::max(max_overlap, kRadius - sim.particles().position[0].z);
    ASSERT_GT(kRadius - sim.particles().position[0].z, 0.0) << "lost contact at step " << n;
  }
  const double delta = kRadius - sim.particles().position[0].z;
  const double rel = (delta - delta_eq) / delta_eq;
  std::printf(
      "resting sphere: overlap %.9e m, m g / k_n %.9e m, relative error %.2e (peak %.3f x)\n",
      delta, delta_eq, rel, max_overlap / delta_eq);
  EXPECT_LT(std::fabs(rel), 1e-6);
  EXPECT_LT(norm(sim.particles().velocity[0]), 1e-9);
  EXPECT_NEAR(sim.particles().position[0].x, 0.0, 1e-15);
  EXPECT_NEAR(sim.particles().position[0].y, 0.0, 1e-15);
}

// A fixed particle hit by a falling one, and a rotating particle with a free one resting against
// it, under gravity; the drive starts after some steps.
TEST(Static, FixedStaysAndRotatingFollowsTheDrive) {
  const double m = sphere_mass(kRadius, kDensity);
  const EngineConfig cfg = base_config(0.5, 0.5 * m);
  const Vec3 x_fixed{0, 0, 0};
  const Vec3 x_rot{5e-3, 1e-3, 0.5e-3};
  ParticleStore ps;
  ps.push_back(0, x_fixed, {}, {}, kRadius, m, Motion::fixed);
  ps.push_back(1, {0, 0.2e-3, 2 * kRadius + 1e-5}, {0.01, 0, -0.05}, {}, kRadius, m, Motion::free);
  ps.push_back(2, x_rot, {}, {}, kRadius, m, Motion::rotating);
  ps.push_back(3, {x_rot.x + 2 * kRadius - 1e-5, x_rot.y, x_rot.z}, {}, {}, kRadius, m,
               Motion::free);
  Simulation sim(MPI_COMM_WORLD, cfg, std::move(ps), {});
  const double omega = 2.0;  // rad/s
  auto check_fixed = [&](int n) {
    const auto& p = sim.particles();
    const std::size_t k = index_of(p, 0);
    ASSERT_EQ(std::bit_cast<std::uint64_t>(p.position[k].x),
              std::bit_cast<std::uint64_t>(x_fixed.x))
        << n;
    ASSERT_TRUE(p.position[k] == x_fixed) << "fixed particle moved at step " << n;
    ASSERT_TRUE(p.velocity[k] == Vec3{}) << n;
    ASSERT_TRUE(p.angular_velocity[k] == Vec3{}) << n;
  };
  bool fixed_was_hit = false;
  for (int n = 0; n < 200; ++n) {  // before the drive: the rotating particle does not move either
    sim.step();
    check_fixed(n);
    const auto& p = sim.particles();
    const std::size_t r = index_of(p, 2);
    ASSERT_TRUE(p.position[r] == x_rot) << "rotating particle moved before the drive, step " << n;
    fixed_was_hit = fixed_was_hit || !(p.force[index_of(p, 0)] == Vec3{});
  }
  const double t_start = sim.time();
  sim.start_drive(omega);
  double worst = 0.0;
  for (int n = 0; n < 3000; ++n) {
    sim.step();
    check_fixed(n);
    const auto& p = sim.particles();
    const std::size_t r = index_of(p, 2);
    const double phi = omega * (sim.time() - t_start);
    const double c = std::cos(phi), s = std::sin(phi);
    const Vec3 x_exact{c * x_rot.x - s * x_rot.y, s * x_rot.x + c * x_rot.y, x_rot.z};
    const Vec3 v_exact{-omega * x_exact.y, omega * x_exact.x, 0.0};
    const double err = norm(p.position[r] - x_exact) / norm(x_rot);
    worst = std::max(worst, err);
    ASSERT_LE(err, 1e-15) << "step " << n;
    ASSERT_LE(norm(p.velocity[r] - v_exact), 1e-15 * norm(v_exact)) << "step " << n;
    ASSERT_TRUE(p.angular_velocity[r] == (Vec3{0, 0, omega})) << "step " << n;
  }
  // The time is a sum of steps; it agrees with n dt to round-off.
  EXPECT_NEAR(sim.time(), 3200 * cfg.dt_s, 1e-12 * sim.time());
  const double turned = omega * (sim.time() - t_start);
  std::printf("rotating particle: turned %.4f rad, max relative deviation from Rz x0 %.2e\n",
              turned, worst);
  EXPECT_TRUE(fixed_was_hit) << "the falling particle never touched the fixed one";
}

// A spin-up: the rate rises linearly from 0 to omega over T, the angle as omega tau^2 / (2 T)
// and then omega (tau - T/2) (continuous in angle and rate); the moving walls follow the rate;
// without a spin-up the angle is omega tau to the bit.
TEST(Static, SpinUpRampsRateAngleAndWalls) {
  const Drive sudden{2.0, 1.0, 0.0};
  EXPECT_EQ(sudden.angle_rad(1.75), 2.0 * 0.75);
  EXPECT_EQ(sudden.rate_rad_s(1.0), 2.0);
  const Drive d{2.0, 1.0, 0.5};
  EXPECT_EQ(d.rate_rad_s(1.0), 0.0);
  EXPECT_DOUBLE_EQ(d.rate_rad_s(1.25), 1.0);
  EXPECT_DOUBLE_EQ(d.angle_rad(1.25), 0.5 * 2.0 * 0.25 * 0.25 / 0.5);
  EXPECT_DOUBLE_EQ(d.angle_rad(1.5), 0.5 * 2.0 * 0.5);  // omega T / 2 at the end of the spin-up
  EXPECT_DOUBLE_EQ(d.angle_rad(1.5 + 1e-9), 0.5 + 2.0 * 1e-9);
  EXPECT_EQ(d.rate_rad_s(1.6), 2.0);

  const double m = sphere_mass(kRadius, kDensity);
  EngineConfig cfg = base_config(0.5, 0.5 * m);
  cfg.gravity_m_s2 = {};
  const Vec3 x_rot{5e-3, 1e-3, 0.5e-3};
  ParticleStore ps;
  ps.push_back(0, x_rot, {}, {}, kRadius, m, Motion::rotating);
  const double omega = 3.0;
  Simulation sim(MPI_COMM_WORLD, cfg, std::move(ps), {CylinderWall{0.02, true, omega}});
  const double t0 = sim.time(), spinup = 400 * cfg.dt_s;
  sim.start_drive(omega, spinup);
  for (int n = 1; n <= 800; ++n) {
    sim.step();
    const double tau = sim.time() - t0;
    const double rate = tau < spinup ? omega * tau / spinup : omega;
    const double phi = sim.drive().angle_rad(sim.time());
    const Vec3 x = sim.particles().position[0];
    ASSERT_NEAR(x.x, std::cos(phi) * x_rot.x - std::sin(phi) * x_rot.y, 1e-15) << n;
    ASSERT_NEAR(sim.particles().angular_velocity[0].z, rate, 1e-12 * omega) << n;
    ASSERT_NEAR(std::get<CylinderWall>(sim.walls()[0]).omega_rad_s, rate, 1e-12 * omega) << n;
  }
  EXPECT_EQ(std::get<CylinderWall>(sim.walls()[0]).omega_rad_s, omega);  // full rate, exactly
}

}  // namespace
