// Rolling resistance (SPEC section 2b): the elastic-plastic spring-dashpot torque of Ai, Chen,
// Rotter & Ooi (2011), their model C, added to a base law's contact (WithRolling<Base>).
//
// A second history slot per contact, the rolling angle theta (rad, a vector in the tangent
// plane), carried like the tangential spring: rotated by the wedge, transported with its
// owner, archived by key, seen from the other particle as its negative. In the kernel:
//   w_r      = (w_i - w_j) projected onto the tangent plane (rad/s; twisting about n is
//              free), w_j = 0 for a static wall and Omega z for a rotating one
//   theta    projected onto the tangent plane keeping its length, advanced by w_r(t+dt/2) dt
//   k_r      = 2.25 k_n mu_r^2 R*^2 (N m/rad; k_n the base law's current normal stiffness:
//              Hooke's k_n, Hertz-Mindlin's S_n), eta_r = 2 zeta sqrt(I_r k_r) (N m s), with
//              I_r = 1 / (1/I_i + 1/I_j), I = (7/5) m a^2 a sphere's inertia about its contact
//              point (a wall: I_j infinite) and zeta the damping ratio
//   spring   M_k = -k_r theta, cut at M_max = mu_r R* |F_n| (plastic rolling: the angle is
//              reset to match, theta = -M_k / k_r)
//   dashpot  M_d = -eta_r w_r(t+dt) while elastic, 0 while plastic (model C: the dashpot acts
//              only below full mobilisation, so steady plastic rolling resists with exactly
//              M_max and the dashpot never drives the spring backwards)
//   torques  T_i += M_k + M_d, T_j -= M_k + M_d (equal and opposite; no force)
// Energy, like the tangential part: stored k_r |theta|^2 / 2; the dashpot eta_r |w_r|^2 as
// damping; the plastic cut's loss k_r (theta_trial - theta) . (theta_start + theta) / 2 as the
// sliding loss of the step (k_r theta . w_r dt in steady plastic rolling).
// kFriction = false: no rolling torque (a frictionless phase keeps no history at all).
// Time step: the rolling mode's rate sqrt(k_r / I_r) is 0.90 mu_r sqrt(k_n / m) for two equal
// spheres (R* = a/2, I_r = 0.7 m a^2) and 1.27 mu_r sqrt(k_n / m) on a wall, below the normal
// mode's sqrt(2 k_n / m) for mu_r < 1: the base law's dt bound covers it.
// Rotating walls: w_j is the wall's own rotation (Omega z beyond the split), so a particle
// turning with the outer cylinder feels no rolling torque.
#pragma once
#include "sbdem/contact/hooke.hpp"

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"  // packs are always inlined into their caller

namespace sbdem {

template <class V>
inline V tangent_part(V w, V n) {
  return w - dot(w, n) * n;
}

// The rolling torque of a contact whose base law has filled r (normal_force, torques), with
// the base law's current normal stiffness k_n; theta is the contact's rolling angle.
template <class R, class K>
inline void add_rolling(ContactResultOf<R>& r, const ContactParams& p, K k_n,
                        const ContactKinematicsOf<R>& c, double dt_s, Vec3Of<R>& theta) {
  using V = Vec3Of<R>;
  const V n = c.normal;
  const R lever = p.rolling.mu_r * c.r_eff;  // m, mu_r R*
  const R k_r = (2.25 * k_n) * (lever * lever);
  const R eta_r = (2.0 * p.rolling.damping_ratio) * lane_sqrt(c.rolling_inertia * k_r);
  const V wr_half = tangent_part(c.w_i_half - c.w_j_half, n);
  const V wr_pred = tangent_part(c.w_i_pred - c.w_j_pred, n);
  const V theta_start = project_spring(theta, n);
  theta = theta_start + dt_s * wr_half;
  const V spring_trial = -k_r * theta;
  const R m2 = norm2(spring_trial);
  const R limit = lever * lane_abs(r.normal_force);
  const auto plastic = m2 > limit * limit;
  const V spring = pick(plastic, (limit / lane_sqrt(m2)) * spring_trial, spring_trial);
  const V theta_trial = theta;
  theta = pick(plastic, (-1.0 / k_r) * spring, theta);
  const V dashpot = pick(plastic, V{}, -eta_r * wr_pred);
  const V m = spring + dashpot;
  r.dashpot_power += pick(plastic, R{}, eta_r * norm2(wr_pred));
  r.slide_loss += (0.5 * k_r) * dot(theta_trial - theta, theta_start + theta);
  r.torque_i += m;
  r.torque_j = r.torque_j - m;
}

// A base law (HookeLaw, HertzMindlinLaw) with the rolling torque: the variant the pass table
// takes when material.rolling_friction > 0 (visit_law), so a scene without rolling runs the
// base law's passes unchanged.
template <class Base>
struct WithRolling {
  static constexpr ContactLawKind kKind = Base::kKind;
  static constexpr bool kPairShape = true;  // reads r_eff (and the passes fill rolling_inertia)
  static constexpr bool kRolling = true;
  static constexpr int kSlots = 2;  // the tangential spring (m) and the rolling angle (rad)

  static ContactParams from_material(const MaterialSpec& m, double r_eff_m, double m_eff_kg) {
    return Base::from_material(m, r_eff_m, m_eff_kg);
  }
  static double contact_time_s(const ContactParams& c, double r_eff_m, double m_eff_kg) {
    return Base::contact_time_s(c, r_eff_m, m_eff_kg);
  }
  template <bool kFriction, class R>
  static ContactResultOf<R> evaluate(const ContactParams& p, const ContactKinematicsOf<R>& c,
                                     double dt_s, Vec3Of<R>& spring, Vec3Of<R>& theta) {
    ContactResultOf<R> r = Base::template evaluate<kFriction>(p, c, dt_s, spring);
    if constexpr (kFriction) add_rolling(r, p, Base::normal_stiffness(p, c), c, dt_s, theta);
    return r;
  }
  static double stored_energy_J(const ContactParams& c, double overlap_m, double r_eff_m,
                                Vec3 spring_m, Vec3 theta_rad) {
    ContactKinematics k{};
    k.overlap = overlap_m, k.r_eff = r_eff_m;
    const double lever = c.rolling.mu_r * r_eff_m;
    const double k_r = 2.25 * Base::normal_stiffness(c, k) * lever * lever;
    return Base::stored_energy_J(c, overlap_m, r_eff_m, spring_m) + 0.5 * k_r * norm2(theta_rad);
  }
  static double leaving_half_k_t(const ContactParams& c) { return Base::leaving_half_k_t(c); }
  // N m/rad/m^2, half the rolling stiffness a contact leaves with, per R*^2 (its energy is
  // lost): 2.25 k_n mu_r^2 / 2 for a law whose k_n stays at contact's end (Hooke), else 0.
  static double leaving_half_k_r_per_r2(const ContactParams& c) {
    return 0.5 * 2.25 * Base::leaving_k_n(c) * (c.rolling.mu_r * c.rolling.mu_r);
  }
};

}  // namespace sbdem

#pragma GCC diagnostic pop
