// The per-particle loops of the velocity Verlet step; see the header for the scheme.
#include "sbdem/integrate/verlet.hpp"

#include <cmath>

namespace sbdem {

namespace {
constexpr std::uint8_t kFree = static_cast<std::uint8_t>(Motion::free);
constexpr std::uint8_t kRotating = static_cast<std::uint8_t>(Motion::rotating);

Vec3 angular_acceleration(const ParticleStore& ps, std::size_t k) {
  const double inertia = 0.4 * ps.mass[k] * ps.radius[k] * ps.radius[k];
  return (1.0 / inertia) * ps.torque[k];
}
}  // namespace

void kick_drift(ParticleStore& ps, double dt_s) {
  const double half = 0.5 * dt_s;
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    if (ps.motion[k] != kFree) continue;
    ps.velocity[k] += half * ps.accel_prev[k];
    ps.angular_velocity[k] += half * ps.ang_accel_prev[k];
    ps.position[k] += dt_s * ps.velocity[k];
  }
}

void prescribe_motion(ParticleStore& ps, double time_s, const Drive& drive) {
  const double phi = drive.angle_rad(time_s);
  const double c = std::cos(phi), s = std::sin(phi);
  const double om = drive.omega_rad_s;
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    if (ps.motion[k] == kFree) continue;
    if (ps.motion[k] == kRotating) {
      const Vec3 a = ps.anchor[k];
      ps.position[k] = {c * a.x - s * a.y, s * a.x + c * a.y, a.z};
      ps.velocity[k] = {-om * ps.position[k].y, om * ps.position[k].x, 0.0};
      ps.angular_velocity[k] = {0.0, 0.0, om};
    } else {
      ps.velocity[k] = Vec3{};
      ps.angular_velocity[k] = Vec3{};
    }
  }
}

void predict_velocities(ParticleStore& ps, double dt_s) {
  const double half = 0.5 * dt_s;
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    if (ps.motion[k] == kFree) {
      ps.velocity_pred[k] = ps.velocity[k] + half * ps.accel_prev[k];
      ps.angular_velocity_pred[k] = ps.angular_velocity[k] + half * ps.ang_accel_prev[k];
    } else {
      ps.velocity_pred[k] = ps.velocity[k];
      ps.angular_velocity_pred[k] = ps.angular_velocity[k];
    }
  }
}

void final_kick(ParticleStore& ps, double dt_s, Vec3 gravity_m_s2) {
  const double half = 0.5 * dt_s;
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    if (ps.motion[k] != kFree) continue;
    // inv_mass and inv_inertia hold the reciprocals angular_acceleration() computes
    const Vec3 a = ps.inv_mass[k] * ps.force[k] + gravity_m_s2;
    const Vec3 alpha = ps.inv_inertia[k] * ps.torque[k];
    ps.velocity[k] += half * a;
    ps.angular_velocity[k] += half * alpha;
    ps.accel_prev[k] = a;
    ps.ang_accel_prev[k] = alpha;
  }
}

void initial_accelerations(ParticleStore& ps, Vec3 gravity_m_s2) {
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    if (ps.motion[k] != kFree) {
      ps.accel_prev[k] = ps.ang_accel_prev[k] = Vec3{};
      continue;
    }
    ps.accel_prev[k] = (1.0 / ps.mass[k]) * ps.force[k] + gravity_m_s2;
    ps.ang_accel_prev[k] = angular_acceleration(ps, k);
  }
}

}  // namespace sbdem
