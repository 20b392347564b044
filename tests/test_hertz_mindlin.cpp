// The Hertz-Mindlin law (contact/hertz_mindlin.hpp, SPEC 2b) against closed forms.
//
// Head-on elastic impact (e = 1) of two spheres at relative speed v: peak overlap
// delta_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5) and contact time t_c = 2.9433 delta_max / v
// (2.9433 = 2 int_0^1 dx / sqrt(1 - x^(5/2)); = 2.868 (m*^2 / (R* E*^2 v))^(1/5)). Damped
// impacts: the restitution the beta-from-e dashpot reaches, the same at every impact speed.
// Oblique sphere-wall impacts in the setting of Chung and Ooi (2011), tests 6 and 7 (an alumina
// sphere, E = 380 GPa, nu = 0.23, rho = 4000 kg/m^3, a = 2.5 mm, mu = 0.092, elastic, at a
// constant resultant speed 3.9 m/s and incident angles from the normal): in gross sliding
// (tan(theta) > 3.5 mu (1 + e)) the rigid-body closed forms hold, tangential impulse mu J_n,
// spin omega = (5/2) mu (1 + e) v_n / a, contact-point tangential restitution
// 1 - 3.5 mu (1 + e) v_n / v_t; without slip (mu large) the contact-point tangential velocity
// follows the model's own equations m_t u' = -S_t(delta) xi, m delta'' = -(4/3) E* sqrt(R*)
// delta^1.5 (m_t = 2m/7), integrated here by RK4 with 20,000 steps as the reference.
// The energy balance of a damped frictional two-sphere impact closes.
// Tolerances: 1 % physics against the closed forms (dt t_c/1000-t_c/400, branch lengths
// a - delta/2), stated per test; the restitution's offset from e is a property of the model.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "sbdem/contact/laws.hpp"
#include "sbdem/engine/simulation.hpp"
#include "sbdem/particles/sphere.hpp"
#include "support/energy_books.hpp"

namespace {

using namespace sbdem;

struct Material {
  double E, nu, rho, a, mu;
};
constexpr Material kGlassy{1e7, 0.3, 2000.0, 1.1e-3, 0.0};        // soft, the cell's spheres
constexpr Material kAlumina{380e9, 0.23, 4000.0, 2.5e-3, 0.092};  // Chung and Ooi

ContactParams params(const Material& mat, double e, double mu, double r_eff, double m_eff) {
  MaterialSpec m;
  m.contact_law = ContactLawKind::hertz_mindlin;
  m.youngs_modulus_Pa = mat.E, m.poisson_ratio = mat.nu, m.density_kg_m3 = mat.rho;
  m.restitution = e, m.friction = mu;
  return HertzMindlinLaw::from_material(m, r_eff, m_eff);
}

double peak_overlap(const ContactParams& c, double r_eff, double m_eff, double v) {
  return HertzMindlinLaw::peak_overlap_m(c.hertz.e_star_Pa, r_eff, m_eff, v);
}

struct HeadOn {
  double contact_time_s, max_overlap_m, restitution;
};

// Two spheres approaching along x at relative speed v, dt = (elastic t_c) / fraction. The
// contact's start and end are interpolated linearly between the steps' overlaps.
HeadOn head_on(const Material& mat, double e, double v, double fraction) {
  const double m = sphere_mass(mat.a, mat.rho), r_eff = 0.5 * mat.a, m_eff = 0.5 * m;
  EngineConfig cfg;
  cfg.contact = params(mat, e, 0.0, r_eff, m_eff);
  cfg.dt_s = 2.9433 * peak_overlap(cfg.contact, r_eff, m_eff, v) / v / fraction;
  cfg.skin_m = 0.4 * mat.a;
  cfg.friction = false;
  const double gap = 0.5 * v * cfg.dt_s * 3.3;  // first touch a few steps in
  ParticleStore ps;
  ps.push_back(0, {-mat.a - gap, 0, 0}, {0.5 * v, 0, 0}, {}, mat.a, m, Motion::free);
  ps.push_back(1, {mat.a + gap, 0, 0}, {-0.5 * v, 0, 0}, {}, mat.a, m, Motion::free);
  Simulation sim(MPI_COMM_WORLD, cfg, std::move(ps), {});
  auto overlap = [&] {
    const ParticleStore& p = sim.particles();
    const std::size_t i = p.id[0] == 0 ? 0 : 1;
    return 2.0 * mat.a - (p.position[1 - i].x - p.position[i].x);
  };
  double prev = overlap(), start = -1.0, end = -1.0, peak = 0.0;
  for (int n = 1; n < 10 * static_cast<int>(fraction) && end < 0.0; ++n) {
    sim.step();
    const double now = overlap();
    peak = std::max(peak, now);
    if (prev <= 0.0 && now > 0.0) start = (n - now / (now - prev)) * cfg.dt_s;
    if (prev > 0.0 && now <= 0.0) end = (n - now / (now - prev)) * cfg.dt_s;
    prev = now;
  }
  EXPECT_GT(end, start) << "the contact did not end";
  const ParticleStore& p = sim.particles();
  const double v_after = std::fabs(p.velocity[0].x - p.velocity[1].x);
  return {end - start, peak, v_after / v};
}

TEST(HertzMindlin, ElasticHeadOnContactTimeAndPeakOverlap) {
  for (double v : {0.05, 0.5}) {
    const HeadOn h = head_on(kGlassy, 1.0, v, 1000.0);
    const double m_eff = 0.5 * sphere_mass(kGlassy.a, kGlassy.rho), r_eff = 0.5 * kGlassy.a;
    const ContactParams c = params(kGlassy, 1.0, 0.0, r_eff, m_eff);
    const double d_max = peak_overlap(c, r_eff, m_eff, v), t_c = 2.9433 * d_max / v;
    std::printf(
        "v %.2f m/s: t_c %.6e s (closed form %.6e, %+.2e)  delta_max %.6e m (%.6e, "
        "%+.2e)  e %.6f\n",
        v, h.contact_time_s, t_c, h.contact_time_s / t_c - 1.0, h.max_overlap_m, d_max,
        h.max_overlap_m / d_max - 1.0, h.restitution);
    EXPECT_NEAR(h.contact_time_s / t_c, 1.0, 2e-3);
    EXPECT_NEAR(h.max_overlap_m / d_max, 1.0, 1e-3);
    EXPECT_NEAR(h.restitution, 1.0, 1e-4);  // elastic: no loss
    // The law's own t_c (the time step's) is the same closed form to 3 digits.
    ContactParams at_v = c;
    at_v.hertz.impact_speed_m_s = v;
    EXPECT_NEAR(HertzMindlinLaw::contact_time_s(at_v, r_eff, m_eff) / t_c, 1.0, 2e-3);
  }
}

// The dashpot keeps the restitution the same at every impact speed (its coefficient scales
// with the stiffness), and it reaches the e it is derived from: measured within 2e-5 of e for
// e = 0.3-0.95 (an RK4 integration of the same equation gives e within 2e-7: the offset is
// the time step's), asserted within 1e-3.
TEST(HertzMindlin, DampedRestitutionIndependentOfSpeed) {
  for (double e : {0.3, 0.5, 0.8, 0.95}) {
    const double slow = head_on(kGlassy, e, 0.05, 1000.0).restitution;
    const double fast = head_on(kGlassy, e, 0.5, 1000.0).restitution;
    std::printf("e %.2f: measured %.5f at 0.05 m/s, %.5f at 0.5 m/s\n", e, slow, fast);
    EXPECT_NEAR(slow / fast, 1.0, 1e-3) << "e = " << e;
    EXPECT_NEAR(slow, e, 1e-3) << "e = " << e;
  }
}

struct Oblique {
  double cp_ratio;       // contact-point tangential velocity after / before
  double impulse_ratio;  // -J_t / (mu J_n)
  double spin_ratio;     // omega a / ((5/2) mu (1 + e) v_n)
};

// A sphere hits the plane z = 0 at speed V, angle theta from the normal, no spin.
Oblique oblique(double theta_deg, double mu, double fraction) {
  const Material& mat = kAlumina;
  const double m = sphere_mass(mat.a, mat.rho), V = 3.9, th = theta_deg * M_PI / 180.0;
  const double vn = V * std::cos(th), vt = V * std::sin(th);
  EngineConfig cfg;
  cfg.contact = params(mat, 1.0, mu, mat.a, m);
  cfg.dt_s = 2.9433 * peak_overlap(cfg.contact, mat.a, m, vn) / vn / fraction;
  cfg.skin_m = 0.4 * mat.a;
  cfg.friction = true;
  ParticleStore ps;
  ps.push_back(0, {0, 0, mat.a + 2.5 * vn * cfg.dt_s}, {vt, 0, -vn}, {}, mat.a, m, Motion::free);
  Simulation sim(MPI_COMM_WORLD, cfg, std::move(ps), {PlaneWall{{0, 0, 0}, {0, 0, 1}, {}}});
  bool touched = false, left = false;
  for (int n = 0; n < 10 * static_cast<int>(fraction) && !left; ++n) {
    sim.step();
    const double overlap = mat.a - sim.particles().position[0].z;
    touched |= overlap > 0.0;
    left = touched && overlap <= 0.0;
  }
  EXPECT_TRUE(left) << "the contact did not end";
  const Vec3 v = sim.particles().velocity[0], w = sim.particles().angular_velocity[0];
  const double jn = m * (v.z + vn), jt = m * (v.x - vt);
  return {(v.x - mat.a * w.y) / vt, -jt / (mu * jn), w.y * mat.a / (2.5 * mu * 2.0 * vn)};
}

// The no-slip reference: m_t u' = -S_t xi, xi' = u, m delta'' = -(4/3) E* sqrt(R*) delta^1.5,
// from delta = 0, delta' = v_n, u = 1 (RK4); returns u at the end of the contact.
double no_slip_reference(double vn) {
  const Material& mat = kAlumina;
  const double m = sphere_mass(mat.a, mat.rho), m_t = 2.0 * m / 7.0;
  const ContactParams c = params(mat, 1.0, 0.0, mat.a, m);
  const double e = c.hertz.e_star_Pa, g = c.hertz.g_star_Pa, r = mat.a;
  const double dt = 2.9433 * peak_overlap(c, r, m, vn) / vn / 20000.0;
  auto rate = [&](const double(&s)[4], double(&k)[4]) {  // delta, delta', xi, u
    const double d = std::max(s[0], 0.0), root = std::sqrt(r * d);
    k[0] = s[1], k[1] = -(4.0 / 3.0) * e * root * d / m;
    k[2] = s[3], k[3] = -8.0 * g * root * s[2] / m_t;
  };
  double s[4] = {0.0, vn, 0.0, 1.0};
  while (true) {
    double k1[4], k2[4], k3[4], k4[4], t[4];
    rate(s, k1);
    for (int i = 0; i < 4; ++i) t[i] = s[i] + 0.5 * dt * k1[i];
    rate(t, k2);
    for (int i = 0; i < 4; ++i) t[i] = s[i] + 0.5 * dt * k2[i];
    rate(t, k3);
    for (int i = 0; i < 4; ++i) t[i] = s[i] + dt * k3[i];
    rate(t, k4);
    for (int i = 0; i < 4; ++i) s[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    if (s[0] <= 0.0) return s[3];
  }
}

// Gross sliding (Chung and Ooi's large incident angles): impulse, spin and tangential
// restitution as the rigid-body closed forms, within 1 %.
TEST(HertzMindlin, ObliqueGrossSlidingMatchesClosedForms) {
  const double mu = kAlumina.mu;
  for (double theta : {40.0, 60.0, 80.0}) {  // tan(theta) >= 0.84 > 3.5 mu (1 + e) = 0.644
    const Oblique o = oblique(theta, mu, 400.0);
    const double th = theta * M_PI / 180.0;
    const double et = 1.0 - 3.5 * mu * 2.0 / std::tan(th);
    std::printf("theta %4.1f: J_t/(mu J_n) %.5f  spin/closed %.5f  e_t %.5f (closed %.5f)\n", theta,
                o.impulse_ratio, o.spin_ratio, o.cp_ratio, et);
    EXPECT_NEAR(o.impulse_ratio, 1.0, 0.01) << theta;
    EXPECT_NEAR(o.spin_ratio, 1.0, 0.01) << theta;
    EXPECT_NEAR(o.cp_ratio, et, 0.01) << theta;
  }
}

// No slip (mu = 100, small angles): the contact point's tangential velocity follows the
// model's equations (the Mindlin stiffness 8 G* sqrt(R* delta) against m_t = 2m/7): with
// alumina's nu = 0.23 it swings through about a whole period during the contact and leaves
// at +1.0135 of its incident value (measured 1.0148, within 0.005).
TEST(HertzMindlin, ObliqueNoSlipMatchesTheModelsEquations) {
  for (double theta : {2.0, 10.0}) {
    const Oblique o = oblique(theta, 100.0, 400.0);
    const double ref = no_slip_reference(3.9 * std::cos(theta * M_PI / 180.0));
    std::printf("theta %4.1f, no slip: e_t %.5f (reference %.5f)\n", theta, o.cp_ratio, ref);
    EXPECT_NEAR(o.cp_ratio, ref, 0.005) << theta;
  }
}

// Chung and Ooi's curves over the incident angle (mu = 0.092): normalised incident angle
// Theta = 2 v_t / (mu (1 + e) v_n), normalised rebound angle Psi = 2 v_cp' / (mu (1 + e) v_n),
// spin. In gross sliding (Theta > 7) Psi = Theta - 7 and omega a = 2.5 mu (1 + e) v_n (within
// 2 %); at Theta < 0.6 the contact does not slide and e_t is the no-slip reference's (within
// 0.005); between, it sticks part of the time (printed: the table of the curves).
TEST(HertzMindlin, ObliqueRegimesOverTheIncidentAngle) {
  const double mu = kAlumina.mu;
  std::printf("theta  Theta   Psi      Theta-7  e_t       omega a / (2.5 mu (1+e) v_n)\n");
  for (double theta : {1.0, 3.0, 5.0, 10.0, 15.0, 20.0, 30.0, 45.0, 60.0, 75.0, 85.0}) {
    const Oblique o = oblique(theta, mu, 400.0);
    const double tan_th = std::tan(theta * M_PI / 180.0), big_theta = tan_th / mu;
    const double psi = o.cp_ratio * big_theta;
    std::printf("%5.1f  %6.3f  %7.3f  %7.3f  %+.5f  %.5f\n", theta, big_theta, psi, big_theta - 7.0,
                o.cp_ratio, o.spin_ratio);
    if (big_theta > 8.0) {
      EXPECT_NEAR(psi, big_theta - 7.0, 0.02 * big_theta) << theta;
    }
    if (big_theta < 0.6) {
      const double vn = 3.9 * std::cos(theta * M_PI / 180.0);
      EXPECT_NEAR(o.cp_ratio, no_slip_reference(vn), 0.005) << theta;
    }
  }
}

// Two spheres in a damped oblique impact: the change of kinetic and stored energy against
// the dissipation booked (damping, sliding) at t_c/200, largest |relative error| over the steps.
double two_sphere_balance(double mu, EnergyBalance& b) {
  const Material& mat = kGlassy;
  const double m = sphere_mass(mat.a, mat.rho), v = 0.3;
  EngineConfig cfg;
  cfg.contact = params(mat, 0.7, mu, 0.5 * mat.a, 0.5 * m);
  cfg.dt_s = HertzMindlinLaw::contact_time_s(cfg.contact, 0.5 * mat.a, 0.5 * m) / 200.0;
  cfg.skin_m = 0.4 * mat.a;
  cfg.friction = mu > 0.0;
  ParticleStore ps;
  ps.push_back(0, {-mat.a - 1e-6, 0, 0.4 * mat.a}, {0.5 * v, 0.1 * v, 0}, {0, 0, 30}, mat.a, m,
               Motion::free);
  ps.push_back(1, {mat.a + 1e-6, 0, -0.4 * mat.a}, {-0.5 * v, 0, 0}, {}, mat.a, m, Motion::free);
  Simulation sim(MPI_COMM_WORLD, cfg, std::move(ps), {});
  char label[64];
  std::snprintf(label, sizeof label, "two spheres, mu %.1f", mu);
  return sbdem::testing::worst_balance_error(sim, 2000, label, b);
}

// Frictionless, the books close to the integration error (measured 1.7e-5, asserted 1e-4);
// with friction the incremental Mindlin spring is not conservative (S_t changes with delta at
// a fixed spring, which no term of the ledger books, and a spring leaving contact keeps
// S_t -> 0): measured 7.7e-3 of the energy (asserted 2e-2), the model's, not the books'.
TEST(HertzMindlin, TwoSphereEnergyBalance) {
  EnergyBalance b;
  EXPECT_LT(two_sphere_balance(0.0, b), 1e-4);
  EXPECT_GT(b.dissipated_damping_J, 0.0);
  EXPECT_LT(two_sphere_balance(0.3, b), 2e-2);
  EXPECT_GT(b.dissipated_sliding_J, 0.0);
}

}  // namespace
