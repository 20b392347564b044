// The periodic wedge 0 <= theta < Theta: the one place where periodic images are made.
// An image k is the rotation about z by k * Theta. It maps positions, velocities, angular
// velocities and tangential springs together (all are vectors rotating about z), so a
// particle leaving through theta = Theta re-enters at theta = 0 with everything rotated by
// -Theta. For Theta a multiple of 90 degrees the rotation matrix is exact (0 and +-1).
#pragma once
#include <cmath>

#include "sbdem/core/vec3.hpp"

namespace sbdem {

class WedgeTransform {
 public:
  WedgeTransform() = default;
  // sector_degrees in (0, 360]; 360 means a full ring (no seam, images are the identity).
  explicit WedgeTransform(double sector_degrees);

  bool has_seam() const { return has_seam_; }
  double sector_rad() const { return sector_rad_; }
  // Rotate v by k * Theta about z; k in {-1, 0, +1}.
  Vec3 apply(int k, Vec3 v) const {
    if (k == 0) return v;
    const double s = k > 0 ? sin_ : -sin_;
    return {cos_ * v.x - s * v.y, s * v.x + cos_ * v.y, v.z};
  }
  // Azimuth of a position in [-pi, pi).
  static double azimuth(Vec3 x) { return std::atan2(x.y, x.x); }
  // Image index that brings x back into [0, Theta): -1 if theta >= Theta, +1 if theta < 0.
  int wrap_image(Vec3 x) const;

 private:
  bool has_seam_ = false;
  double sector_rad_ = 0.0;
  double cos_ = 1.0, sin_ = 0.0;
};

}  // namespace sbdem
