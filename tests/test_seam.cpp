// The periodic seam of the wedge (a rotation by the wedge angle, SPEC section 3):
//  - a particle leaving through theta = Theta reappears at theta = 0 with its position,
//    velocity and angular velocity rotated by -Theta (checked against free flight);
//  - a sliding contact straddling the seam keeps its tangential spring and gives the same
//    force as the same contact rotated into the middle of the wedge, to round-off, also when
//    one of the particles is wrapped across the seam during the contact;
//  - the same for a wedge angle that is not a multiple of 90 degrees (inexact rotation).
// Tolerances are round-off ones (1e-12 relative): the two copies differ only by the
// rounding of the rotations.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "sbdem/contact/contact_params.hpp"
#include "sbdem/engine/simulation.hpp"
#include "sbdem/particles/sphere.hpp"

namespace {

using namespace sbdem;

constexpr double kA = 1.0e-3, kRho = 2000.0, kKn = 100.0;

EngineConfig config(double sector_degrees) {
  const double m = sphere_mass(kA, kRho);
  const double eta = damping_from_restitution(kKn, 0.875, 0.5 * m);
  EngineConfig cfg;
  cfg.contact = {kKn, eta, 2.0 / 7.0 * kKn, 0.25 * eta, 0.5};
  cfg.dt_s = contact_time(kKn, eta, 0.5 * m) / 50.0;
  cfg.skin_m = 0.2 * kA;
  cfg.gravity_m_s2 = {};
  cfg.friction = true;
  cfg.sector_degrees = sector_degrees;
  return cfg;
}

Vec3 rotate_z(Vec3 v, double a) {
  return {std::cos(a) * v.x - std::sin(a) * v.y, std::sin(a) * v.x + std::cos(a) * v.y, v.z};
}

std::size_t index_of(const ParticleStore& p, std::int64_t id) {
  for (std::size_t k = 0; k < p.n_owned; ++k)
    if (p.id[k] == id) return k;
  ADD_FAILURE() << "particle " << id << " lost";
  return 0;
}

double rel(Vec3 a, Vec3 b) {
  return norm(a - b) / std::max(norm(b), 1e-300);
}

TEST(Seam, ParticleCrossingReappearsRotated) {
  const double theta = 90.0 * std::numbers::pi / 180.0;
  const EngineConfig cfg = config(90.0);
  const double m = sphere_mass(kA, kRho);
  // Just below theta = 90 degrees at r = 30 mm, moving in +theta (towards -x), spinning.
  const Vec3 x0{0.3e-3, 30e-3, 5e-3}, v0{-0.05, 0.0, 0.01}, w0{1.0, 2.0, 3.0};
  ParticleStore ps;
  ps.push_back(0, x0, v0, w0, kA, m, Motion::free);
  Simulation sim(MPI_COMM_WORLD, cfg, std::move(ps), {});
  bool wrapped = false;
  for (int n = 1; n <= 5000 && !wrapped; ++n) {
    sim.step();
    const Vec3 x = sim.particles().position[0];
    wrapped = std::atan2(x.y, x.x) < 0.5;
  }
  ASSERT_TRUE(wrapped) << "the particle never crossed the seam";
  const double t = sim.time();
  const ParticleStore& p = sim.particles();
  // Free flight from x0, then the rotation by -Theta (exact at 90 degrees: (x, y) -> (y, -x)).
  EXPECT_LT(rel(p.position[0], rotate_z(x0 + t * v0, -theta)), 1e-12);
  EXPECT_LT(rel(p.velocity[0], rotate_z(v0, -theta)), 1e-12);
  EXPECT_LT(rel(p.angular_velocity[0], rotate_z(w0, -theta)), 1e-12);
  EXPECT_GE(std::atan2(p.position[0].y, p.position[0].x), 0.0);
}

// Two particles in a sliding, rolling contact that drifts fast towards -theta, so the leading
// one crosses theta = 0 (and is wrapped at a rebuild) during the contact; `phase` rotates the
// whole configuration. Lined up along theta, overlapping by 2 % of a radius (a definite
// contact: starting exactly at touch would make the first dashpot sample depend on the
// rounding of the overlap), approaching at 0.1 m/s.
ParticleStore contact_pair(double phase) {
  const double m = sphere_mass(kA, kRho);
  const double r0 = 30e-3, theta0 = 1.02 * kA / r0;  // the leading particle starts at theta > 0
  const Vec3 centre = rotate_z({r0 * std::cos(theta0), r0 * std::sin(theta0), 5e-3}, phase);
  const Vec3 e_t = rotate_z({-std::sin(theta0), std::cos(theta0), 0.0}, phase);
  const Vec3 e_r = rotate_z({std::cos(theta0), std::sin(theta0), 0.0}, phase);
  const Vec3 drift = -0.4 * e_t;  // m/s
  ParticleStore ps;
  ps.push_back(0, centre - 0.99 * kA * e_t, drift + 0.05 * e_t + 0.02 * e_r + Vec3{0, 0, 0.01},
               rotate_z({5.0, 0, 2.0}, phase), kA, m, Motion::free);
  ps.push_back(1, centre + 0.99 * kA * e_t, drift - 0.05 * e_t - 0.02 * e_r,
               rotate_z({0, -3.0, 0}, phase), kA, m, Motion::free);
  return ps;
}

void compare_seam_and_bulk(double sector_degrees) {
  const EngineConfig cfg = config(sector_degrees);
  const double theta = sector_degrees * std::numbers::pi / 180.0;
  // Straddling the seam (the pair centred at theta = 0: particle 0 lies at theta < 0 and is
  // wrapped to theta ~ Theta at the first rebuild) and the same pair at theta = Theta/2.
  Simulation seam(MPI_COMM_WORLD, cfg, contact_pair(0.0), {});
  Simulation bulk(MPI_COMM_WORLD, cfg, contact_pair(0.5 * theta), {});
  double worst = 0.0, spring_seen = 0.0;
  bool wrapped_in_contact = false;
  for (int n = 0; n < 70; ++n) {
    seam.step();
    bulk.step();
    for (std::int64_t id : {0, 1}) {
      const ParticleStore& a = seam.particles();
      const ParticleStore& b = bulk.particles();
      const std::size_t ka = index_of(a, id), kb = index_of(b, id);
      // Bring the seam copy into the bulk copy's frame: undo its wrap, rotate by Theta/2.
      const Vec3 xa = a.position[ka];
      const double back = std::atan2(xa.y, xa.x) > 0.5 * theta ? -theta : 0.0;
      const double to_bulk = back + 0.5 * theta;
      worst = std::max(worst, rel(rotate_z(a.force[ka], to_bulk), b.force[kb]));
      worst = std::max(worst, rel(rotate_z(a.torque[ka], to_bulk), b.torque[kb]));
      worst = std::max(worst, rel(rotate_z(a.velocity[ka], to_bulk), b.velocity[kb]));
    }
    double spring_now = 0.0;
    for (const Vec3& s : seam.pairs().spring) spring_now = std::max(spring_now, norm(s));
    spring_seen = std::max(spring_seen, spring_now);
    const Vec3 x0 = seam.particles().position[index_of(seam.particles(), 0)];
    if (spring_now > 0.0 && std::atan2(x0.y, x0.x) > 0.5 * theta) wrapped_in_contact = true;
  }
  EXPECT_GT(spring_seen, 0.0) << "the contact never loaded its tangential spring";
  EXPECT_TRUE(wrapped_in_contact) << "the leading particle was not wrapped during the contact";
  // Round-off of the rotations, amplified by the cancellation in the overlap
  // (|x| / delta ~ 1e3) and by 70 steps of spring integration.
  EXPECT_LT(worst, 1e-9) << "seam and bulk copies of the contact disagree beyond round-off";
  std::printf("wedge %.0f deg: largest relative difference seam vs bulk %.2e\n", sector_degrees,
              worst);
}

TEST(Seam, ContactAcrossSeamMatchesBulkContact90) {
  compare_seam_and_bulk(90.0);
}
TEST(Seam, ContactAcrossSeamMatchesBulkContact60) {
  compare_seam_and_bulk(60.0);
}

}  // namespace
