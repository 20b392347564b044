// Small granular beds for the averaging tests: spheres on a loose (r, theta, z) lattice in an
// annular wedge between two cylinders above a bottom plane, radii uniform in [a_min, a_max]
// from a fixed seed, so every rank builds the same full particle set.
#pragma once
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include "sbdem/contact/contact_params.hpp"
#include "sbdem/engine/simulation.hpp"
#include "sbdem/particles/sphere.hpp"

namespace sbdem::testing {

struct BedSpec {
  double r_inner_m = 0.010, r_outer_m = 0.020;  // cylinder walls
  double sector_degrees = 30.0;                 // wedge
  int layers = 10;                              // lattice layers
  double a_min_m = 0.8e-3, a_max_m = 1.2e-3;    // radii
  double density_kg_m3 = 2000.0;
  double stiffness_N_m = 100.0;
  double restitution = 0.5;
  double friction = 0.0;  // mu_p (0: frictionless)
  double g_m_s2 = 10.0;
  std::uint64_t seed = 7;
};

inline double mean_mass(const BedSpec& b) {
  return sphere_mass(0.5 * (b.a_min_m + b.a_max_m), b.density_kg_m3);
}

inline EngineConfig bed_config(const BedSpec& b) {
  const double m_r = 0.5 * mean_mass(b);
  const double eta = damping_from_restitution(b.stiffness_N_m, b.restitution, m_r);
  EngineConfig cfg;
  cfg.contact = {b.stiffness_N_m, eta, 2.0 / 7.0 * b.stiffness_N_m, 0.25 * eta, b.friction};
  cfg.dt_s = contact_time(b.stiffness_N_m, eta, m_r) / 50.0;
  cfg.skin_m = 0.2 * (b.a_min_m + b.a_max_m);
  cfg.gravity_m_s2 = {0.0, 0.0, -b.g_m_s2};
  cfg.friction = b.friction > 0.0;
  cfg.sector_degrees = b.sector_degrees;
  return cfg;
}

// Lattice spacing 2.2 a_max, positions jittered by up to 0.05 a_max; ids in creation order.
inline ParticleStore lattice_bed(const BedSpec& b) {
  std::mt19937_64 rng(b.seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double s = 2.2 * b.a_max_m, wedge = b.sector_degrees * std::numbers::pi / 180.0;
  ParticleStore ps;
  std::int64_t id = 0;
  for (int k = 0; k < b.layers; ++k)
    for (double r = b.r_inner_m + 0.5 * s; r < b.r_outer_m - 0.5 * s; r += s) {
      const int n_theta = static_cast<int>(std::floor(wedge * r / s));
      for (int j = 0; j < n_theta; ++j) {
        const double th = (j + 0.5) * wedge / n_theta;
        const double jitter = 0.05 * b.a_max_m;
        const Vec3 x{r * std::cos(th) + jitter * (2 * u(rng) - 1),
                     r * std::sin(th) + jitter * (2 * u(rng) - 1), (k + 0.5) * s};
        const double a = b.a_min_m + (b.a_max_m - b.a_min_m) * u(rng);
        ps.push_back(id++, x, {}, {}, a, sphere_mass(a, b.density_kg_m3), Motion::free);
      }
    }
  return ps;
}

inline std::vector<Wall> bed_walls(const BedSpec& b) {
  return {CylinderWall{b.r_inner_m, false, 0.0}, CylinderWall{b.r_outer_m, true, 0.0},
          PlaneWall{{0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, {}}};
}

}  // namespace sbdem::testing
