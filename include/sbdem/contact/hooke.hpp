// The frictional Hookean contact kernel, one stateless inline function shared by
// particle-particle and particle-wall contacts (a wall is a partner of infinite mass with
// zero branch length and the wall's velocity at the contact point).
//
// Normal:   F_n = (k_n delta - eta_n v_n) n, with v_n from the velocity at time t+dt
//           (predicted), so the dashpot has no half-step lag.
// Tangent:  the spring xi is first projected onto the current tangent plane keeping its
//           length, then advanced by v_t dt with v_t from the half-step velocities (midpoint
//           rule, second order); trial F_t = -k_t xi - eta_t v_t(t+dt); if |F_t| > mu |F_n|
//           the contact slides: F_t is cut to the Coulomb limit and xi reset to match.
// Torques:  T_i = -a_i' n x F_t and T_j = -a_j' n x F_t with branch lengths a' = a - delta/2.
// Energy:   the dissipation rates at t+dt (W; the caller integrates them over the steps):
//           damping eta_n v_n^2 (+ eta_t |v_t|^2 when sticking), sliding eta_t |v_t|^2 when
//           sliding; and the sliding loss of the step (J): the slip the Coulomb cut removes
//           from the spring, xi_trial - xi, times the mean spring force of the step,
//           k_t (xi_start + xi) / 2 (xi_start: the projected spring before the step), 0 when
//           sticking and k_t xi . v_t dt in steady sliding (the drop of spring energy
//           k_t (|xi_trial|^2 - |xi|^2) / 2 would count k_t |v_t dt|^2 / 2 too much per step).
// kFriction = false compiles the tangential part away (frictionless phases keep no springs).
//
// The number type R is double (one contact: walls) or a Pack of W doubles (W contacts at
// once: pairs, see lanes.hpp). The code has no branch on data: the Coulomb cut and the spring
// rescaling are selects, so a lane of a pack gives the bits of the scalar call.
#pragma once
#include "sbdem/contact/contact_params.hpp"
#include "sbdem/core/lanes.hpp"
#include "sbdem/core/vec3.hpp"

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"  // packs are always inlined into their caller

namespace sbdem {

// Kinematics of one contact (or one per lane), all in one frame. "pred" is the state
// predicted at t+dt, "half" the half-step state of the velocity Verlet scheme.
template <class R>
struct ContactKinematicsOf {
  Vec3Of<R> normal;              // 1, unit normal from j to i
  R overlap;                     // m, delta > 0
  R branch_i;                    // m, a_i - delta/2
  R branch_j;                    // m, a_j - delta/2 (0 for a wall)
  Vec3Of<R> v_rel_pred;          // m/s, v_i - v_j at t+dt (for a wall: v_j is the wall velocity)
  Vec3Of<R> w_i_pred, w_j_pred;  // rad/s
  Vec3Of<R> v_rel_half;          // m/s, v_i - v_j at t+dt/2
  Vec3Of<R> w_i_half, w_j_half;  // rad/s
  R r_eff;                       // m, R* = a_i a_j / (a_i + a_j) (a wall: a_i); set only for a
  R m_eff;                       // kg, m* = m_i m_j / (m_i + m_j)  law with kPairShape
  R rolling_inertia;             // kg m^2, I_r (rolling.hpp); set only for a law with kRolling
};
using ContactKinematics = ContactKinematicsOf<double>;

template <class R>
struct ContactResultOf {
  Vec3Of<R> force_i;   // N, force on i (force on j is the exact negative)
  Vec3Of<R> torque_i;  // N m
  Vec3Of<R> torque_j;  // N m
  R normal_force;      // N, signed magnitude k_n delta - eta_n v_n
  R dashpot_power;     // W, damping: normal dashpot, tangential dashpot when sticking
  R sliding_power;     // W, tangential dashpot of a sliding contact
  R slide_loss;        // J, dissipated by the Coulomb cut in this step
};
using ContactResult = ContactResultOf<double>;

template <class V, class R>
inline V tangential_velocity(V v_rel, V n, R v_n, V w_i, V w_j, R branch_i, R branch_j) {
  return v_rel - v_n * n - cross(branch_i * w_i + branch_j * w_j, n);
}

// Rotate the spring onto the tangent plane of n, keeping its length (a zero spring stays
// zero). When the spring already lies in the plane, len2 / proj2 is exactly 1 and so is its
// square root: the rescaling then returns s unchanged, bit for bit.
template <class V>
inline V project_spring(V spring, V n) {
  const auto len2 = norm2(spring);
  const V s = spring - dot(spring, n) * n;
  const auto proj2 = norm2(s);
  const decltype(proj2) zero{};  // a pack, not a scalar: GCC compares packs lane by lane
  return pick(proj2 > zero, lane_sqrt(len2 / proj2) * s, s);
}

// The tangential part of a contact, added to r: the spring projected and advanced, the trial
// force of stiffness k_t and dashpot eta_t, the Coulomb cut at mu_p |fn|, the torques, the
// dissipation figures (see the file's head). K is double (one k_t for every contact: Hooke)
// or R (a stiffness per contact: Hertz-Mindlin); the operations are the same either way.
template <class R, class K>
inline void add_tangential(ContactResultOf<R>& r, K k_t, K eta_t, double mu_p, R fn, R v_n,
                           const ContactKinematicsOf<R>& c, double dt_s, Vec3Of<R>& spring) {
  using V = Vec3Of<R>;
  const V n = c.normal;
  const V vt_half = tangential_velocity(c.v_rel_half, n, dot(c.v_rel_half, n), c.w_i_half,
                                        c.w_j_half, c.branch_i, c.branch_j);
  const V vt_pred =
      tangential_velocity(c.v_rel_pred, n, v_n, c.w_i_pred, c.w_j_pred, c.branch_i, c.branch_j);
  const V spring_start = project_spring(spring, n);
  spring = spring_start + dt_s * vt_half;
  const V ft_trial = -k_t * spring - eta_t * vt_pred;
  const R ft2 = norm2(ft_trial);
  const R limit = mu_p * lane_abs(fn);
  const auto slides = ft2 > limit * limit;
  const V ft = pick(slides, (limit / lane_sqrt(ft2)) * ft_trial, ft_trial);
  const V spring_trial = spring;
  spring = pick(slides, (-1.0 / k_t) * (ft + eta_t * vt_pred), spring);
  const R tangential_dashpot = eta_t * norm2(vt_pred);
  r.dashpot_power += pick(slides, R{}, tangential_dashpot);
  r.sliding_power = pick(slides, tangential_dashpot, R{});
  r.slide_loss = (0.5 * k_t) * dot(spring_trial - spring, spring_start + spring);
  r.force_i += ft;
  const V nxft = cross(n, ft);
  r.torque_i = -c.branch_i * nxft;
  r.torque_j = -c.branch_j * nxft;
}

template <bool kFriction, class R>
inline ContactResultOf<R> hooke_contact(const ContactParams& p, const ContactKinematicsOf<R>& c,
                                        double dt_s, Vec3Of<R>& spring) {
  const Vec3Of<R> n = c.normal;
  const R v_n = dot(c.v_rel_pred, n);
  const R fn = p.k_n * c.overlap - p.eta_n * v_n;
  ContactResultOf<R> r{fn * n, {}, {}, fn, (p.eta_n * v_n) * v_n, R{}, R{}};
  if constexpr (kFriction) {
    add_tangential(r, p.k_t, p.eta_t, p.mu_p, fn, v_n, c, dt_s, spring);
  } else {
    (void)dt_s;
    (void)spring;
  }
  return r;
}

// The law (contact/laws.hpp: what a law declares): Hooke, SPEC section 2.
struct HookeLaw {
  static constexpr ContactLawKind kKind = ContactLawKind::hooke;
  static constexpr bool kPairShape = false;  // reads neither r_eff nor m_eff
  static constexpr bool kRolling = false;    // WithRolling<HookeLaw> adds it (rolling.hpp)
  static constexpr int kSlots = 1;           // the tangential spring (a Vec3, m)

  // Parameters from the scene's material and a pair of mean particles (radius R*, reduced
  // mass m_r: eta_n is set to give it the restitution e).
  static ContactParams from_material(const MaterialSpec& m, double /*r_eff_m*/,
                                     double reduced_mass_kg) {
    ContactParams c;
    c.k_n = m.stiffness_N_m;
    c.eta_n = damping_from_restitution(c.k_n, m.restitution, reduced_mass_kg);
    c.k_t = m.tangential_stiffness_ratio * c.k_n;
    c.eta_t = m.tangential_damping_ratio * c.eta_n;
    c.mu_p = m.friction;
    return c;
  }
  // Contact time of a pair of reduced mass m_eff (radius r_eff unused); NaN when overdamped.
  static double contact_time_s(const ContactParams& c, double /*r_eff_m*/, double m_eff_kg) {
    return contact_time(c.k_n, c.eta_n, m_eff_kg);
  }
  template <bool kFriction, class R>
  static ContactResultOf<R> evaluate(const ContactParams& p, const ContactKinematicsOf<R>& c,
                                     double dt_s, Vec3Of<R>& spring) {
    return hooke_contact<kFriction>(p, c, dt_s, spring);
  }
  // J, elastic energy of a contact of overlap delta > 0 and spring xi.
  static double stored_energy_J(const ContactParams& c, double overlap_m, double /*r_eff_m*/,
                                Vec3 spring_m) {
    return 0.5 * c.k_n * overlap_m * overlap_m + 0.5 * c.k_t * norm2(spring_m);
  }
  // N/m, half the tangential stiffness a spring leaves a contact with (its energy is lost).
  static double leaving_half_k_t(const ContactParams& c) { return 0.5 * c.k_t; }
  // N/m, the current normal stiffness of a contact, and the one a contact leaves with.
  template <class R>
  static double normal_stiffness(const ContactParams& p, const ContactKinematicsOf<R>&) {
    return p.k_n;
  }
  static double leaving_k_n(const ContactParams& c) { return c.k_n; }
};

}  // namespace sbdem

#pragma GCC diagnostic pop
