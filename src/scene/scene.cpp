// Geometry of the scene's own entries (a wall as the scene file gives it).
#include "sbdem/scene/scene.hpp"

#include <cmath>

namespace sbdem {

double wall_gap(const WallEntry& w, Vec3 x) {
  if (w.kind != WallEntry::Kind::cylinder) return dot(x - w.point_m, w.normal);
  const double r = std::hypot(x.x, x.y);
  return w.side == WallEntry::Side::inside ? w.radius_m - r : r - w.radius_m;
}

}  // namespace sbdem
