// What a scene's numbers make: the derived parameters of SPEC sections 2 and 4 (masses, the
// contact law's eta_n and contact times, the time step and its stability bound, time scales and
// dimensionless numbers, the run length), with the refusals that need them (an overdamped
// pair, dt above the stability bound, a cell that holds no fill), and the energy scale of the
// settling criterion.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "sbdem/contact/contact_params.hpp"
#include "sbdem/scene/scene.hpp"

namespace sbdem {

struct DerivedParameters {
  double radius_mean_m, radius_min_m, radius_max_m;
  double mass_mean_kg, mass_min_kg;
  double reduced_mass_kg;        // m_mean / 2
  ContactParams contact;         // k_n, eta_n, k_t, eta_t, mu_p
  double contact_time_s;         // t_c of a pair of mean particles
  double contact_time_min_s;     // t_c of the smallest pair (same eta_n)
  double dt_s;                   // t_c / dt_fraction
  double steps_per_contact_min;  // t_c(smallest pair) / dt
  double gravity_m_s2;           // |g|
  double omega_rad_s;            // drive rate of the rotating part (split_bottom)
  double spinup_s;               // linear spin-up of the drive: 2 spinup_degrees / omega
  double skin_m;
  // Time scales and dimensionless numbers of SPEC section 4.
  double T_k_s, T_eta_s, T_g_s, T_omega_s, kappa_g, kappa;
  double duration_s;                  // simulated time of the run
  std::int64_t steps;                 // steps of the run
  double dt_stable_s;                 // stability bound of the explicit scheme (see derived.cpp)
  std::vector<std::string> warnings;  // "FILE: KEY: reason" notes that do not stop the run
};

// Throws InputError (naming material.restitution / material.stiffness) for an overdamped pair
// (a pair of mean particles, then the smallest),
// (naming time.dt_fraction) for dt above the stability bound unless the scene sets
// time.allow_unstable_dt, and (naming the geometry key) for a split_bottom cell that cannot
// hold its fill. Warns when dt exceeds t_c/10 of the smallest pair.
DerivedParameters derive_parameters(const Scene& scene);

// The energy scale of the settling criterion (preparation.settle_ke_fraction), J: m g d, or
// at g = 0 m (d / t_c)^2 (a mean particle moving one diameter per contact time).
double settle_energy_scale_J(const DerivedParameters& d);

// The law's linear (Hooke) or equivalent linear (derived) normal stiffness k_n of a scene, N/m:
// what a packing was settled with.
double linear_stiffness_N_m(const Scene& scene);

// Number of particles the scene will hold (explicit list, count, or from the fill height).
double scene_particle_count(const Scene& scene, const DerivedParameters& d);

}  // namespace sbdem
