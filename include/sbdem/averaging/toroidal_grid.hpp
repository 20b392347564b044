// The (r, z) grid of the toroidal averages: bins are toroidal sectors of the wedge
// 0 <= theta < Theta, uniform in r and in z, of volume V = (Theta/2)(r_out^2 - r_in^2) dz.
// Bin (i, k) (radial index i, vertical index k) has the flat index i * nz + k, the row-major
// order of the (nr, nz) arrays in fields.h5.
#pragma once
#include <cmath>

#include "sbdem/core/vec3.hpp"

namespace sbdem {

struct ToroidalGrid {
  double r_min_m = 0.0, r_max_m = 0.0;  // radial extent
  double z_min_m = 0.0, z_max_m = 0.0;  // vertical extent
  int nr = 1, nz = 1;                   // bins along r and z
  double wedge_rad = 0.0;               // Theta, the wedge angle

  // Bins of about dr x dz covering [r_min, r_max) x [z_min, z_max) exactly (at least one each).
  static ToroidalGrid from_spacing(double r_min_m, double r_max_m, double z_min_m, double z_max_m,
                                   double dr_m, double dz_m, double wedge_rad);

  int n_bins() const { return nr * nz; }
  double dr() const { return (r_max_m - r_min_m) / nr; }
  double dz() const { return (z_max_m - z_min_m) / nz; }
  double r_edge(int i) const { return i == nr ? r_max_m : r_min_m + i * dr(); }
  double z_edge(int k) const { return k == nz ? z_max_m : z_min_m + k * dz(); }
  double r_centre(int i) const { return 0.5 * (r_edge(i) + r_edge(i + 1)); }
  double z_centre(int k) const { return 0.5 * (z_edge(k) + z_edge(k + 1)); }
  // m^3, volume of the bins of radial index i.
  double volume(int i) const {
    const double a = r_edge(i), b = r_edge(i + 1);
    return 0.5 * wedge_rad * (b * b - a * a) * dz();
  }

  // Flat bin index of a point, or -1 outside the grid. With clamp, a point outside is put
  // into the nearest edge bin instead.
  int bin_of(Vec3 x, bool clamp) const {
    const double r = std::sqrt(x.x * x.x + x.y * x.y);
    int i = static_cast<int>(std::floor((r - r_min_m) / dr()));
    int k = static_cast<int>(std::floor((x.z - z_min_m) / dz()));
    if (clamp) {
      i = i < 0 ? 0 : (i >= nr ? nr - 1 : i);
      k = k < 0 ? 0 : (k >= nz ? nz - 1 : k);
    } else if (i < 0 || i >= nr || k < 0 || k >= nz) {
      return -1;
    }
    return i * nz + k;
  }
};

// Local cylindrical basis at a point (on the axis: e_r = x, e_theta = y).
struct CylindricalBasis {
  Vec3 e_r, e_t;  // e_z is (0, 0, 1)
  explicit CylindricalBasis(Vec3 x) {
    const double r = std::sqrt(x.x * x.x + x.y * x.y);
    e_r = r > 0.0 ? Vec3{x.x / r, x.y / r, 0.0} : Vec3{1.0, 0.0, 0.0};
    e_t = {-e_r.y, e_r.x, 0.0};
  }
  // Components (r, theta, z) of a Cartesian vector.
  Vec3 components(Vec3 v) const { return {dot(v, e_r), dot(v, e_t), v.z}; }
};

}  // namespace sbdem
