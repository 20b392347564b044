// The per-particle loops of the velocity Verlet step; see the header for the scheme.
#include "sbdem/integrate/verlet.hpp"

#include <cmath>

namespace sbdem {

namespace {
constexpr std::uint8_t kFree = static_cast<std::uint8_t>(Motion::free);

Vec3 angular_acceleration(const ParticleStore& ps, std::size_t k) {
  const double inertia = 0.4 * ps.mass[k] * ps.radius[k] * ps.radius[k];
  return (1.0 / inertia) * ps.torque[k];
}
}  // namespace

void prescribe_motion(ParticleStore& ps, double time_s, const Drive& drive) {
  const double phi = drive.angle_rad(time_s);
  const double c = std::cos(phi), s = std::sin(phi);
  for (std::size_t k = 0; k < ps.n_owned; ++k)
    if (ps.motion[k] != kFree) verlet::prescribe(ps, k, c, s, drive.rate_rad_s(time_s));
}

void predict_velocities(ParticleStore& ps, double dt_s) {
  const double half = 0.5 * dt_s;
  for (std::size_t k = 0; k < ps.n_owned; ++k) verlet::predict(ps, k, half);
}

void final_kick(ParticleStore& ps, double dt_s, Vec3 gravity_m_s2) {
  const double half = 0.5 * dt_s;
  for (std::size_t k = 0; k < ps.n_owned; ++k)
    if (ps.motion[k] == kFree) {
      verlet::FreeMotion m = verlet::free_motion(ps, k);
      verlet::kick(m, ps, k, half, gravity_m_s2);
      verlet::store(ps, k, m);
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
