// The checks of a scene that a key's own range cannot say (see scene/checks.hpp and
// section_checks.hpp): first the rules between the keys of one section, then those between
// sections. Initial overlaps of a particle list are found on a cell grid of edge >= the
// largest diameter, so a list of thousands of particles is checked in linear time.
#include "sbdem/scene/checks.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <unordered_map>

#include "sbdem/core/error.hpp"
#include "sbdem/core/text.hpp"
#include "section_checks.hpp"

namespace sbdem {

// ---------------------------------------------------------------- a section's check

bool SectionCheck::has(std::string_view key) const {
  return std::find(given.begin(), given.end(), key) != given.end();
}

void SectionCheck::fail(std::string_view key, const std::string& reason) const {
  fail_keys(path + "." + std::string(key), reason);
}

void SectionCheck::fail_keys(const std::string& keys, const std::string& reason) const {
  throw InputError(file + ": " + keys + ": " + reason);
}

void check_material(Scene& s, const SectionCheck& c) {
  const MaterialSpec& m = s.material;
  if (m.friction > 0.0 && !(m.tangential_stiffness_ratio > 0.0))
    c.fail("tangential_stiffness_ratio", "must be positive when material.friction > 0 (got " +
                                             shortest(m.tangential_stiffness_ratio) +
                                             ", friction " + shortest(m.friction) + ")");
}

void check_time(Scene& s, const SectionCheck& c) {
  const TimeSpec& t = s.time;
  if (t.rotation_degrees && t.spinup_degrees > *t.rotation_degrees)
    c.fail("spinup_degrees", "the spin-up (" + shortest(t.spinup_degrees) +
                                 " degrees) must not be longer than time.rotation_degrees (" +
                                 shortest(*t.rotation_degrees) + ")");
}

void check_geometry(Scene& s, const SectionCheck& c) {
  const GeometrySpec& g = s.geometry;
  const auto order = [&](const std::string& a, double va, const std::string& b, double vb) {
    if (!(va < vb))
      c.fail_keys("geometry." + a + ", geometry." + b,
                  "must satisfy 0 < r_inner < r_split < r_outer (got " + a + " = " + shortest(va) +
                      ", " + b + " = " + shortest(vb) + ")");
  };
  order("r_inner", g.r_inner_m, "r_split", g.r_split_m);
  order("r_split", g.r_split_m, "r_outer", g.r_outer_m);
}

void check_particles(Scene& s, const SectionCheck& c) {
  s.particles.radius_mean_given = c.has("radius_mean");
}

// A plane's unit normal, scaled first so that tiny or huge components do not under/overflow.
void check_wall(Scene& s, const SectionCheck& c) {
  WallEntry& w = s.walls[c.entry];
  if (w.kind != WallEntry::Kind::plane) return;
  Vec3 n = w.normal_given;
  const double scale = std::max({std::abs(n.x), std::abs(n.y), std::abs(n.z)});
  if (!(scale > 0.0)) c.fail("normal", "must be non-zero (got [0, 0, 0])");
  n = Vec3{n.x / scale, n.y / scale, n.z / scale};
  const double len = norm(n);
  w.normal = Vec3{n.x / len, n.y / len, n.z / len};
}

void check_averaging(Scene& s, const SectionCheck& c) {
  s.averaging.enabled = c.present;
}

// ---------------------------------------------------------------- the whole scene

namespace {

[[noreturn]] void refuse(const std::string& file, const std::string& key,
                         const std::string& reason) {
  throw InputError(file + ": " + key + ": " + reason);
}

std::string entry(std::size_t i) {
  return "particles.list[" + std::to_string(i) + "]";
}

// Cells of edge >= the largest diameter (and at most 2^20 per axis), so an overlapping pair
// lies in the same or in adjacent cells.
struct CellGrid {
  Vec3 lo;
  double h = 1.0;
  std::array<std::int64_t, 3> cell(Vec3 p) const {
    const auto idx = [&](double x, double l) {
      const double q = (x - l) / h;
      return std::isfinite(q) ? static_cast<std::int64_t>(q) : std::int64_t{0};
    };
    return {idx(p.x, lo.x), idx(p.y, lo.y), idx(p.z, lo.z)};
  }
  static std::uint64_t key(std::int64_t i, std::int64_t j, std::int64_t k) {  // i, j, k >= -1
    return static_cast<std::uint64_t>(i + 1) | (static_cast<std::uint64_t>(j + 1) << 21) |
           (static_cast<std::uint64_t>(k + 1) << 42);
  }
};

CellGrid make_grid(const std::vector<ParticleEntry>& list) {
  Vec3 lo = list[0].position_m, hi = lo;
  double a_max = 0.0;
  for (const auto& p : list) {
    lo = {std::min(lo.x, p.position_m.x), std::min(lo.y, p.position_m.y),
          std::min(lo.z, p.position_m.z)};
    hi = {std::max(hi.x, p.position_m.x), std::max(hi.y, p.position_m.y),
          std::max(hi.z, p.position_m.z)};
    a_max = std::max(a_max, p.radius_m);
  }
  const double extent = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});
  return CellGrid{lo, std::max(2.0 * a_max, extent / 1048576.0)};
}

[[noreturn]] void report_overlap(const std::string& file, const std::vector<ParticleEntry>& list,
                                 std::size_t i, std::size_t j) {
  const double dist = norm(list[j].position_m - list[i].position_m);
  const double sum = list[i].radius_m + list[j].radius_m;
  refuse(file, entry(j),
         "overlaps " + entry(i) + " by " + shortest(sum - dist) + " m (centre distance " +
             shortest(dist) + " m, radii " + shortest(list[i].radius_m) + " m + " +
             shortest(list[j].radius_m) + " m)");
}

// Reports the pair (i, j), i < j, with the lowest j and then the lowest i.
void check_overlaps(const std::string& file, const std::vector<ParticleEntry>& list) {
  const CellGrid grid = make_grid(list);
  std::unordered_map<std::uint64_t, std::vector<std::size_t>> cells;
  for (std::size_t j = 0; j < list.size(); ++j) {
    const auto cj = grid.cell(list[j].position_m);
    std::size_t first = list.size();
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells.find(CellGrid::key(cj[0] + dx, cj[1] + dy, cj[2] + dz));
          if (it == cells.end()) continue;
          for (const std::size_t i : it->second) {
            const double sum = list[i].radius_m + list[j].radius_m;
            if (norm2(list[j].position_m - list[i].position_m) < sum * sum)
              first = std::min(first, i);
          }
        }
    if (first < list.size()) report_overlap(file, list, first, j);
    cells[CellGrid::key(cj[0], cj[1], cj[2])].push_back(j);
  }
}

void check_wall_clearance(const std::string& file, const std::vector<ParticleEntry>& list,
                          const std::vector<WallEntry>& walls) {
  for (std::size_t i = 0; i < list.size(); ++i)
    for (std::size_t w = 0; w < walls.size(); ++w) {
      const double d = wall_gap(walls[w], list[i].position_m);
      const double a = list[i].radius_m;
      const std::string wall = "walls[" + std::to_string(w) + "]";
      if (d < 0.0)
        refuse(file, entry(i),
               "lies behind " + wall + " (signed distance " + shortest(d) +
                   " m from the wall, radius " + shortest(a) + " m)");
      if (d < a)
        refuse(file, entry(i),
               "overlaps " + wall + " by " + shortest(a - d) + " m (distance " + shortest(d) +
                   " m from the wall, radius " + shortest(a) + " m)");
    }
}

void check_particles_kind(const std::string& file, Scene& s) {
  const auto& list = s.particles.list;
  if (!s.particles.file.empty()) {
    if (!list.empty())
      refuse(file, "particles.file, particles.list",
             "give the particles either as a list or as a file, not both");
    return;  // read and checked with the file (app/packing_import.cpp)
  }
  if (list.empty())
    refuse(file, "particles.list",
           "kind \"particles\" needs at least one particle ([[particles.list]] or "
           "particles.file)");
  if (!s.particles.radius_mean_given) {
    double excess = 0.0;  // about the first radius, so equal radii give that radius exactly
    for (const auto& p : list) excess += p.radius_m - list[0].radius_m;
    s.particles.radius_mean_m = list[0].radius_m + excess / static_cast<double>(list.size());
  }
  check_overlaps(file, list);
  check_wall_clearance(file, list, s.walls);
}

void check_split_bottom(const std::string& file, Scene& s) {
  const Vec3 g = s.gravity_m_s2;
  if ((g.x != 0.0 || g.y != 0.0) && s.geometry.sector_degrees < 360.0)
    refuse(file, "gravity.g",
           shortest(g) + " has a horizontal part, which a periodic wedge of " +
               shortest(s.geometry.sector_degrees) +
               " degrees cannot hold: its images are rotations about z, under which sideways "
               "gravity is not the same (a particle through the seam would fall another way); "
               "give the magnitude along -z, or geometry.sector_degrees = 360 (the whole ring, "
               "whose toroidal averages then mix directions)");
  const double ratio = s.geometry.fill_height_m / s.geometry.r_split_m;
  if (ratio >= 0.5)
    s.warnings.push_back(
        file + ": geometry.fill_height: fill_height / r_split = " + shortest(ratio) +
        " >= 0.5; the shear band may reach the inner cylinder (keep it below 0.5)");
}

}  // namespace

void check_scene(Scene& s, const std::string& file) {
  if (s.kind == SceneKind::particles)
    check_particles_kind(file, s);
  else
    check_split_bottom(file, s);
  const double bin = 4.0 * s.particles.radius_mean_m;  // about two mean diameters (SPEC 4)
  if (s.averaging.enabled && s.averaging.dr_m == 0.0) s.averaging.dr_m = bin;
  if (s.averaging.enabled && s.averaging.dz_m == 0.0) s.averaging.dz_m = bin;
}

}  // namespace sbdem
