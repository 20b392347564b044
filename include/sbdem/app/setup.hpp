// From a validated Scene to the engine: derived parameters (SPEC sections 2 and 4: masses,
// eta_n, contact times, dt, time scales, dimensionless numbers), the checks that need them
// (the cell, memory, decomposition, the run plan) and the initial particles and walls (planes,
// cylinders) of a scene of kind "particles".
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "sbdem/app/simulation.hpp"
#include "sbdem/io/checkpoint.hpp"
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
  double duration_s;             // simulated time of the run
  std::int64_t steps;            // steps of the run
  double dt_stable_s;            // stability bound of the explicit scheme (see derive_parameters)
  std::vector<std::string> warnings;  // "FILE: KEY: reason" notes that do not stop the run
};

// Throws InputError (naming material.restitution / material.stiffness) for an overdamped pair,
// and (naming time.dt_fraction) for dt above the stability bound unless the scene sets
// time.allow_unstable_dt. Warns when dt exceeds t_c/10 of the smallest pair.
DerivedParameters derive_parameters(const Scene& scene);

// Refuses (InputError naming particles.count or geometry.fill_height) a run whose particles
// need more memory per rank than this machine has.
void check_memory(const Scene& scene, const DerivedParameters& d, int ranks);

// Refuses (InputError naming parallel.decomposition) more ranks than sectors allow, before
// anything is written (the engine checks again on the real particle positions).
void check_decomposition(const Scene& scene, const DerivedParameters& d, int ranks);

// What check and run refuse or warn about before running (exit 2 naming the key, or a
// warning in d.warnings): a split_bottom run measured in rotation with rotation_hz = 0, a
// run without steps, averaging.start_degrees at or beyond the end of the run (and too few
// samples), snapshot_interval below dt (checkpoint_interval: a warning), huge snapshot
// output, an initial speed that moves a particle (or a plane) a radius per step, the
// averaging grid's rounding of dr, g = 0 for a fill.
void check_run_plan(const Scene& scene, DerivedParameters& d);

// The energy scale of the settling criterion (preparation.settle_ke_fraction), J: m g d, or
// at g = 0 m (d / t_c)^2 (a mean particle moving one diameter per contact time).
double settle_energy_scale_J(const DerivedParameters& d);

// Number of particles the scene will hold (explicit list, count, or from the fill height).
double scene_particle_count(const Scene& scene, const DerivedParameters& d);

EngineConfig engine_config(const Scene& scene, const DerivedParameters& d);

// What the engine continues from a checkpoint (or prepared packing) besides its particles:
// springs, clock and drive.
RestartState restart_state(const Checkpoint& c);

struct InitialState {
  ParticleStore particles;
  std::vector<Wall> walls;
};
// Particles (ids = list order) and plane walls of a scene of kind "particles".
InitialState particles_scene_state(const Scene& scene);

}  // namespace sbdem
