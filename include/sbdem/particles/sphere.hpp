// What a particle's radius and density make of it: the mass of a solid sphere (its moment of
// inertia, 2/5 m a^2, is taken in ParticleStore::refresh_inverses and the integrator).
#pragma once
#include <numbers>

namespace sbdem {

// kg, mass of a sphere of radius a (m) and density rho (kg/m^3).
inline double sphere_mass(double radius_m, double density_kg_m3) {
  return density_kg_m3 * 4.0 / 3.0 * std::numbers::pi * radius_m * radius_m * radius_m;
}

}  // namespace sbdem
