// Imported packings: the file's atoms checked against the scene (see the header). The
// checks are one pass over the atoms; messages give the file's own atom id.
#include "sbdem/app/packing_import.hpp"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <sstream>

#include "sbdem/app/guards.hpp"
#include "sbdem/core/text.hpp"

namespace sbdem {

namespace {

void check_density(const Scene& s, const ImportedPacking& pk, const std::string& key) {
  const double rho = s.material.density_kg_m3;
  if (std::abs(pk.density_kg_m3 - rho) > 1e-9 * rho)
    throw InputError(s.source_path + ": " + key + ": the file's particles have density " +
                     g6(pk.density_kg_m3) + " kg/m^3, the scene's material.density is " + g6(rho) +
                     " (set material.density = " + g6(pk.density_kg_m3) + ")");
}

// The largest wall overlap a starting packing may have: the overlap guard's stop limit.
double overlap_limit(const Scene& s) {
  return GuardLimits{}.overlap_stop_fraction * 2.0 * s.particles.radius_mean_m;
}

void check_walls(const Scene& s, const ParticleStore& ps) {
  const double limit = overlap_limit(s);
  for (std::size_t k = 0; k < ps.size(); ++k)
    for (std::size_t w = 0; w < s.walls.size(); ++w) {
      const double gap = wall_gap(s.walls[w], ps.position[k]), a = ps.radius[k];
      if (gap >= 0.0 && a - gap <= limit) continue;
      throw InputError(s.source_path + ": particles.file: atom " + std::to_string(k + 1) +
                       " (in id order) " +
                       (gap < 0.0 ? "lies behind walls[" + std::to_string(w) + "]"
                                  : "overlaps walls[" + std::to_string(w) + "] by " + g6(a - gap) +
                                        " m, above the overlap limit " + g6(limit) + " m") +
                       " (distance " + g6(gap) + " m, radius " + g6(a) +
                       " m): the walls must be those of the cell the packing was made in");
    }
}

}  // namespace

bool is_hdf5_file(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return false;
  unsigned char sig[8] = {};
  const std::size_t n = std::fread(sig, 1, sizeof sig, f);
  std::fclose(f);
  static const unsigned char hdf5[8] = {0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};
  return n == 8 && std::equal(sig, sig + 8, hdf5);
}

void load_particle_file(Scene& s) {
  if (s.kind != SceneKind::particles || s.particles.file.empty()) return;
  ImportedPacking pk;
  try {
    pk = read_lammps_data(s.particles.file);
  } catch (const InputError& e) {
    throw InputError(s.source_path + ": particles.file: " + e.what());
  }
  check_density(s, pk, "particles.file");
  check_walls(s, pk.particles);
  const ParticleStore& ps = pk.particles;
  double excess = 0.0;
  for (std::size_t k = 0; k < ps.size(); ++k) {
    s.particles.list.push_back(
        {ps.position[k], ps.velocity[k], ps.angular_velocity[k], ps.radius[k], false});
    excess += ps.radius[k] - ps.radius[0];
  }
  if (!s.particles.radius_mean_given)
    s.particles.radius_mean_m = ps.radius[0] + excess / static_cast<double>(ps.size());
}

void check_packing_fits_cell(const Scene& s, const DerivedParameters& d,
                             const ImportedPacking& pk) {
  const std::string key = s.source_path + ": preparation.packing: " + s.preparation.packing + ": ";
  check_density(s, pk, "preparation.packing");
  const GeometrySpec& g = s.geometry;
  const double tol = 1e-2, limit = overlap_limit(s);  // data files round radii
  const double wedge = g.sector_degrees * std::numbers::pi / 180.0;
  const ParticleStore& ps = pk.particles;
  for (std::size_t k = 0; k < ps.size(); ++k) {
    const Vec3 x = ps.position[k];
    const double a = ps.radius[k], r = std::hypot(x.x, x.y);
    double theta = std::atan2(x.y, x.x);
    if (theta < 0.0) theta += 2.0 * std::numbers::pi;
    std::string why;
    if (a < d.radius_min_m * (1.0 - tol) || a > d.radius_max_m * (1.0 + tol))
      why = "its radius " + g6(a) + " m is outside the scene's radii [" + g6(d.radius_min_m) +
            ", " + g6(d.radius_max_m) + "] m by more than 1 % (particles.radius_mean, " +
            "particles.radius_ratio: set them to the packing's)";
    else if (r - a < g.r_inner_m - limit || r + a > g.r_outer_m + limit || x.z - a < -limit)
      why = "it lies outside the cell (r = " + g6(r) + " m, z = " + g6(x.z) + " m, radius " +
            g6(a) + " m; geometry.r_inner = " + g6(g.r_inner_m) + ", r_outer = " + g6(g.r_outer_m) +
            ", bottom z = 0)";
    else if (g.sector_degrees < 360.0 && theta >= wedge)
      why = "it lies outside the wedge (theta = " + g6(theta * 180.0 / std::numbers::pi) +
            " degrees, geometry.sector_degrees = " + g6(g.sector_degrees) + ")";
    if (!why.empty())
      throw InputError(key + "atom " + std::to_string(k + 1) + " (in id order): " + why +
                       ": a packing fits only the cell it was made in");
  }
}

}  // namespace sbdem
