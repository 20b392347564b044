// Smooth walls: a plane, a cylinder about the z axis (particles inside or outside it), and
// the split bottom (the plane z = z0 whose part r > r_split rotates about z). Each wall type
// answers two questions used by the one contact kernel: where a sphere touches it
// (gap from the centre to the surface and the unit normal pointing to the particle side)
// and the wall's velocity at a point (rotating parts move with Omega z x r).
// Walls are a std::variant; the type is resolved once per wall per step, not per contact.
#pragma once
#include <cmath>
#include <string>
#include <variant>
#include <vector>

#include "sbdem/core/vec3.hpp"

namespace sbdem {

struct WallHit {
  double gap_m;  // distance from the sphere centre to the wall surface (negative: behind it)
  Vec3 normal;   // unit, from the wall towards the particle
};

struct PlaneWall {
  Vec3 point_m;       // any point of the plane
  Vec3 normal;        // unit, points into the particle side
  Vec3 velocity_m_s;  // rigid translation velocity of the wall (the plane itself stays put)
  WallHit hit(Vec3 x) const { return {dot(x - point_m, normal), normal}; }
  Vec3 velocity_at(Vec3) const { return velocity_m_s; }
  Vec3 angular_velocity_at(Vec3) const { return {}; }  // rad/s (rolling resistance reads it)
};

struct CylinderWall {
  double radius_m;           // cylinder radius about the z axis
  bool particles_inside;     // true: outer wall (particles at r < R); false: inner wall
  double omega_rad_s = 0.0;  // rotation rate about +z
  WallHit hit(Vec3 x) const {
    const double r = std::sqrt(x.x * x.x + x.y * x.y);
    const Vec3 e_r = r > 0.0 ? Vec3{x.x / r, x.y / r, 0.0} : Vec3{1.0, 0.0, 0.0};
    if (particles_inside) return {radius_m - r, -e_r};
    return {r - radius_m, e_r};
  }
  Vec3 velocity_at(Vec3 p) const { return {-omega_rad_s * p.y, omega_rad_s * p.x, 0.0}; }
  Vec3 angular_velocity_at(Vec3) const { return {0.0, 0.0, omega_rad_s}; }
};

struct SplitBottomWall {
  double z0_m = 0.0;         // height of the bottom plane
  double r_split_m;          // r > r_split rotates with omega, r < r_split is static
  double omega_rad_s = 0.0;  // rotation rate of the outer part about +z
  WallHit hit(Vec3 x) const { return {x.z - z0_m, {0.0, 0.0, 1.0}}; }
  Vec3 velocity_at(Vec3 p) const {
    if (p.x * p.x + p.y * p.y <= r_split_m * r_split_m) return {};
    return {-omega_rad_s * p.y, omega_rad_s * p.x, 0.0};
  }
  Vec3 angular_velocity_at(Vec3 p) const {
    if (p.x * p.x + p.y * p.y <= r_split_m * r_split_m) return {};
    return {0.0, 0.0, omega_rad_s};
  }
};

using Wall = std::variant<PlaneWall, CylinderWall, SplitBottomWall>;

// Whether any point of the wall moves (the contact pass is specialised on it: a static wall
// has no velocity to evaluate and does no work).
inline bool moves(const PlaneWall& w) {
  return !(w.velocity_m_s == Vec3{});
}
inline bool moves(const CylinderWall& w) {
  return w.omega_rad_s != 0.0;
}
inline bool moves(const SplitBottomWall& w) {
  return w.omega_rad_s != 0.0;
}
inline bool moves(const Wall& w) {
  return std::visit([](const auto& wl) { return moves(wl); }, w);
}

// Whether the wall at a point belongs to the split-bottom cell's rotating part (the outer
// cylinder, particles inside it, and the bottom beyond r_split), whatever it turns at now:
// the observables' torque on the rotating part against the static one.
inline bool rotating_part(const PlaneWall&, Vec3) {
  return false;
}
inline bool rotating_part(const CylinderWall& w, Vec3) {
  return w.particles_inside;
}
inline bool rotating_part(const SplitBottomWall& w, Vec3 p) {
  return p.x * p.x + p.y * p.y > w.r_split_m * w.r_split_m;
}

// A short human-readable description of a wall, for messages and run.json.
std::string describe(const Wall& wall);

}  // namespace sbdem
