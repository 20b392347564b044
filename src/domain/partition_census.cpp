// Partition census (see the header): the owner of every particle under the chosen map, then
// Domain::make_ghosts' rule replayed per particle (every ghost target receives one record per
// step, a target rank is a peer of the owner), and the listed pairs charged to the owners of
// both members. The sector x radius map cuts each SectorMap sector at the radii that split
// the particles into bands of equal count; it needs sectors and bands at least one range wide.
#include "sbdem/domain/partition_census.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>

#include "sbdem/domain/ownership.hpp"

namespace sbdem {

namespace {

using Pairs = std::vector<std::pair<std::uint32_t, std::uint32_t>>;
using Targets = std::function<void(Vec3, int, std::vector<GhostTarget>&)>;

double axis_distance(Vec3 x) {
  return std::sqrt(x.x * x.x + x.y * x.y);
}

// Largest divisor of p not above limit (at least 1).
int largest_divisor_up_to(int p, int limit) {
  for (int d = std::min(p, limit); d > 1; --d)
    if (p % d == 0) return d;
  return 1;
}

void count_ranks(const std::vector<Vec3>& x, const Pairs& pairs, const std::vector<int>& owner,
                 const Targets& targets, PartitionCensus& out) {
  const int p = static_cast<int>(out.rank.size());
  std::vector<std::uint64_t> links;  // from * p + to, one per (particle, foreign target)
  std::vector<GhostTarget> t;
  for (std::size_t k = 0; k < x.size(); ++k) {
    const int me = owner[k];
    ++out.rank[me].owned;
    t.clear();
    targets(x[k], me, t);
    for (const GhostTarget& g : t) {
      if (g.rank == me && g.image == 0) continue;
      ++out.rank[g.rank].ghosts;
      ++out.rank[me].sent;
      if (g.rank != me) links.push_back(static_cast<std::uint64_t>(me) * p + g.rank);
    }
  }
  std::sort(links.begin(), links.end());
  links.erase(std::unique(links.begin(), links.end()), links.end());
  for (std::uint64_t l : links) ++out.rank[l / p].send_peers, ++out.rank[l % p].recv_peers;
  for (const auto& [i, j] : pairs) {
    ++out.rank[owner[i]].pairs;
    if (owner[j] != owner[i]) ++out.rank[owner[j]].pairs;
  }
  out.owner = owner;
}

}  // namespace

const char* census_map_name(CensusMap map) {
  switch (map) {
    case CensusMap::sectors:
      return "sectors";
    case CensusMap::metis:
      return "metis";
    default:
      return "sector_radius";
  }
}

Pairs listed_pairs(const std::vector<Vec3>& x, const std::vector<double>& a, double skin_m) {
  Pairs out;
  if (x.empty()) return out;
  const double a_max = *std::max_element(a.begin(), a.end());
  const double cell = 2.0 * a_max + skin_m;
  Vec3 lo = x[0], hi = x[0];
  for (const Vec3& p : x) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
  const int nx = static_cast<int>((hi.x - lo.x) / cell) + 1,
            ny = static_cast<int>((hi.y - lo.y) / cell) + 1,
            nz = static_cast<int>((hi.z - lo.z) / cell) + 1;
  auto cell_of = [&](const Vec3& p, int& ix, int& iy, int& iz) {
    ix = static_cast<int>((p.x - lo.x) / cell), iy = static_cast<int>((p.y - lo.y) / cell),
    iz = static_cast<int>((p.z - lo.z) / cell);
    return (static_cast<std::size_t>(iz) * ny + iy) * nx + ix;
  };
  std::vector<std::uint32_t> start(static_cast<std::size_t>(nx) * ny * nz + 1, 0), item(x.size());
  int ix, iy, iz;
  for (const Vec3& p : x) ++start[cell_of(p, ix, iy, iz) + 1];
  for (std::size_t c = 1; c < start.size(); ++c) start[c] += start[c - 1];
  std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
  for (std::size_t k = 0; k < x.size(); ++k) item[fill[cell_of(x[k], ix, iy, iz)]++] = k;
  for (std::size_t i = 0; i < x.size(); ++i) {
    cell_of(x[i], ix, iy, iz);
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int jx = ix + dx, jy = iy + dy, jz = iz + dz;
          if (jx < 0 || jy < 0 || jz < 0 || jx >= nx || jy >= ny || jz >= nz) continue;
          const std::size_t c = (static_cast<std::size_t>(jz) * ny + jy) * nx + jx;
          for (std::uint32_t s = start[c]; s < start[c + 1]; ++s) {
            const std::uint32_t j = item[s];
            if (j <= i) continue;
            const Vec3 d = x[i] - x[j];
            const double reach = a[i] + a[j] + skin_m;
            if (dot(d, d) < reach * reach) out.emplace_back(static_cast<std::uint32_t>(i), j);
          }
        }
  }
  return out;
}

PartitionCensus take_partition_census(const std::vector<Vec3>& x, const Pairs& pairs,
                                      const WedgeTransform& wedge, CensusMap map, int n_ranks,
                                      double range_m) {
  PartitionCensus out;
  out.rank.assign(n_ranks, RankCensus{});
  std::vector<int> owner(x.size());
  double r_min = 1e300, r_max = -1e300, z_min = 1e300, z_max = -1e300;
  for (const Vec3& p : x) {
    r_min = std::min(r_min, axis_distance(p)), r_max = std::max(r_max, axis_distance(p));
    z_min = std::min(z_min, p.z), z_max = std::max(z_max, p.z);
  }
  const int max_sectors = SectorMap::max_ranks(wedge, r_min, range_m);
  if (map == CensusMap::sectors) {
    out.n_theta = n_ranks, out.n_r = 1;
    if (n_ranks > max_sectors) {
      out.feasible = false;
      out.reason = "sectors thinner than one range at the innermost particle (at most " +
                   std::to_string(max_sectors) + ")";
      return out;
    }
    const SectorMap sm(wedge, n_ranks);
    for (std::size_t k = 0; k < x.size(); ++k) owner[k] = sm.owner(x[k]);
    count_ranks(
        x, pairs, owner, [&](Vec3 p, int me, auto& t) { sm.ghost_targets(p, me, range_m, t); },
        out);
    return out;
  }
  if (map == CensusMap::metis) {
    const CellMap::Grid g = cell_grid_for(wedge, r_min, r_max, z_min, z_max, range_m);
    const std::size_t n_cells = static_cast<std::size_t>(g.n_theta) * g.n_r * g.n_z;
    out.n_theta = g.n_theta, out.n_r = g.n_r;
    if (n_cells < static_cast<std::size_t>(n_ranks)) {
      out.feasible = false;
      out.reason = "fewer cells (" + std::to_string(n_cells) + ") than ranks";
      return out;
    }
    const CellMap probe(wedge, g, std::vector<int>(n_cells, 0));
    std::vector<std::int64_t> weight(n_cells, 0);
    for (const Vec3& p : x) ++weight[probe.cell_of(p)];
    const CellMap cm(wedge, g, partition_cells(g, true, weight, n_ranks));
    for (std::size_t k = 0; k < x.size(); ++k) owner[k] = cm.owner(x[k]);
    count_ranks(
        x, pairs, owner, [&](Vec3 p, int me, auto& t) { cm.ghost_targets(p, me, range_m, t); },
        out);
    return out;
  }
  // Sector x radius: as many sectors as fit and divide P, then radial bands of equal count.
  const int n_theta = largest_divisor_up_to(n_ranks, max_sectors), n_r = n_ranks / n_theta;
  out.n_theta = n_theta, out.n_r = n_r;
  std::vector<double> r(x.size());
  for (std::size_t k = 0; k < x.size(); ++k) r[k] = axis_distance(x[k]);
  std::vector<double> sorted = r;
  std::sort(sorted.begin(), sorted.end());
  std::vector<double> edge(n_r + 1);  // band j holds edge[j] <= r < edge[j + 1]
  for (int j = 0; j <= n_r; ++j)
    edge[j] = sorted[std::min(sorted.size() - 1, j * sorted.size() / n_r)];
  edge[0] = -1e300, edge[n_r] = 1e300;
  for (int j = 1; j + 1 < n_r; ++j)
    if (edge[j + 1] - edge[j] < range_m) {
      out.feasible = false;
      out.reason = "radial bands thinner than one range (" + std::to_string(n_r) + " bands)";
      return out;
    }
  const SectorMap sm(wedge, n_theta);
  auto band = [&](double rr) {
    return static_cast<int>(std::upper_bound(edge.begin(), edge.end(), rr) - edge.begin()) - 1;
  };
  for (std::size_t k = 0; k < x.size(); ++k) owner[k] = band(r[k]) * n_theta + sm.owner(x[k]);
  std::vector<GhostTarget> around;  // the sector's own and its theta neighbours
  auto targets = [&](Vec3 p, int me, std::vector<GhostTarget>& t) {
    const int i = me % n_theta, j = me / n_theta;
    around.assign(1, {i, 0});
    sm.ghost_targets(p, i, range_m, around);
    const double rr = axis_distance(p);
    for (int dj = -1; dj <= 1; ++dj) {
      const int jj = j + dj;
      if (jj < 0 || jj >= n_r) continue;
      if ((dj < 0 && rr - edge[j] >= range_m) || (dj > 0 && edge[j + 1] - rr >= range_m)) continue;
      for (const GhostTarget& a : around)
        if (dj != 0 || a.rank != i || a.image != 0) t.push_back({jj * n_theta + a.rank, a.image});
    }
  };
  count_ranks(x, pairs, owner, targets, out);
  return out;
}

}  // namespace sbdem
