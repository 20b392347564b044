// Sector and METIS-cell ownership maps (see the header).
#include "sbdem/domain/ownership.hpp"

#include <metis.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace sbdem {

namespace {
constexpr double kTwoPi = 2.0 * std::numbers::pi;

// Distance from x to the half-plane through the z axis at azimuth alpha (the axis distance
// r when x lies more than 90 degrees away from it).
double distance_to_half_plane(Vec3 x, double alpha) {
  const double along = std::cos(alpha) * x.x + std::sin(alpha) * x.y;
  if (along <= 0.0) return std::sqrt(x.x * x.x + x.y * x.y);
  return std::fabs(-std::sin(alpha) * x.x + std::cos(alpha) * x.y);
}

void add_target(std::vector<GhostTarget>& out, GhostTarget t) {
  if (std::find(out.begin(), out.end(), t) == out.end()) out.push_back(t);
}
}  // namespace

double azimuth_0_2pi(Vec3 x) {
  double t = std::atan2(x.y, x.x);
  if (t < 0.0) t += kTwoPi;
  return t >= kTwoPi ? 0.0 : t;
}

SectorMap::SectorMap(const WedgeTransform& wedge, int n_ranks)
    : wedge_(wedge),
      n_(n_ranks),
      width_rad_((wedge.has_seam() ? wedge.sector_rad() : kTwoPi) / n_ranks) {}

int SectorMap::owner(Vec3 x) const {
  double t = azimuth_0_2pi(x);
  // Points a rounding error outside the wedge belong to the sector they touch.
  if (wedge_.has_seam() && t >= wedge_.sector_rad())
    t = (t - wedge_.sector_rad() < 0.5 * (kTwoPi - wedge_.sector_rad())) ? wedge_.sector_rad()
                                                                         : 0.0;
  return std::clamp(static_cast<int>(t / width_rad_), 0, n_ - 1);
}

void SectorMap::ghost_targets(Vec3 x, int me, double range_m, std::vector<GhostTarget>& out) const {
  const bool seam = wedge_.has_seam();
  if (distance_to_half_plane(x, me * width_rad_) < range_m) {  // lower boundary
    if (me > 0)
      add_target(out, {me - 1, 0});
    else if (seam)
      add_target(out, {n_ - 1, +1});
    else if (n_ > 1)
      add_target(out, {n_ - 1, 0});
  }
  if (distance_to_half_plane(x, (me + 1) * width_rad_) < range_m) {  // upper boundary
    if (me < n_ - 1)
      add_target(out, {me + 1, 0});
    else if (seam)
      add_target(out, {0, -1});
    else if (n_ > 1)
      add_target(out, {0, 0});
  }
}

int SectorMap::max_ranks(const WedgeTransform& wedge, double r_inner_m, double range_m) {
  const double span = wedge.has_seam() ? wedge.sector_rad() : kTwoPi;
  if (!(range_m > 0.0) || r_inner_m <= range_m) return 1;
  const double min_width = std::asin(std::min(1.0, range_m / r_inner_m));
  return std::max(1, static_cast<int>(std::floor(span / min_width)));
}

CellMap::Grid cell_grid_for(const WedgeTransform& wedge, double r_lo, double r_hi, double z_lo,
                            double z_hi, double range) {
  CellMap::Grid g;
  g.theta_span = wedge.has_seam() ? wedge.sector_rad() : kTwoPi;
  g.r_lo = r_lo, g.r_hi = std::max(r_hi, r_lo + range), g.z_lo = z_lo,
  g.z_hi = std::max(z_hi, z_lo + range);
  g.n_r = std::max(1, static_cast<int>((g.r_hi - g.r_lo) / range));
  g.n_z = std::max(1, static_cast<int>((g.z_hi - g.z_lo) / range));
  g.n_theta = std::max(1, static_cast<int>(g.theta_span * g.r_lo / range));
  if (g.n_theta == 2) g.n_theta = 1;  // two theta cells would be neighbours on both sides
  return g;
}

CellMap::CellMap(const WedgeTransform& wedge, const Grid& grid, std::vector<int> part)
    : wedge_(wedge), grid_(grid), part_(std::move(part)) {}

void CellMap::indices(Vec3 x, int& it, int& ir, int& iz) const {
  const double r = std::sqrt(x.x * x.x + x.y * x.y);
  const double t = azimuth_0_2pi(x);
  it = std::clamp(static_cast<int>(t / grid_.theta_span * grid_.n_theta), 0, grid_.n_theta - 1);
  ir = std::clamp(static_cast<int>((r - grid_.r_lo) / (grid_.r_hi - grid_.r_lo) * grid_.n_r), 0,
                  grid_.n_r - 1);
  iz = std::clamp(static_cast<int>((x.z - grid_.z_lo) / (grid_.z_hi - grid_.z_lo) * grid_.n_z), 0,
                  grid_.n_z - 1);
}

std::size_t CellMap::cell_of(Vec3 x) const {
  int it, ir, iz;
  indices(x, it, ir, iz);
  return (static_cast<std::size_t>(iz) * grid_.n_r + ir) * grid_.n_theta + it;
}

void CellMap::ghost_targets(Vec3 x, int me, double, std::vector<GhostTarget>& out) const {
  int it, ir, iz;
  indices(x, it, ir, iz);
  for (int dz = -1; dz <= 1; ++dz)
    for (int dr = -1; dr <= 1; ++dr)
      for (int dt = -1; dt <= 1; ++dt) {
        const int jz = iz + dz, jr = ir + dr;
        int jt = it + dt, image = 0;
        if (jz < 0 || jz >= grid_.n_z || jr < 0 || jr >= grid_.n_r) continue;
        if (jt < 0 || jt >= grid_.n_theta) {  // theta wraps: across the seam or the full ring
          image = wedge_.has_seam() ? (jt < 0 ? +1 : -1) : 0;
          jt = (jt + grid_.n_theta) % grid_.n_theta;
        }
        const int q = part_[(static_cast<std::size_t>(jz) * grid_.n_r + jr) * grid_.n_theta + jt];
        if (q == me && image == 0) continue;
        add_target(out, {q, image});
      }
}

std::vector<int> partition_cells(const CellMap::Grid& g, bool periodic_theta,
                                 const std::vector<std::int64_t>& weight, int n_parts) {
  const idx_t n = static_cast<idx_t>(weight.size());
  std::vector<int> part(weight.size(), 0);
  if (n_parts <= 1) return part;
  std::vector<idx_t> xadj{0}, adj, vwgt(weight.size());
  for (std::size_t c = 0; c < weight.size(); ++c) vwgt[c] = static_cast<idx_t>(weight[c] + 1);
  for (int iz = 0; iz < g.n_z; ++iz)
    for (int ir = 0; ir < g.n_r; ++ir)
      for (int it = 0; it < g.n_theta; ++it) {
        for (int dz = -1; dz <= 1; ++dz)
          for (int dr = -1; dr <= 1; ++dr)
            for (int dt = -1; dt <= 1; ++dt) {
              if (dz == 0 && dr == 0 && dt == 0) continue;
              const int jz = iz + dz, jr = ir + dr;
              int jt = it + dt;
              if (jz < 0 || jz >= g.n_z || jr < 0 || jr >= g.n_r) continue;
              if (jt < 0 || jt >= g.n_theta) {
                if (!periodic_theta) continue;
                jt = (jt + g.n_theta) % g.n_theta;
              }
              const idx_t self = (static_cast<idx_t>(iz) * g.n_r + ir) * g.n_theta + it;
              const idx_t other = (static_cast<idx_t>(jz) * g.n_r + jr) * g.n_theta + jt;
              const auto row = adj.begin() + xadj.back();
              if (other != self && std::find(row, adj.end(), other) == adj.end())
                adj.push_back(other);
            }
        xadj.push_back(static_cast<idx_t>(adj.size()));
      }
  idx_t ncon = 1, nparts = n_parts, objval = 0;
  idx_t options[METIS_NOPTIONS];
  METIS_SetDefaultOptions(options);
  options[METIS_OPTION_SEED] = 1;
  std::vector<idx_t> out(weight.size());
  idx_t nv = n;
  const int status =
      METIS_PartGraphKway(&nv, &ncon, xadj.data(), adj.data(), vwgt.data(), nullptr, nullptr,
                          &nparts, nullptr, nullptr, options, &objval, out.data());
  if (status != METIS_OK)
    throw std::runtime_error("METIS_PartGraphKway failed with status " + std::to_string(status));
  for (std::size_t c = 0; c < out.size(); ++c) part[c] = static_cast<int>(out[c]);
  return part;
}

}  // namespace sbdem
