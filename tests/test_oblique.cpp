// Oblique sphere-plane impacts with the tangential spring and Coulomb friction (SPEC section 2).
//
// With k_t/k_n = eta_t/eta_n = 2/7 the tangential oscillator of the contact point is the
// normal one: the effective tangential mass of a solid sphere is m/(1 + m a^2/I) = 2m/7, so
// sqrt(k_t/m_t) = sqrt(k_n/m) and eta_t/m_t = eta_n/m. A contact that sticks throughout
// therefore reverses the contact-point tangential velocity with the normal restitution,
// v_t' = -e v_t (Walton's beta = e). It sticks throughout while |F_t| <= mu_p |F_n|, i.e. for
// v_t/v_n < (7/2) mu_p (both forces have the same time profile, ratio (2/7) v_t/v_n).
// A gross-sliding impact (v_t/v_n >> 3.5 mu_p) slides during the whole contact: tangential
// impulse = mu_p * normal impulse, and the spin gained is omega = a J_t / I =
// (5/2) mu_p (1 + e) v_n / a.
//
// The normal approach speed is small (0.01 m/s, peak overlap ~3e-3 a) so that the branch length
// a - delta/2 used by the model is a to 0.15 %; at 0.05 m/s it shifts the sticking ratio by
// ~1 % (measured -0.8833 instead of -0.875).
#include <gtest/gtest.h>

#include <cmath>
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
constexpr double kRestitution = 0.875;
constexpr double kMu = 0.3;
constexpr double kNormalSpeed = 0.01;  // m/s

struct Outcome {
  double contact_point_ratio;  // (v_x - a w_y)' / v_t : -e when sticking
  double impulse_ratio;        // -J_t / (mu_p J_n)     : 1 when sliding
  double spin_ratio;           // w_y' a / ((5/2) mu_p (1 + e) v_n) : 1 when sliding
};

// Sphere approaching the plane z = 0 (normal +z) with normal speed v_n and tangential speed
// v_t = ratio * mu_p * v_n along +x, no initial spin, no gravity.
Outcome impact(double ratio, double fraction) {
  const double m = sphere_mass(kRadius, kDensity);
  const double eta = damping_from_restitution(kStiffness, kRestitution, m);  // wall: m_r = m
  const double tc = contact_time(kStiffness, eta, m);
  EngineConfig cfg;
  cfg.contact = {kStiffness, eta, 2.0 / 7.0 * kStiffness, 2.0 / 7.0 * eta, kMu};
  cfg.dt_s = tc / fraction;
  cfg.skin_m = 0.4 * kRadius;
  cfg.friction = true;
  const double vn = kNormalSpeed, vt = ratio * kMu * vn;
  ParticleStore ps;
  ps.push_back(0, {0, 0, kRadius + 2e-7}, {vt, 0, -vn}, {}, kRadius, m, Motion::free);
  Simulation sim(MPI_COMM_WORLD, cfg, std::move(ps), {PlaneWall{{0, 0, 0}, {0, 0, 1}, {}}});
  bool touched = false, left = false;
  const int max_steps = static_cast<int>(10 * fraction) + 1000;
  for (int n = 0; n < max_steps && !left; ++n) {
    sim.step();
    const double overlap = kRadius - sim.particles().position[0].z;
    if (overlap > 0.0) touched = true;
    if (touched && overlap <= 0.0) left = true;  // no force after this step: final state
  }
  EXPECT_TRUE(left) << "the contact did not end";
  const Vec3 v = sim.particles().velocity[0], w = sim.particles().angular_velocity[0];
  const double vcp = v.x - kRadius * w.y;  // contact-point velocity v - a w x n, along x
  const double jn = m * (v.z + vn), jt = m * (v.x - vt);
  return {vcp / vt, -jt / (kMu * jn), w.y * kRadius / (2.5 * kMu * (1.0 + kRestitution) * vn)};
}

// Sticking impacts, v_t/v_n = {0.1, 0.5, 1} mu_p (all below 3.5 mu_p): v_t' = -e v_t within 1 %
// (the residual is the branch length a - delta/2 and the O(dt^2) scheme error).
TEST(Oblique, StickingReversesWithRestitution) {
  std::printf("sticking: ratio  dt        vcp'/vcp   (-e = %.4f)  rel. error\n", -kRestitution);
  for (double ratio : {0.1, 0.5, 1.0}) {
    for (double fraction : {50.0, 200.0}) {
      const Outcome o = impact(ratio, fraction);
      const double err = (o.contact_point_ratio + kRestitution) / kRestitution;
      std::printf("          %.1f   t_c/%-4g %.6f                %+.3e\n", ratio, fraction,
                  o.contact_point_ratio, err);
      EXPECT_NEAR(o.contact_point_ratio, -kRestitution, 0.01 * kRestitution)
          << "v_t/v_n = " << ratio << " mu_p, dt = t_c/" << fraction;
    }
  }
}

// Gross sliding, v_t/v_n = {5, 10} mu_p: tangential impulse = mu_p normal impulse within 1 %
// (slightly above 1 because the Coulomb limit uses |F_n| and the damped normal force turns
// attractive at the very end), and spin (5/2) mu_p (1 + e) v_n / a within 1 % (branch length).
TEST(Oblique, GrossSlidingCoulombImpulseAndSpin) {
  std::printf("sliding:  ratio  dt        J_t/(mu J_n)  spin/(5/2 mu (1+e) v_n / a)\n");
  for (double ratio : {5.0, 10.0}) {
    for (double fraction : {50.0, 200.0}) {
      const Outcome o = impact(ratio, fraction);
      std::printf("          %4.1f  t_c/%-4g %.6f      %.6f\n", ratio, fraction, o.impulse_ratio,
                  o.spin_ratio);
      EXPECT_NEAR(o.impulse_ratio, 1.0, 0.01)
          << "v_t/v_n = " << ratio << " mu_p, dt = t_c/" << fraction;
      EXPECT_NEAR(o.spin_ratio, 1.0, 0.01)
          << "v_t/v_n = " << ratio << " mu_p, dt = t_c/" << fraction;
    }
  }
}

}  // namespace
