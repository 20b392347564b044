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
// kFriction = false compiles the tangential part away (frictionless phases keep no springs).
#pragma once
#include "sbdem/contact/contact_params.hpp"
#include "sbdem/core/vec3.hpp"

namespace sbdem {

// Kinematics of one contact, all in one frame. "pred" is the state predicted at t+dt,
// "half" the half-step state of the velocity Verlet scheme.
struct ContactKinematics {
  Vec3 normal;       // 1, unit normal from j to i
  double overlap;    // m, delta > 0
  double branch_i;   // m, a_i - delta/2
  double branch_j;   // m, a_j - delta/2 (0 for a wall)
  Vec3 v_rel_pred;   // m/s, v_i - v_j at t+dt (for a wall: v_j is the wall velocity)
  Vec3 w_i_pred, w_j_pred;  // rad/s
  Vec3 v_rel_half;   // m/s, v_i - v_j at t+dt/2
  Vec3 w_i_half, w_j_half;  // rad/s
};

struct ContactResult {
  Vec3 force_i;   // N, force on i (force on j is the exact negative)
  Vec3 torque_i;  // N m
  Vec3 torque_j;  // N m
  double normal_force;  // N, signed magnitude k_n delta - eta_n v_n
  bool sliding;
};

inline Vec3 tangential_velocity(Vec3 v_rel, Vec3 n, double v_n, Vec3 w_i, Vec3 w_j,
                                double branch_i, double branch_j) {
  return v_rel - v_n * n - cross(branch_i * w_i + branch_j * w_j, n);
}

// Rotate the spring onto the tangent plane of n, keeping its length.
inline Vec3 project_spring(Vec3 spring, Vec3 n) {
  const double len2 = norm2(spring);
  Vec3 s = spring - dot(spring, n) * n;
  const double proj2 = norm2(s);
  if (proj2 > 0.0 && proj2 != len2) s = std::sqrt(len2 / proj2) * s;
  return s;
}

template <bool kFriction>
inline ContactResult hooke_contact(const ContactParams& p, const ContactKinematics& c,
                                   double dt_s, Vec3& spring) {
  const Vec3 n = c.normal;
  const double v_n = dot(c.v_rel_pred, n);
  const double fn = p.k_n * c.overlap - p.eta_n * v_n;
  ContactResult r{fn * n, {}, {}, fn, false};
  if constexpr (kFriction) {
    const Vec3 vt_half = tangential_velocity(c.v_rel_half, n, dot(c.v_rel_half, n), c.w_i_half,
                                             c.w_j_half, c.branch_i, c.branch_j);
    const Vec3 vt_pred =
        tangential_velocity(c.v_rel_pred, n, v_n, c.w_i_pred, c.w_j_pred, c.branch_i, c.branch_j);
    spring = project_spring(spring, n) + dt_s * vt_half;
    Vec3 ft = -p.k_t * spring - p.eta_t * vt_pred;
    const double ft2 = norm2(ft);
    const double limit = p.mu_p * std::fabs(fn);
    if (ft2 > limit * limit) {
      ft = (limit / std::sqrt(ft2)) * ft;
      spring = (-1.0 / p.k_t) * (ft + p.eta_t * vt_pred);
      r.sliding = true;
    }
    r.force_i += ft;
    const Vec3 nxft = cross(n, ft);
    r.torque_i = -c.branch_i * nxft;
    r.torque_j = -c.branch_j * nxft;
  } else {
    (void)dt_s;
    (void)spring;
  }
  return r;
}

}  // namespace sbdem
