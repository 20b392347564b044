// Velocity Verlet for translation and rotation of free spheres (I = 2/5 m a^2), with a
// velocity predictor for the dashpots:
//   1. v += dt/2 a(t);  w += dt/2 alpha(t);  x += dt v            (kick_drift)
//   2. prescribed particles are put where their motion says at t+dt (prescribe_motion)
//   3. v_pred = v + dt/2 a(t) ~ v(t+dt) + O(dt^2)                   (predict)
//   4. forces at t+dt with dashpots on v_pred, springs advanced with the half-step v
//   5. v += dt/2 a(t+dt);  w += dt/2 alpha(t+dt)                     (final_kick)
// With no damping this is the symplectic scheme; the predictor keeps the damped scheme
// second order instead of the first order of a half-step-lagged dashpot.
#pragma once
#include "sbdem/core/vec3.hpp"
#include "sbdem/particles/particle_store.hpp"

namespace sbdem {

// Prescribed rigid rotation about z of the particles whose motion is Motion::rotating.
struct Drive {
  double omega_rad_s = 0.0;  // rotation rate of the moving part
  double start_time_s = 0.0; // time at which the rotation angle was 0 (anchor positions)
  double angle_rad(double t) const { return omega_rad_s * (t - start_time_s); }
};

void kick_drift(ParticleStore& ps, double dt_s);
void prescribe_motion(ParticleStore& ps, double time_s, const Drive& drive);
void predict_velocities(ParticleStore& ps, double dt_s);
// Accelerations from force/torque (+ gravity), stored in accel_prev; kicks v and w by dt/2.
void final_kick(ParticleStore& ps, double dt_s, Vec3 gravity_m_s2);
// Accelerations at the initial state without a kick (first step of a run).
void initial_accelerations(ParticleStore& ps, Vec3 gravity_m_s2);

}  // namespace sbdem
