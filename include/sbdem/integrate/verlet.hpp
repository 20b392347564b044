// Velocity Verlet for translation and rotation of free spheres (I = 2/5 m a^2), with a
// velocity predictor for the dashpots:
//   1. v += dt/2 a(t);  w += dt/2 alpha(t);  x += dt v            (kick_drift)
//   2. prescribed particles are put where their motion says at t+dt (prescribe, prescribe_motion)
//   3. v_pred = v + dt/2 a(t) ~ v(t+dt) + O(dt^2)                   (predicted, predict_velocities)
//   4. forces at t+dt with dashpots on v_pred, springs advanced with the half-step v
//   5. v += dt/2 a(t+dt);  w += dt/2 alpha(t+dt)                     (kick, final_kick)
// With no damping this is the symplectic scheme; the predictor keeps the damped scheme
// second order instead of the first order of a half-step-lagged dashpot.
// advance() does 1-3 and the neighbour-list displacement test in one pass over the particles
// (each particle's operations are those of the separate functions, in the same order), and
// can do step 5 of the step before first: the engine leaves a step's final kick pending when
// nothing looks at the velocities before the next step, so one pass over the particles does
// 5 and 1-3 (the same operations, in the same order: the same bits).
#pragma once
#include <cmath>

#include "sbdem/core/vec3.hpp"
#include "sbdem/particles/particle_store.hpp"

namespace sbdem {

// Prescribed rigid rotation about z of the particles whose motion is Motion::rotating. With a
// spin-up the rate rises linearly from 0 to omega over spinup_s (angle omega tau^2 / (2 T)),
// then stays (angle omega (tau - T/2)); without one (spinup_s = 0) the angle is omega tau.
struct Drive {
  double omega_rad_s = 0.0;   // rotation rate of the moving part (after the spin-up)
  double start_time_s = 0.0;  // time at which the rotation angle was 0 (anchor positions)
  double spinup_s = 0.0;      // s, duration of the linear spin-up (0: full rate at once)
  double angle_rad(double t) const {
    const double tau = t - start_time_s;
    if (tau >= spinup_s) return omega_rad_s * (tau - 0.5 * spinup_s);
    return tau > 0.0 ? 0.5 * omega_rad_s * tau * (tau / spinup_s) : 0.0;
  }
  double rate_rad_s(double t) const {
    const double tau = t - start_time_s;
    if (tau >= spinup_s) return omega_rad_s;
    return tau > 0.0 ? omega_rad_s * (tau / spinup_s) : 0.0;
  }
};

// A step's final kick (step 5) left for the next advance pass: half the step it ends, and
// the gravity of its accelerations.
struct PendingKick {
  double half_dt_s;
  Vec3 gravity_m_s2;
};

// The per-particle operations of steps 1-3 and 5, shared by the loops below and advance()'s
// one pass (advance_particles) so that every path does the same arithmetic. Rotation (cos, sin) and
// rate om are those of the drive at the time the particle is put at.
namespace verlet {
// A free particle's velocities and the accelerations of the last force evaluation, held in
// registers: the per-particle operations of steps 1, 3 and 5 act on it, so every loop (and
// advance's one pass) does the same arithmetic.
struct FreeMotion {
  Vec3 v, w;      // m/s, rad/s
  Vec3 a, alpha;  // m/s^2, rad/s^2
};
inline FreeMotion free_motion(const ParticleStore& ps, std::size_t k) {
  return {ps.velocity[k], ps.angular_velocity[k], ps.accel_prev[k], ps.ang_accel_prev[k]};
}
inline void store(ParticleStore& ps, std::size_t k, const FreeMotion& m) {
  ps.velocity[k] = m.v, ps.angular_velocity[k] = m.w;
  ps.accel_prev[k] = m.a, ps.ang_accel_prev[k] = m.alpha;
}
// Step 5: the accelerations from force and torque (+ gravity; inv_mass and inv_inertia hold
// 1/m and 1/(2/5 m a^2)), then a kick of half a step.
inline void kick(FreeMotion& m, const ParticleStore& ps, std::size_t k, double half_dt_s,
                 Vec3 gravity_m_s2) {
  m.a = ps.inv_mass[k] * ps.force[k] + gravity_m_s2;
  m.alpha = ps.inv_inertia[k] * ps.torque[k];
  m.v += half_dt_s * m.a;
  m.w += half_dt_s * m.alpha;
}
// Step 1: a kick of half a step with the last accelerations, then the drift of x.
inline void kick_drift(FreeMotion& m, Vec3& x, double half_dt_s, double dt_s) {
  m.v += half_dt_s * m.a;
  m.w += half_dt_s * m.alpha;
  x += dt_s * m.v;
}
inline void prescribe(ParticleStore& ps, std::size_t k, double c, double s, double om) {
  if (ps.motion[k] == static_cast<std::uint8_t>(Motion::rotating)) {
    const Vec3 a = ps.anchor[k];
    ps.position[k] = {c * a.x - s * a.y, s * a.x + c * a.y, a.z};
    ps.velocity[k] = {-om * ps.position[k].y, om * ps.position[k].x, 0.0};
    ps.angular_velocity[k] = {0.0, 0.0, om};
  } else {
    ps.velocity[k] = Vec3{};
    ps.angular_velocity[k] = Vec3{};
  }
}
struct Predicted {
  Vec3 velocity;          // m/s
  Vec3 angular_velocity;  // rad/s
};
// Step 3 (a prescribed particle's velocities are its own).
inline Predicted predicted(const FreeMotion& m, double half_dt_s) {
  return {m.v + half_dt_s * m.a, m.w + half_dt_s * m.alpha};
}
inline Predicted predicted(const ParticleStore& ps, std::size_t k, double half_dt_s) {
  if (ps.motion[k] == static_cast<std::uint8_t>(Motion::free))
    return predicted(free_motion(ps, k), half_dt_s);
  return {ps.velocity[k], ps.angular_velocity[k]};
}
inline void predict(ParticleStore& ps, std::size_t k, double half_dt_s) {
  const Predicted p = predicted(ps, k, half_dt_s);
  ps.velocity_pred[k] = p.velocity;
  ps.angular_velocity_pred[k] = p.angular_velocity;
}

template <bool kKickFirst, class Visit>
bool advance_particles(ParticleStore& ps, double dt_s, double time_s, const Drive& drive,
                       double limit2_m2, PendingKick kick_first, Visit& visit) {
  const double half = 0.5 * dt_s;
  const double phi = drive.angle_rad(time_s), om = drive.rate_rad_s(time_s);
  const double c = std::cos(phi), s = std::sin(phi);
  bool moved = false;
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    Predicted pred;
    if (ps.motion[k] == static_cast<std::uint8_t>(Motion::free)) {
      FreeMotion m = free_motion(ps, k);  // (a and alpha: dead loads when kicked first)
      if constexpr (kKickFirst) kick(m, ps, k, kick_first.half_dt_s, kick_first.gravity_m_s2);
      kick_drift(m, ps.position[k], half, dt_s);
      store(ps, k, m);
      pred = predicted(m, half);
    } else {
      prescribe(ps, k, c, s, om);
      pred = {ps.velocity[k], ps.angular_velocity[k]};
    }
    moved |= norm2(ps.position[k] - ps.position_at_rebuild[k]) > limit2_m2;
    visit(k, pred);
  }
  return moved;
}
}  // namespace verlet

void prescribe_motion(ParticleStore& ps, double time_s, const Drive& drive);

// Steps 1-3 for every owned particle, to time time_s (the time after the step), after the
// pending final kick of the step before (kick_first; nullptr: none); returns whether any
// moved more than sqrt(limit2_m2) since the last rebuild. visit(k, predicted) runs after
// particle k is updated (to copy what the force pass needs while it is in cache): step 3's
// predicted velocities go to visit only, not into ps.velocity_pred (the force passes read
// them from the records visit writes; predict_velocities fills the arrays).
template <class Visit>
bool advance(ParticleStore& ps, double dt_s, double time_s, const Drive& drive, double limit2_m2,
             const PendingKick* kick_first, Visit&& visit) {
  if (kick_first != nullptr)
    return verlet::advance_particles<true>(ps, dt_s, time_s, drive, limit2_m2, *kick_first, visit);
  return verlet::advance_particles<false>(ps, dt_s, time_s, drive, limit2_m2, PendingKick{}, visit);
}

void predict_velocities(ParticleStore& ps, double dt_s);
// Accelerations from force/torque (+ gravity), stored in accel_prev; kicks v and w by dt/2.
// Uses ps.inv_mass and ps.inv_inertia (refresh_inverses()).
void final_kick(ParticleStore& ps, double dt_s, Vec3 gravity_m_s2);
// Accelerations at the initial state without a kick (first step of a run).
void initial_accelerations(ParticleStore& ps, Vec3 gravity_m_s2);

}  // namespace sbdem
