// The Hertz-Mindlin (no-slip) contact law, SPEC section 2b, with the geometry, spring
// transport and Coulomb cut of the Hookean kernel (hooke.hpp: add_tangential).
//
// With R* = a_i a_j / (a_i + a_j) and m* = m_i m_j / (m_i + m_j) of the pair (a wall: R* = a_i,
// m* = m_i), sqrt(R* delta) = s:
//   normal stiffness  S_n = 2 E* s,  elastic force (2/3) S_n delta = (4/3) E* sqrt(R*) delta^1.5
//   normal dashpot    eta_n = 2 sqrt(5/6) |beta| sqrt(S_n m*),  F_n = (2/3) S_n delta - eta_n v_n
//   tangential        S_t = 8 G* s (no-slip Mindlin), eta_t = 2 sqrt(5/6) |beta| sqrt(S_t m*),
//                     trial F_t = -S_t xi - eta_t v_t on the spring xi (as Hooke's, with k_t
//                     the current S_t), cut at mu_p |F_n|
//   stored energy     (8/15) E* sqrt(R*) delta^2.5 = (4/15) S_n delta^2, plus S_t |xi|^2 / 2
// beta = ln e / sqrt(ln^2 e + pi^2): the dashpot scales like the stiffness so a given e holds at
// every impact speed (the value it reaches is tested: tests/test_hertz_mindlin.cpp).
// Elastic head-on contact time t_c = 2.87 (m*^2 / (R* E*^2 v))^(1/5) at impact speed v (the
// scene's material.impact_speed: dt = t_c / dt_fraction of a mean pair at that speed); the
// equivalent linear stiffness k_n (the dt stability bound, the time scales, the ramp) is S_n at
// the peak overlap of that impact, delta_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5).
// A spring that leaves contact keeps no energy (S_t -> 0 as delta -> 0).
#pragma once
#include <cmath>
#include <numbers>

#include "sbdem/contact/hooke.hpp"

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"  // packs are always inlined into their caller

namespace sbdem {

template <bool kFriction, class R>
inline ContactResultOf<R> hertz_mindlin_contact(const ContactParams& p,
                                                const ContactKinematicsOf<R>& c, double dt_s,
                                                Vec3Of<R>& spring) {
  const ContactParams::HertzMindlinParams& h = p.hertz;
  const Vec3Of<R> n = c.normal;
  const R v_n = dot(c.v_rel_pred, n);
  const R root = lane_sqrt(c.r_eff * c.overlap);  // m, sqrt(R* delta)
  const R s_n = (2.0 * h.e_star_Pa) * root;
  const R eta_n = h.damping_factor * lane_sqrt(s_n * c.m_eff);
  const R fn = (2.0 / 3.0) * (s_n * c.overlap) - eta_n * v_n;
  ContactResultOf<R> r{fn * n, {}, {}, fn, (eta_n * v_n) * v_n, R{}, R{}};
  if constexpr (kFriction) {
    const R s_t = (8.0 * h.g_star_Pa) * root;
    const R eta_t = h.damping_factor * lane_sqrt(s_t * c.m_eff);
    add_tangential(r, s_t, eta_t, p.mu_p, fn, v_n, c, dt_s, spring);
  } else {
    (void)dt_s;
    (void)spring;
  }
  return r;
}

struct HertzMindlinLaw {
  static constexpr ContactLawKind kKind = ContactLawKind::hertz_mindlin;
  static constexpr bool kPairShape = true;  // reads r_eff and m_eff
  static constexpr bool kRolling = false;   // WithRolling<HertzMindlinLaw> adds it
  static constexpr int kSlots = 1;          // the tangential spring (a Vec3, m)

  // Peak overlap of an elastic head-on impact at speed v.
  static double peak_overlap_m(double e_star_Pa, double r_eff_m, double m_eff_kg, double v_m_s) {
    return std::pow(15.0 * m_eff_kg * v_m_s * v_m_s / (16.0 * e_star_Pa * std::sqrt(r_eff_m)), 0.4);
  }
  static ContactParams from_material(const MaterialSpec& m, double r_eff_m, double m_eff_kg) {
    const double nu = m.poisson_ratio, ln_e = std::log(m.restitution);
    const double pi = std::numbers::pi;
    ContactParams c;
    c.law = kKind;
    c.mu_p = m.friction;
    c.hertz.e_star_Pa = m.youngs_modulus_Pa / (2.0 * (1.0 - nu * nu));
    c.hertz.g_star_Pa = m.youngs_modulus_Pa / (4.0 * (2.0 - nu) * (1.0 + nu));
    c.hertz.damping_factor =
        2.0 * std::sqrt(5.0 / 6.0) * std::abs(ln_e) / std::sqrt(ln_e * ln_e + pi * pi);
    c.hertz.mass_per_cubic_radius = 4.0 / 3.0 * pi * m.density_kg_m3;
    c.hertz.impact_speed_m_s = m.impact_speed_m_s;
    // The equivalent linear law at the peak of a mean pair's impact at the stated speed.
    const double root = std::sqrt(
        r_eff_m * peak_overlap_m(c.hertz.e_star_Pa, r_eff_m, m_eff_kg, m.impact_speed_m_s));
    c.k_n = 2.0 * c.hertz.e_star_Pa * root;
    c.k_t = 8.0 * c.hertz.g_star_Pa * root;
    c.eta_n = c.hertz.damping_factor * std::sqrt(c.k_n * m_eff_kg);
    c.eta_t = c.hertz.damping_factor * std::sqrt(c.k_t * m_eff_kg);
    return c;
  }
  // Elastic head-on contact time at the stated impact speed (the damped one is longer).
  static double contact_time_s(const ContactParams& c, double r_eff_m, double m_eff_kg) {
    const double e = c.hertz.e_star_Pa, v = c.hertz.impact_speed_m_s;
    return 2.87 * std::pow(m_eff_kg * m_eff_kg / (r_eff_m * e * e * v), 0.2);
  }
  template <bool kFriction, class R>
  static ContactResultOf<R> evaluate(const ContactParams& p, const ContactKinematicsOf<R>& c,
                                     double dt_s, Vec3Of<R>& spring) {
    return hertz_mindlin_contact<kFriction>(p, c, dt_s, spring);
  }
  static double stored_energy_J(const ContactParams& c, double overlap_m, double r_eff_m,
                                Vec3 spring_m) {
    const double root = std::sqrt(r_eff_m * overlap_m);
    const double s_n = 2.0 * c.hertz.e_star_Pa * root, s_t = 8.0 * c.hertz.g_star_Pa * root;
    return 4.0 / 15.0 * s_n * overlap_m * overlap_m + 0.5 * s_t * norm2(spring_m);
  }
  static double leaving_half_k_t(const ContactParams&) { return 0.0; }
  // N/m, the current normal stiffness S_n = 2 E* sqrt(R* delta), and the one a contact leaves
  // with (0).
  template <class R>
  static R normal_stiffness(const ContactParams& p, const ContactKinematicsOf<R>& c) {
    return (2.0 * p.hertz.e_star_Pa) * lane_sqrt(c.r_eff * c.overlap);
  }
  static double leaving_k_n(const ContactParams&) { return 0.0; }
};

}  // namespace sbdem

#pragma GCC diagnostic pop
