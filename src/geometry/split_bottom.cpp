// Split-bottom cell: walls, lattice fill and glued shells (see the header).
#include "sbdem/geometry/split_bottom.hpp"

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "sbdem/particles/sphere.hpp"

namespace sbdem {

std::vector<Wall> split_bottom_walls(const GeometrySpec& g, double omega_rad_s) {
  return {CylinderWall{g.r_inner_m, false, 0.0}, CylinderWall{g.r_outer_m, true, omega_rad_s},
          SplitBottomWall{0.0, g.r_split_m, omega_rad_s}};
}

double hashed_uniform(std::uint64_t seed, std::int64_t id, std::uint64_t stream) {
  std::uint64_t z = seed * 0x9E3779B97F4A7C15ull +
                    static_cast<std::uint64_t>(id) * 0xBF58476D1CE4E5B9ull +
                    stream * 0x94D049BB133111EBull;
  for (int round = 0; round < 2; ++round) {
    z += 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
  }
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

std::int64_t split_bottom_count(const Scene& s, double a_min, double a_max) {
  if (s.particles.count) return *s.particles.count;
  return static_cast<std::int64_t>(std::llround(split_bottom_count_estimate(s, a_min, a_max)));
}

double split_bottom_count_estimate(const Scene& s, double a_min, double a_max) {
  if (s.particles.count) return static_cast<double>(*s.particles.count);
  const GeometrySpec& g = s.geometry;
  const double wedge = g.sector_degrees * std::numbers::pi / 180.0;
  const double volume =
      0.5 * wedge * (g.r_outer_m * g.r_outer_m - g.r_inner_m * g.r_inner_m) * g.fill_height_m;
  // Mean sphere volume for radii uniform in [a_min, a_max]: <a^3> = (a_max^4 - a_min^4) / (4 (a_max
  // - a_min)).
  const double mean_a3 = a_max > a_min
                             ? (std::pow(a_max, 4) - std::pow(a_min, 4)) / (4.0 * (a_max - a_min))
                             : a_min * a_min * a_min;
  const double particle_volume = 4.0 / 3.0 * std::numbers::pi * mean_a3;
  return s.preparation.fill_fraction * volume / particle_volume;
}

namespace {
// The lattice of the fill: rings of spacing 2.1 a_max from r_inner + 1.05 a_max outwards,
// each ring with a whole number of sites over the wedge.
struct FillLattice {
  double wedge, spacing, margin;
  FillLattice(const GeometrySpec& g, double a_max)
      : wedge(g.sector_degrees * std::numbers::pi / 180.0),
        spacing(2.1 * a_max),
        margin(1.05 * a_max) {}
  long sites(double r) const {  // (clamped: a cast of a huge double to long is undefined)
    const double n = std::floor(wedge * r / (1.02 * spacing));
    return n < 1e15 ? static_cast<long>(n) : 1000000000000000L;
  }
};
}  // namespace

FillPlan fill_plan(const Scene& s, double a_min, double a_max) {
  const GeometrySpec& g = s.geometry;
  const FillLattice lat(g, a_max);
  FillPlan p;
  const double r0 = g.r_inner_m + lat.margin, r1 = g.r_outer_m - lat.margin;
  const double rings = std::floor((r1 - r0) / lat.spacing) + 1.0;
  if (!(rings <= 1e6)) {  // an absurd cell (check_memory refuses it): the sites in bulk
    p.sites_per_layer = 1e300;
  } else {
    for (double r = r0; r <= r1; r += lat.spacing)
      p.sites_per_layer += static_cast<double>(lat.sites(r));
  }
  p.count = split_bottom_count_estimate(s, a_min, a_max);
  if (p.sites_per_layer > 0) {
    p.layers = std::ceil(p.count / p.sites_per_layer);
    p.top_m = lat.margin + (p.layers - 1.0) * lat.spacing + a_max;
  }
  return p;
}

ParticleStore fill_split_bottom(const Scene& s, double a_min, double a_max, std::int64_t count,
                                const std::function<bool()>& stop) {
  const GeometrySpec& g = s.geometry;
  const FillLattice lat(g, a_max);
  const double jitter = 0.02 * a_max;
  ParticleStore ps;
  std::int64_t id = 0;
  for (int layer = 0; id < count; ++layer) {
    if (stop()) return ps;
    const std::int64_t before = id;
    const double z = lat.margin + layer * lat.spacing;
    for (double r = g.r_inner_m + lat.margin; r <= g.r_outer_m - lat.margin && id < count;
         r += lat.spacing) {
      const long sites = lat.sites(r);
      for (long k = 0; k < sites && id < count; ++k, ++id) {
        const double theta = (k + 0.5) * lat.wedge / static_cast<double>(sites);
        const double radius = a_min + (a_max - a_min) * hashed_uniform(s.seed, id, 1);
        const Vec3 x{r * std::cos(theta) + jitter * (2.0 * hashed_uniform(s.seed, id, 2) - 1.0),
                     r * std::sin(theta) + jitter * (2.0 * hashed_uniform(s.seed, id, 3) - 1.0),
                     z + jitter * (2.0 * hashed_uniform(s.seed, id, 4) - 1.0)};
        ps.push_back(id, x, {}, {}, radius, sphere_mass(radius, s.material.density_kg_m3),
                     Motion::free);
      }
    }
    if (id == before)  // check_cell_fits refuses such a cell; never loop on it
      throw std::runtime_error(
          "the fill lattice of the wedge holds no particle (geometry.sector_degrees)");
  }
  return ps;
}

GlueCounts glue_wall_shells(ParticleStore& ps, const GeometrySpec& g, double shell_m) {
  GlueCounts c;
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    const Vec3 x = ps.position[k];
    const double r = std::sqrt(x.x * x.x + x.y * x.y);
    Motion m = Motion::free;
    if (r - g.r_inner_m < shell_m)
      m = Motion::fixed, ++c.inner;
    else if (g.r_outer_m - r < shell_m)
      m = Motion::rotating, ++c.outer;
    else if (x.z < shell_m && std::fabs(r - g.r_split_m) < shell_m)
      m = Motion::free;  // split gap
    else if (x.z < shell_m && r < g.r_split_m)
      m = Motion::fixed, ++c.bottom_static;
    else if (x.z < shell_m)
      m = Motion::rotating, ++c.bottom_rotating;
    if (m == Motion::free) continue;
    ps.motion[k] = static_cast<std::uint8_t>(m);
    ps.anchor[k] = x;  // prescribed motion starts from here (a re-settle moves no glued particle)
    ps.velocity[k] = ps.angular_velocity[k] = Vec3{};
    ps.accel_prev[k] = ps.ang_accel_prev[k] = Vec3{};
  }
  return c;
}

}  // namespace sbdem
