// Rolling resistance (contact/rolling.hpp, SPEC 2b) against closed forms.
//
// The kernel: a small rolling rotation theta gives the torque -k_r theta, k_r = 2.25 k_n
// mu_r^2 R*^2, equal and opposite on the two particles, and the base law's force and torques
// untouched; a large one is cut at mu_r R* |F_n| with the angle reset to M / k_r; an angle off
// the tangent plane is turned onto it keeping its length; with mu_r = 0 the pass table takes
// the base law.
// A sphere rolling without slip on a plane (gravity g, mu_p large enough) under the constant
// plastic torque M = mu_r a m g: with I = (2/5) m a^2 the equations of motion give the
// deceleration (5/7) mu_r g, so it stops after t = 7 v0 / (5 mu_r g) and s = 7 v0^2 /
// (10 mu_r g). Physics tolerance 1 % (the branch length a - delta/2 and the elastic onset
// of the rolling spring shift both by ~1e-3).
// The energy balance of a frictional two-sphere impact with spin closes with rolling on (the
// rolling dashpot and plastic cut booked as damping and sliding), and the rolling sphere's
// kinetic energy goes into the books.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "sbdem/contact/laws.hpp"
#include "sbdem/engine/simulation.hpp"
#include "sbdem/particles/sphere.hpp"
#include "support/energy_books.hpp"

namespace {

using namespace sbdem;

constexpr double kA = 1e-3, kRho = 2000.0, kG = 9.81;

ContactParams hooke(double mu_p, double mu_r, double zeta) {
  MaterialSpec m;
  m.stiffness_N_m = 100.0, m.restitution = 0.7, m.friction = mu_p, m.density_kg_m3 = kRho;
  ContactParams c = HookeLaw::from_material(m, 0.5 * kA, 0.5 * sphere_mass(kA, kRho));
  c.rolling.mu_r = mu_r, c.rolling.damping_ratio = zeta;
  c.rolling.mass_per_cubic_radius = 4.0 / 3.0 * M_PI * kRho;
  return c;
}

// A pair contact along z of overlap delta, particles at rest but for w_i_half (so the
// rolling angle advances by w dt in one call).
ContactKinematics at_rest(double delta, Vec3 w_half) {
  ContactKinematics k{};
  k.normal = {0, 0, 1};
  k.overlap = delta;
  k.branch_i = k.branch_j = kA - 0.5 * delta;
  k.w_i_half = w_half;
  k.r_eff = 0.5 * kA;
  k.m_eff = 0.5 * sphere_mass(kA, kRho);
  k.rolling_inertia = 0.5 * 1.4 * sphere_mass(kA, kRho) * kA * kA;
  return k;
}

using Rolling = WithRolling<HookeLaw>;

TEST(Rolling, ElasticTorqueIsKrTheta) {
  const ContactParams c = hooke(0.5, 0.2, 0.0);
  const double delta = 1e-5, dt = 1e-5, r_eff = 0.5 * kA;
  const double k_r = 2.25 * c.k_n * (0.2 * r_eff) * (0.2 * r_eff);
  const ContactKinematics k = at_rest(delta, {0, 0.3, 0});
  Vec3 s_base{}, s_roll{}, theta{}, unused{};
  const ContactResult base = HookeLaw::evaluate<true>(c, k, dt, s_base);
  const ContactResult r = Rolling::evaluate<true>(c, k, dt, s_roll, theta);
  (void)unused;
  EXPECT_NEAR(theta.y, 0.3 * dt, 1e-18);
  const Vec3 m = r.torque_i - base.torque_i;  // the rolling torque
  EXPECT_NEAR(m.y / (-k_r * theta.y), 1.0, 1e-12);
  EXPECT_EQ(m.x, 0.0);
  EXPECT_EQ(m.z, 0.0);
  const Vec3 mj = r.torque_j - base.torque_j;
  EXPECT_EQ(mj.y, -m.y) << "equal and opposite";
  EXPECT_TRUE(r.force_i == base.force_i) << "no force from the rolling torque";
  EXPECT_TRUE(s_roll == s_base);
  std::printf("elastic: theta %.3e rad, M %.6e N m, k_r theta %.6e N m\n", theta.y, m.y,
              -k_r * theta.y);
}

TEST(Rolling, PlasticTorqueIsCappedAtMuRRFn) {
  const ContactParams c = hooke(0.5, 0.2, 0.3);
  const double delta = 1e-5, dt = 1e-5, r_eff = 0.5 * kA;
  const double k_r = 2.25 * c.k_n * (0.2 * r_eff) * (0.2 * r_eff);
  const double m_max = 0.2 * r_eff * c.k_n * delta;  // F_n = k_n delta at rest
  Vec3 s_base{}, s_roll{}, theta{0.0, 0.0, 0.0};
  theta = {3.0 * m_max / k_r, 4.0 * m_max / k_r, 0.0};  // 5 times the elastic limit
  const ContactKinematics k = at_rest(delta, {});
  const ContactResult base = HookeLaw::evaluate<true>(c, k, dt, s_base);
  const ContactResult r = Rolling::evaluate<true>(c, k, dt, s_roll, theta);
  const Vec3 m = r.torque_i - base.torque_i;
  EXPECT_NEAR(norm(m) / m_max, 1.0, 1e-12);
  EXPECT_NEAR(m.x / m.y, 0.75, 1e-12) << "the cut keeps the direction";
  EXPECT_NEAR(norm(theta) * k_r / m_max, 1.0, 1e-12) << "the angle reset to the limit";
  EXPECT_NEAR(r.slide_loss - base.slide_loss,
              0.5 * k_r * (5.0 - 1.0) * (5.0 + 1.0) * (m_max / k_r) * (m_max / k_r), 1e-12 * m_max)
      << "the plastic loss: k_r (theta_trial - theta) . (theta_start + theta) / 2";
  std::printf("plastic: |M| %.6e N m, mu_r R* F_n %.6e N m\n", norm(m), m_max);
}

TEST(Rolling, AngleOffThePlaneIsTurnedOntoItKeepingItsLength) {
  const ContactParams c = hooke(0.5, 0.2, 0.0);
  Vec3 s{}, theta{0.0, 3e-4, 4e-4};
  Rolling::evaluate<true>(c, at_rest(1e-5, {}), 1e-5, s, theta);
  EXPECT_EQ(theta.z, 0.0);
  EXPECT_NEAR(theta.y, 5e-4, 1e-18);
}

TEST(Rolling, OffTakesTheBaseLaw) {
  ContactParams c = hooke(0.5, 0.0, 0.3);
  const bool with =
      visit_law(c.law, has_rolling(c), [](auto law) { return decltype(law)::kRolling; });
  EXPECT_FALSE(with);
  c.rolling.mu_r = 0.1;
  EXPECT_TRUE(visit_law(c.law, has_rolling(c), [](auto law) { return decltype(law)::kRolling; }));
}

struct Stop {
  double time_s, distance_m;
};

// A sphere resting on the plane z = 0 (at its equilibrium overlap), rolling along +x at v0
// without slip; the run stops when v_x first turns negative.
Stop roll_to_a_stop(double mu_r, double zeta, double v0, EnergyBalance* balance = nullptr) {
  const double m = sphere_mass(kA, kRho);
  EngineConfig cfg;
  cfg.contact = hooke(0.5, mu_r, zeta);
  cfg.dt_s = contact_time(cfg.contact.k_n, cfg.contact.eta_n, m) / 50.0;
  cfg.skin_m = 0.2 * kA;
  cfg.gravity_m_s2 = {0, 0, -kG};
  const double delta = m * kG / cfg.contact.k_n;
  ParticleStore ps;
  ps.push_back(0, {0, 0, kA - delta}, {v0, 0, 0}, {0, v0 / (kA - 0.5 * delta), 0}, kA, m,
               Motion::free);
  Simulation sim(MPI_COMM_WORLD, cfg, std::move(ps), {PlaneWall{{0, 0, 0}, {0, 0, 1}, {}}});
  sim.reset_energy_ledger();
  double prev_v = v0, prev_x = 0.0;
  for (std::int64_t n = 1; n < 10'000'000; ++n) {
    sim.step();
    const double v = sim.particles().velocity[0].x, x = sim.particles().position[0].x;
    if (v <= 0.0) {  // interpolate the zero crossing
      const double f = prev_v / (prev_v - v);
      if (balance != nullptr) *balance = sim.energy_balance();
      return {(static_cast<double>(n - 1) + f) * cfg.dt_s, prev_x + f * (x - prev_x)};
    }
    prev_v = v, prev_x = x;
  }
  return {-1.0, -1.0};
}

// Undamped (zeta = 0): the closed form to 1 %, the kinetic energy (7/10) m v0^2 booked as the
// plastic cut's loss (sliding) to 1 %. Damped (zeta = 0.3): model C's dashpot acts while the
// rolling spring loads (a few steps at the start, at full rolling speed), which takes a few %
// of the energy as damping: it stops up to 5 % short, the books still close.
TEST(Rolling, SphereOnAPlaneStopsWhereTheRollingFrictionSays) {
  for (const double zeta : {0.0, 0.3}) {
    for (const double mu_r : {0.05, 0.2}) {
      const double v0 = 0.05;
      EnergyBalance b;
      const Stop s = roll_to_a_stop(mu_r, zeta, v0, &b);
      const double t = 7.0 * v0 / (5.0 * mu_r * kG), d = 7.0 * v0 * v0 / (10.0 * mu_r * kG);
      const double ke = 0.7 * sphere_mass(kA, kRho) * v0 * v0;
      std::printf(
          "zeta %.1f mu_r %.2f: stops after %.5f s (closed form %.5f, %+.2e), %.4e m (%.4e, "
          "%+.2e); energy: 0.7 m v0^2 %.4e J, dE %+.4e J, damping %.4e J, sliding %.4e J, rel. "
          "error %.2e\n",
          zeta, mu_r, s.time_s, t, s.time_s / t - 1.0, s.distance_m, d, s.distance_m / d - 1.0, ke,
          b.now.total() - b.start.total(), b.dissipated_damping_J, b.dissipated_sliding_J,
          b.relative_error());
      const double tol = zeta == 0.0 ? 0.01 : 0.05;
      EXPECT_NEAR(s.time_s / t, 1.0, tol) << mu_r << " " << zeta;
      EXPECT_NEAR(s.distance_m / d, 1.0, tol) << mu_r << " " << zeta;
      if (zeta == 0.0) {
        EXPECT_NEAR(b.dissipated_sliding_J / ke, 1.0, 0.01) << mu_r;
      }
      EXPECT_NEAR((b.dissipated_sliding_J + b.dissipated_damping_J) / ke, 1.0, 0.01) << mu_r;
      EXPECT_LT(std::fabs(b.relative_error()), 1e-4) << mu_r;
    }
  }
}

// Two spheres in a damped oblique impact with spin; the books with rolling on, at t_c/200.
double two_sphere_balance(double mu_r, EnergyBalance& b) {
  const double m = sphere_mass(kA, kRho), v = 0.3;
  EngineConfig cfg;
  cfg.contact = hooke(0.3, mu_r, 0.3);
  cfg.dt_s = contact_time(cfg.contact.k_n, cfg.contact.eta_n, 0.5 * m) / 200.0;
  cfg.skin_m = 0.4 * kA;
  ParticleStore ps;
  ps.push_back(0, {-kA - 1e-6, 0, 0.4 * kA}, {0.5 * v, 0.1 * v, 0}, {0, 40, 30}, kA, m,
               Motion::free);
  ps.push_back(1, {kA + 1e-6, 0, -0.4 * kA}, {-0.5 * v, 0, 0}, {20, 0, 0}, kA, m, Motion::free);
  Simulation sim(MPI_COMM_WORLD, cfg, std::move(ps), {});
  char label[64];
  std::snprintf(label, sizeof label, "two spheres, mu_r %.2f", mu_r);
  return sbdem::testing::worst_balance_error(sim, 2000, label, b);
}

TEST(Rolling, TwoSphereEnergyBalance) {
  EnergyBalance off, on;
  const double err_off = two_sphere_balance(0.0, off);
  const double err_on = two_sphere_balance(0.3, on);
  EXPECT_LT(err_off, 1e-3);
  EXPECT_LT(err_on, 1e-3);
  EXPECT_GT(on.dissipated_damping_J + on.dissipated_sliding_J,
            off.dissipated_damping_J + off.dissipated_sliding_J)
      << "the rolling torque dissipates";
}

}  // namespace
