// Text descriptions of walls for messages and run summaries.
#include "sbdem/geometry/walls.hpp"

#include <sstream>

namespace sbdem {

namespace {
struct Describe {
  std::string operator()(const PlaneWall& w) const {
    std::ostringstream s;
    s << "plane through (" << w.point_m.x << ", " << w.point_m.y << ", " << w.point_m.z
      << ") m, normal (" << w.normal.x << ", " << w.normal.y << ", " << w.normal.z << ")";
    return s.str();
  }
  std::string operator()(const CylinderWall& w) const {
    std::ostringstream s;
    s << (w.particles_inside ? "outer" : "inner") << " cylinder r = " << w.radius_m
      << " m, omega = " << w.omega_rad_s << " rad/s";
    return s.str();
  }
  std::string operator()(const SplitBottomWall& w) const {
    std::ostringstream s;
    s << "split bottom z = " << w.z0_m << " m, split at r = " << w.r_split_m
      << " m, outer part omega = " << w.omega_rad_s << " rad/s";
    return s.str();
  }
};
}  // namespace

std::string describe(const Wall& wall) {
  return std::visit(Describe{}, wall);
}

}  // namespace sbdem
