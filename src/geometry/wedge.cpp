// Rotation by the wedge angle, snapped to exact values at multiples of 90 degrees.
#include "sbdem/geometry/wedge.hpp"

#include <numbers>

namespace sbdem {

namespace {
// cos and sin of a multiple of 90 degrees exactly, otherwise from libm.
void exact_cos_sin(double degrees, double& c, double& s) {
  const double quarters = degrees / 90.0;
  if (quarters == std::floor(quarters)) {
    const int q = static_cast<int>(quarters) % 4;
    const double cs[4] = {1.0, 0.0, -1.0, 0.0};
    const double sn[4] = {0.0, 1.0, 0.0, -1.0};
    c = cs[q];
    s = sn[q];
    return;
  }
  const double rad = degrees * std::numbers::pi / 180.0;
  c = std::cos(rad);
  s = std::sin(rad);
}
}  // namespace

WedgeTransform::WedgeTransform(double sector_degrees)
    : has_seam_(sector_degrees < 360.0), sector_rad_(sector_degrees * std::numbers::pi / 180.0) {
  if (has_seam_) exact_cos_sin(sector_degrees, cos_, sin_);
}

int WedgeTransform::wrap_image(Vec3 x) const {
  if (!has_seam_) return 0;
  const double two_pi = 2.0 * std::numbers::pi;
  double theta = azimuth(x);
  if (theta < 0.0) theta += two_pi;
  if (theta < sector_rad_) return 0;
  // Outside the wedge: closer to its end (leave through Theta) or to its start (through 0)?
  return (theta - sector_rad_ < 0.5 * (two_pi - sector_rad_)) ? -1 : +1;
}

}  // namespace sbdem
