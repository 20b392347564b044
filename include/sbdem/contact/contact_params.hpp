// Parameters of the frictional Hookean (linear spring-dashpot) contact law, derived once
// per run from the user's stiffness k_n and normal restitution e of a pair of mean
// particles (SPEC section 2):
//   eta_n = -2 ln(e) sqrt(m_r k_n / (pi^2 + ln(e)^2)),   m_r = m_mean / 2,
//   t_c   = pi / sqrt(k_n/m_r - (eta_n / (2 m_r))^2).
// The same eta_n (absolute damping) acts on every pair and on particle-wall contacts.
// Other laws keep their own parameters beside these (HertzMindlinParams; the law that reads
// them is `law`, see contact/laws.hpp); k_n is then the law's equivalent linear stiffness,
// which the dt bound, the time scales and the stiffness ramp read.
#pragma once
#include <string>

#include "sbdem/scene/scene.hpp"

namespace sbdem {

struct ContactParams {
  double k_n = 0.0;    // N/m, normal spring stiffness
  double eta_n = 0.0;  // kg/s, normal dashpot coefficient
  double k_t = 0.0;    // N/m, tangential spring stiffness
  double eta_t = 0.0;  // kg/s, tangential dashpot coefficient
  double mu_p = 0.0;   // 1, Coulomb friction coefficient between particles (and walls)
  ContactLawKind law = ContactLawKind::hooke;  // the law the force passes evaluate
  struct HertzMindlinParams {
    double e_star_Pa = 0.0;              // Pa, E* = E / (2 (1 - nu^2)) (two equal materials)
    double g_star_Pa = 0.0;              // Pa, G* = E / (4 (2 - nu) (1 + nu))
    double damping_factor = 0.0;         // 1, 2 sqrt(5/6) |beta|, beta = ln e / sqrt(ln^2 e + pi^2)
    double mass_per_cubic_radius = 0.0;  // kg/m^3, (4/3) pi rho: a sphere's mass over a^3
    double impact_speed_m_s = 1.0;       // m/s, the speed the contact time is stated at
  } hertz{};
  struct RollingParams {                 // rolling resistance (contact/rolling.hpp), any base law
    double mu_r = 0.0;                   // 1, rolling friction; 0: off (the base law's passes)
    double damping_ratio = 0.0;          // 1, zeta: eta_r = 2 zeta sqrt(I_r k_r)
    double mass_per_cubic_radius = 0.0;  // kg/m^3, (4/3) pi rho (the inertias I_r)
    bool on() const { return mu_r > 0.0; }
  } rolling{};
};

// eta_n for a pair of reduced mass m_r with stiffness k_n and restitution e in (0, 1].
double damping_from_restitution(double k_n, double e, double reduced_mass_kg);
// Contact duration of the damped oscillator; returns a NaN when the pair is overdamped.
double contact_time(double k_n, double eta_n, double reduced_mass_kg);
// Normal restitution of the damped oscillator (exp(-eta t_c / (2 m_r))).
double restitution_of(double k_n, double eta_n, double reduced_mass_kg);

}  // namespace sbdem
