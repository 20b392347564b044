// Normal collisions against the closed forms of the damped linear oscillator (SPEC section 2):
// restitution and contact duration of a head-on collision of two equal spheres (reduced
// mass m/2) and of a sphere against a plane wall (reduced mass m, the wall has infinite
// mass), for e in {0.5, 0.875, 1} and dt = t_c / {10, 20, 50, 100, 200}, with the contact
// starting at 16 different phases inside a time step. Also: pair forces are exactly equal and
// opposite (bitwise), so the sum of all contact forces vanishes to round-off.
//
// Measured quantities, per (e, dt) over the 16 phases:
//   restitution   e' = separation normal speed / approach normal speed, read after the contact
//                 has ended (first step with overlap <= 0: no force acts any more);
//   duration      t_out - t_in, each zero crossing of the overlap interpolated linearly
//                 between the two steps that straddle it.
// Errors are relative: (e' - e)/e and (t' - t_c)/t_c.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "sbdem/contact/contact_params.hpp"
#include "sbdem/engine/simulation.hpp"
#include "sbdem/particles/sphere.hpp"

namespace {

using namespace sbdem;

constexpr double kRadius = 1.1e-3;    // m
constexpr double kDensity = 2000.0;   // kg/m^3
constexpr double kStiffness = 100.0;  // N/m
constexpr double kSpeed = 0.05;       // m/s, approach speed of each sphere (wall: of the sphere)
constexpr int kPhases = 16;           // contact start phases inside one time step
const std::vector<double> kFractions = {10.0, 20.0, 50.0, 100.0, 200.0};  // dt = t_c / fraction

enum class Geometry { pair, wall };

struct Impact {
  double restitution;  // measured e'
  double duration_s;   // measured contact time
};

struct Setup {
  double mass_kg, reduced_mass_kg, eta_n, t_c;
};

Setup setup_for(Geometry g, double e) {
  Setup s;
  s.mass_kg = sphere_mass(kRadius, kDensity);
  s.reduced_mass_kg = g == Geometry::pair ? 0.5 * s.mass_kg : s.mass_kg;
  s.eta_n = damping_from_restitution(kStiffness, e, s.reduced_mass_kg);
  s.t_c = contact_time(kStiffness, s.eta_n, s.reduced_mass_kg);
  return s;
}

// One frictionless normal impact; the initial gap is shifted by phase/kPhases of the
// distance closed in one step, so the contact starts at that phase inside a step.
Impact impact(Geometry g, double e, double fraction, int phase) {
  const Setup s = setup_for(g, e);
  const double dt = s.t_c / fraction;
  EngineConfig cfg;
  cfg.contact = {kStiffness, s.eta_n, 2.0 / 7.0 * kStiffness, 0.25 * s.eta_n, 0.0};
  cfg.dt_s = dt;
  cfg.skin_m = 0.4 * kRadius;
  cfg.friction = false;
  const double closing = g == Geometry::pair ? 2.0 * kSpeed : kSpeed;  // m/s
  const double gap0 = 1e-5 + closing * dt * phase / kPhases;           // m
  ParticleStore ps;
  std::vector<Wall> walls;
  if (g == Geometry::pair) {
    ps.push_back(0, {-kRadius - 0.5 * gap0, 0, 0}, {kSpeed, 0, 0}, {}, kRadius, s.mass_kg,
                 Motion::free);
    ps.push_back(1, {kRadius + 0.5 * gap0, 0, 0}, {-kSpeed, 0, 0}, {}, kRadius, s.mass_kg,
                 Motion::free);
  } else {
    ps.push_back(0, {0, 0, kRadius + gap0}, {0, 0, -kSpeed}, {}, kRadius, s.mass_kg, Motion::free);
    walls.push_back(PlaneWall{{0, 0, 0}, {0, 0, 1}, {}});
  }
  Simulation sim(MPI_COMM_WORLD, cfg, std::move(ps), std::move(walls));
  // Particles are re-sorted at rebuilds: always look them up by id.
  auto index_of = [&](std::int64_t id) {
    const auto& p = sim.particles();
    for (std::size_t k = 0; k < p.size(); ++k)
      if (p.id[k] == id) return k;
    ADD_FAILURE() << "particle " << id << " lost";
    return std::size_t{0};
  };
  auto overlap = [&]() {
    const auto& p = sim.particles();
    if (g == Geometry::wall) return kRadius - p.position[0].z;
    return 2.0 * kRadius - (p.position[index_of(1)].x - p.position[index_of(0)].x);
  };
  double prev = overlap(), t_prev = 0.0, t_in = -1.0, t_out = -1.0;
  const int max_steps =
      static_cast<int>(gap0 / closing / dt) + static_cast<int>(4 * fraction) + 100;
  for (int n = 0; n < max_steps && t_out < 0.0; ++n) {
    sim.step();
    const double o = overlap(), t = sim.time();
    if (prev <= 0.0 && o > 0.0) t_in = t_prev + (t - t_prev) * (-prev) / (o - prev);
    if (prev > 0.0 && o <= 0.0 && t_in >= 0.0) t_out = t_prev + (t - t_prev) * prev / (prev - o);
    prev = o;
    t_prev = t;
  }
  EXPECT_GE(t_in, 0.0) << "no contact";
  EXPECT_GE(t_out, 0.0) << "contact did not end";
  const auto& p = sim.particles();
  const double v_sep =
      g == Geometry::pair ? p.velocity[index_of(1)].x - p.velocity[index_of(0)].x : p.velocity[0].z;
  return {v_sep / closing, t_out - t_in};
}

struct Sweep {
  double max_abs_e = 0.0;   // max over phases of |e' - e| / e
  double mean_e = 0.0;      // mean over phases of (e' - e) / e
  double max_abs_tc = 0.0;  // max over phases of |t' - t_c| / t_c
  double mean_tc = 0.0;     // mean over phases of (t' - t_c) / t_c
};

Sweep sweep(Geometry g, double e, double fraction) {
  const Setup s = setup_for(g, e);
  Sweep w;
  for (int phase = 0; phase < kPhases; ++phase) {
    const Impact r = impact(g, e, fraction, phase);
    const double de = (r.restitution - e) / e, dtc = (r.duration_s - s.t_c) / s.t_c;
    w.max_abs_e = std::max(w.max_abs_e, std::fabs(de));
    w.mean_e += de / kPhases;
    w.max_abs_tc = std::max(w.max_abs_tc, std::fabs(dtc));
    w.mean_tc += dtc / kPhases;
  }
  return w;
}

double order(double err_coarse, double err_fine, double refinement) {
  return std::log(std::fabs(err_coarse) / std::fabs(err_fine)) / std::log(refinement);
}

// The full dt sweep for one geometry and e, printed as a table; returns the sweeps by fraction.
std::vector<Sweep> run_and_print(Geometry g, double e) {
  const Setup s = setup_for(g, e);
  std::printf("%s, e = %.3f, t_c = %.6e s, eta_n = %.6e kg/s, %d phases\n",
              g == Geometry::pair ? "sphere-sphere" : "sphere-plane", e, s.t_c, s.eta_n, kPhases);
  std::printf("  dt        max|de|/e   mean de/e   max|dtc|/tc mean dtc/tc\n");
  std::vector<Sweep> out;
  for (double f : kFractions) {
    out.push_back(sweep(g, e, f));
    const Sweep& w = out.back();
    std::printf("  t_c/%-5g %10.3e  %10.3e  %10.3e  %10.3e\n", f, w.max_abs_e, w.mean_e,
                w.max_abs_tc, w.mean_tc);
  }
  return out;
}

const Sweep& at(const std::vector<Sweep>& s, double fraction) {
  return s[std::find(kFractions.begin(), kFractions.end(), fraction) - kFractions.begin()];
}

// Assertions shared by the pair and the wall.
void check(Geometry g, double e, double tol_max_e, double tol_mean_e, bool check_order_e) {
  const std::vector<Sweep> s = run_and_print(g, e);
  const Sweep& s50 = at(s, 50.0);
  const Sweep& s200 = at(s, 200.0);
  const double order_e = order(s50.mean_e, s200.mean_e, 4.0);
  const double order_tc = order(s50.max_abs_tc, s200.max_abs_tc, 4.0);
  std::printf("  order t_c/50 -> t_c/200: mean restitution error %.3f, contact-time error %.3f\n",
              order_e, order_tc);
  const std::string tag = std::string(g == Geometry::pair ? "pair" : "wall") + "_e" +
                          std::to_string(static_cast<int>(std::lround(e * 1000)));
  ::testing::Test::RecordProperty(tag + "_max_de_tc50", std::to_string(s50.max_abs_e));
  ::testing::Test::RecordProperty(tag + "_mean_de_tc50", std::to_string(s50.mean_e));
  ::testing::Test::RecordProperty(tag + "_max_dtc_tc50", std::to_string(s50.max_abs_tc));
  ::testing::Test::RecordProperty(tag + "_order_e", std::to_string(order_e));
  ::testing::Test::RecordProperty(tag + "_order_tc", std::to_string(order_tc));

  // At t_c/50 (the default step) every phase gives e within tol_max_e, the phase average
  // within tol_mean_e.
  EXPECT_LT(s50.max_abs_e, tol_max_e) << "e = " << e;
  EXPECT_LT(std::fabs(s50.mean_e), tol_mean_e) << "e = " << e;
  // Contact duration within 0.1 % at t_c/50 for every phase (linear interpolation of the
  // zero crossings plus the scheme's phase error, both O(dt^2)).
  EXPECT_LT(s50.max_abs_tc, 1e-3) << "e = " << e;
  // The scheme is second order: both errors shrink like dt^2 (measured ~2; >= 1.8 asked).
  // For e = 1 the phase mean of the restitution error is already tiny (< 1e-6: no dashpot,
  // symplectic scheme) and its order erratic, so that order is not checked.
  if (check_order_e) {
    EXPECT_GE(order_e, 1.8) << "e = " << e;
  }
  EXPECT_GE(order_tc, 1.8) << "e = " << e;
  // Coarse steps stay sane (no blow-up) even at t_c/10: a few percent at most.
  EXPECT_LT(at(s, 10.0).max_abs_e, 0.1) << "e = " << e;
}

// Physics tolerances (SPEC section 2, the damped oscillator in closed form):
//   e = 0.875, 1.0: every phase within 0.5 %, phase mean within 0.05 % at t_c/50. A single
//     phase carries an O(dt) error from where the jumps of the dashpot force at the start and
//     end of the contact fall inside a step; it averages out over the phases (see
//     SingleImpactErrorAtFractionalStepsPerContact below).
//   e = 0.5: every phase within 0.5 %, the mean within 0.2 %: the velocity predictor of the
//     dashpot (v_pred = v + dt/2 a(t), accurate to O(dt^2)) leaves a second-order bias that
//     grows with the damping (about -1.6e-3 at t_c/50 for e = 0.5, -3e-4 for e = 0.875); it
//     is the known price of the explicit predictor, and it converges at order 2.
TEST(Collision, PairRestitutionE0875) {
  check(Geometry::pair, 0.875, 5e-3, 5e-4, true);
}
TEST(Collision, PairRestitutionE0500) {
  check(Geometry::pair, 0.5, 5e-3, 2e-3, true);
}
TEST(Collision, PairRestitutionE1000) {
  check(Geometry::pair, 1.0, 5e-3, 5e-4, false);
}
TEST(Collision, WallRestitutionE0875) {
  check(Geometry::wall, 0.875, 5e-3, 5e-4, true);
}
TEST(Collision, WallRestitutionE1000) {
  check(Geometry::wall, 1.0, 5e-3, 5e-4, false);
}
// The sphere-plane e = 0.5 case has the same predictor bias as the pair (same oscillator).
TEST(Collision, WallRestitutionE0500) {
  check(Geometry::wall, 0.5, 5e-3, 2e-3, true);
}

// A whole number of steps per contact (t_c/50 exactly) is a lucky case for a single impact:
// the dashpot force jumps at both ends of the contact (+eta_n |v_in| when the spheres touch,
// -eta_n v_out when they part), and a sampled jump contributes an impulse that depends on
// where the jump falls inside a step: an O(dt) error, 2 (eta_n/2 m_r) dt ~ -2 ln(e)/fraction of
// e at most. When t_c/dt is a whole number the start and end jumps fall at the same phase and
// nearly cancel (only a narrow window of phases, as wide as the contact-time error, keeps
// it: 2 phases of 256 reach 5e-3 at e = 0.875, t_c/50); for other ratios they do not, and a single
// impact is off by up to ~1.5 % at t_c/50.5 for e = 0.5. The phase average is unaffected
// and stays second order. This pins down the measured size: per-phase error first order,
// below 0.5 % (e = 0.875, 1) and 2 % (e = 0.5) at t_c/50.5; mean within the same tolerances as
// at t_c/50.
TEST(Collision, SingleImpactErrorAtFractionalStepsPerContact) {
  std::printf("sphere-sphere, t_c/dt not a whole number, %d phases\n", kPhases);
  std::printf("  e      dt          max|de|/e   mean de/e   max|dtc|/tc\n");
  for (double e : {0.5, 0.875, 1.0}) {
    std::vector<Sweep> s;
    for (double f : {50.5, 100.5, 200.5}) {
      s.push_back(sweep(Geometry::pair, e, f));
      std::printf("  %.3f  t_c/%-6g %10.3e  %10.3e  %10.3e\n", e, f, s.back().max_abs_e,
                  s.back().mean_e, s.back().max_abs_tc);
    }
    std::printf("  %.3f  order of max|de| t_c/50.5 -> t_c/200.5: %.2f, of mean: %.2f\n", e,
                order(s[0].max_abs_e, s[2].max_abs_e, 200.5 / 50.5),
                order(s[0].mean_e, s[2].mean_e, 200.5 / 50.5));
    EXPECT_LT(s[0].max_abs_e, e == 0.5 ? 2e-2 : 5e-3) << "e = " << e;
    EXPECT_LT(std::fabs(s[0].mean_e), e == 0.5 ? 2e-3 : 5e-4) << "e = " << e;
    EXPECT_LT(s[0].max_abs_tc, 1e-3) << "e = " << e;
    // The per-phase error does shrink (at least first order) ...
    EXPECT_LT(s[2].max_abs_e, 0.4 * s[0].max_abs_e) << "e = " << e;
  }
}

std::uint64_t bits(double v) {
  return std::bit_cast<std::uint64_t>(v);
}

// A compact cluster of overlapping spheres with random velocities and spins, friction on so
// that the tangential forces and torques are exercised too. After each step every listed
// pair's two sides are exact negatives (bit for bit; a pair out of contact has both sides
// zero), and the contact forces sum to zero over all particles to round-off, so total
// momentum is conserved (no walls, no gravity).
TEST(Collision, PairForcesEqualAndOpposite) {
  const double m = sphere_mass(kRadius, kDensity);
  const double eta = damping_from_restitution(kStiffness, 0.875, 0.5 * m);
  EngineConfig cfg;
  cfg.contact = {kStiffness, eta, 2.0 / 7.0 * kStiffness, 0.25 * eta, 0.3};
  cfg.dt_s = contact_time(kStiffness, eta, 0.5 * m) / 50.0;
  cfg.skin_m = 0.4 * kRadius;
  cfg.friction = true;
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ParticleStore ps;
  std::int64_t id = 0;
  const double spacing = 1.95 * kRadius;  // overlaps of a few % of the radius
  const Vec3 centre{1.5 * spacing, 1.5 * spacing, 1.0 * spacing};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      for (int k = 0; k < 3; ++k) {
        const double a = kRadius * (1.0 + 0.05 * u(rng));
        const Vec3 x{spacing * i + 0.02 * kRadius * u(rng), spacing * j + 0.02 * kRadius * u(rng),
                     spacing * k + 0.02 * kRadius * u(rng)};
        // Random velocities plus an inward drift, so the cluster stays in contact a while.
        const Vec3 inward = -10.0 * (x - centre);
        const Vec3 v = inward + Vec3{0.05 * u(rng), 0.05 * u(rng), 0.05 * u(rng)};
        const Vec3 w{50.0 * u(rng), 50.0 * u(rng), 50.0 * u(rng)};
        ps.push_back(id++, x, v, w, a, sphere_mass(a, kDensity), Motion::free);
      }
  Simulation sim(MPI_COMM_WORLD, cfg, std::move(ps), {});
  auto momentum = [&]() {
    Vec3 p{};
    const auto& s = sim.particles();
    for (std::size_t k = 0; k < s.n_owned; ++k) p += s.mass[k] * s.velocity[k];
    return p;
  };
  const Vec3 p0 = momentum();
  double p_scale = 0.0;
  for (std::size_t k = 0; k < sim.particles().n_owned; ++k)
    p_scale += sim.particles().mass[k] * norm(sim.particles().velocity[k]);
  int contacts_seen = 0, steps_with_contacts = 0;
  for (int n = 0; n < 200; ++n) {
    sim.step();
    const PairList& pl = sim.pairs();
    ASSERT_EQ(pl.side_force.size(), 2 * pl.size());
    for (std::size_t q = 0; q < pl.size(); ++q) {
      const Vec3 fa = pl.side_force[2 * q], fb = pl.side_force[2 * q + 1];
      if (fa == Vec3{} && fb == Vec3{}) continue;  // out of contact (zero, either sign)
      ++contacts_seen;
      ASSERT_EQ(bits(fb.x), bits(-fa.x)) << "pair " << q << " step " << n;
      ASSERT_EQ(bits(fb.y), bits(-fa.y)) << "pair " << q << " step " << n;
      ASSERT_EQ(bits(fb.z), bits(-fa.z)) << "pair " << q << " step " << n;
    }
    const auto& s = sim.particles();
    Vec3 sum{};
    double scale = 0.0;
    for (std::size_t k = 0; k < s.n_owned; ++k) {
      sum += s.force[k];
      scale += norm(s.force[k]);
    }
    if (scale > 0.0) ++steps_with_contacts;
    ASSERT_LE(norm(sum), 1e-14 * scale) << "step " << n;
  }
  EXPECT_GT(contacts_seen, 1000);
  EXPECT_GE(steps_with_contacts, 100);
  const Vec3 p1 = momentum();
  std::printf(
      "%d steps with contacts, %d contacting pairs checked; momentum drift over 200 steps: %.3e of "
      "sum m|v| = %.3e kg m/s\n",
      steps_with_contacts, contacts_seen, norm(p1 - p0) / p_scale, p_scale);
  EXPECT_LT(norm(p1 - p0), 1e-13 * p_scale);
}

}  // namespace
