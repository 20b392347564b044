// Linked cells over the bounding box of all local particles (owned and ghosts), cell edge at
// least the largest interaction range 2 a_max + skin, then a 27-cell stencil search that
// keeps each pair once from its lower-id side (per pair of local copies); seam pairs are
// moved behind plain ones, and incidence rows are sorted by partner id.
#include "sbdem/neighbors/pair_list.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <tuple>

namespace sbdem {

namespace {

struct CellGrid {
  Vec3 origin;
  double cell = 1.0;
  int nx = 1, ny = 1, nz = 1;
  std::vector<std::uint32_t> start;  // ncell + 1 offsets into items
  std::vector<std::uint32_t> items;  // particle indices grouped by cell

  int clampi(double v, int n) const { return std::clamp(static_cast<int>(v), 0, n - 1); }
  std::size_t cell_of(Vec3 x) const {
    const int ix = clampi((x.x - origin.x) / cell, nx);
    const int iy = clampi((x.y - origin.y) / cell, ny);
    const int iz = clampi((x.z - origin.z) / cell, nz);
    return (static_cast<std::size_t>(iz) * ny + iy) * nx + ix;
  }
};

// Size the grid to the box of `points`, growing cells until there are at most ~4 per point.
CellGrid make_grid(const std::vector<Vec3>& points, std::size_t n, double min_cell) {
  CellGrid g;
  Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (std::size_t k = 0; k < n; ++k) {
    lo = {std::min(lo.x, points[k].x), std::min(lo.y, points[k].y), std::min(lo.z, points[k].z)};
    hi = {std::max(hi.x, points[k].x), std::max(hi.y, points[k].y), std::max(hi.z, points[k].z)};
  }
  if (n == 0) lo = hi = Vec3{};
  g.origin = lo;
  g.cell = min_cell;
  const double max_cells = 4.0 * static_cast<double>(n) + 64.0;
  for (;;) {
    const double cx = std::floor((hi.x - lo.x) / g.cell) + 1.0;
    const double cy = std::floor((hi.y - lo.y) / g.cell) + 1.0;
    const double cz = std::floor((hi.z - lo.z) / g.cell) + 1.0;
    if (cx * cy * cz <= max_cells) {
      g.nx = static_cast<int>(cx), g.ny = static_cast<int>(cy), g.nz = static_cast<int>(cz);
      break;
    }
    g.cell *= 1.25;
  }
  return g;
}

void fill_grid(CellGrid& g, const std::vector<Vec3>& points, std::size_t n) {
  const std::size_t ncell = static_cast<std::size_t>(g.nx) * g.ny * g.nz;
  g.start.assign(ncell + 1, 0);
  std::vector<std::uint32_t> cell_of(n);
  for (std::size_t k = 0; k < n; ++k) {
    cell_of[k] = static_cast<std::uint32_t>(g.cell_of(points[k]));
    ++g.start[cell_of[k] + 1];
  }
  std::partial_sum(g.start.begin(), g.start.end(), g.start.begin());
  g.items.resize(n);
  std::vector<std::uint32_t> fill(g.start.begin(), g.start.end() - 1);
  for (std::size_t k = 0; k < n; ++k) g.items[fill[cell_of[k]]++] = static_cast<std::uint32_t>(k);
}

constexpr std::uint8_t kFree = static_cast<std::uint8_t>(Motion::free);

struct Candidate {
  std::uint32_t first, second;
  std::int8_t image;
};

// All pairs within range, each found once from its lower-id member.
std::vector<Candidate> find_candidates(const ParticleStore& ps, const std::vector<Vec3>& pos,
                                       const std::vector<std::int8_t>& shift,
                                       const NeighborSettings& cfg, const CellGrid& g) {
  std::vector<Candidate> out;
  const std::size_t n = ps.size();
  out.reserve(8 * n);
  for (std::size_t k = 0; k < n; ++k) {
    const Vec3 xk = pos[k];
    const bool free_k = ps.motion[k] == kFree;
    const int ix = g.clampi((xk.x - g.origin.x) / g.cell, g.nx);
    const int iy = g.clampi((xk.y - g.origin.y) / g.cell, g.ny);
    const int iz = g.clampi((xk.z - g.origin.z) / g.cell, g.nz);
    for (int dz = -1; dz <= 1; ++dz) {
      const int cz = iz + dz;
      if (cz < 0 || cz >= g.nz) continue;
      for (int dy = -1; dy <= 1; ++dy) {
        const int cy = iy + dy;
        if (cy < 0 || cy >= g.ny) continue;
        for (int dx = -1; dx <= 1; ++dx) {
          const int cx = ix + dx;
          if (cx < 0 || cx >= g.nx) continue;
          const std::size_t c = (static_cast<std::size_t>(cz) * g.ny + cy) * g.nx + cx;
          for (std::uint32_t s = g.start[c]; s < g.start[c + 1]; ++s) {
            const std::uint32_t j = g.items[s];
            if (ps.id[j] <= ps.id[k] || (k >= ps.n_owned && j >= ps.n_owned)) continue;
            if (!free_k && ps.motion[j] != kFree) continue;  // prescribed against prescribed
            const double reach = ps.radius[k] + ps.radius[j] + cfg.skin_m;
            if (norm2(xk - pos[j]) >= reach * reach) continue;
            out.push_back({static_cast<std::uint32_t>(k), j,
                           static_cast<std::int8_t>(shift[j] - shift[k])});
          }
        }
      }
    }
  }
  return out;
}

PairKey key_of(const ParticleStore& ps, const Candidate& c) {
  return {ps.id[c.first], ps.id[c.second], c.image};
}

// Plain pairs first, seam pairs after. A pair seen through two copies (owned a with the
// image of b, and the image of a with owned b) is kept twice on purpose: each copy feeds the
// row of its owned member, both are computed in the same canonical frame, so both sides get
// the same bits (as for pairs across a rank boundary).
void order_plain_first(std::vector<Candidate>& cands) {
  std::stable_partition(cands.begin(), cands.end(), [](const Candidate& c) { return c.image == 0; });
}

// Incidence rows of owned particles, each sorted by (partner id, image seen from the row).
void build_rows(const ParticleStore& ps, PairList& list) {
  const std::size_t n_owned = ps.n_owned;
  list.row_begin.assign(n_owned + 1, 0);
  for (std::size_t p = 0; p < list.size(); ++p) {
    if (list.first[p] < n_owned) ++list.row_begin[list.first[p] + 1];
    if (list.second[p] < n_owned) ++list.row_begin[list.second[p] + 1];
  }
  std::partial_sum(list.row_begin.begin(), list.row_begin.end(), list.row_begin.begin());
  list.row_side.resize(list.row_begin[n_owned]);
  std::vector<std::uint32_t> fill(list.row_begin.begin(), list.row_begin.end() - 1);
  for (std::size_t p = 0; p < list.size(); ++p) {
    if (list.first[p] < n_owned) list.row_side[fill[list.first[p]]++] = 2 * p;
    if (list.second[p] < n_owned) list.row_side[fill[list.second[p]]++] = 2 * p + 1;
  }
  auto partner_key = [&](std::uint32_t side) {
    const std::size_t p = side / 2;
    const bool on_first = (side % 2) == 0;
    const std::uint32_t partner = on_first ? list.second[p] : list.first[p];
    const int img = on_first ? list.image[p] : -list.image[p];
    return std::pair<std::int64_t, int>(ps.id[partner], img);
  };
  for (std::size_t k = 0; k < n_owned; ++k) {
    std::sort(list.row_side.begin() + list.row_begin[k], list.row_side.begin() + list.row_begin[k + 1],
              [&](std::uint32_t a, std::uint32_t b) { return partner_key(a) < partner_key(b); });
  }
}

}  // namespace

Vec3 SpringArchive::find(const PairKey& key) const {
  auto it = std::lower_bound(keys.begin(), keys.end(), key);
  if (it == keys.end() || *it != key) return {};
  return springs[static_cast<std::size_t>(it - keys.begin())];
}

void build_pair_list(const ParticleStore& ps, const std::vector<Vec3>& bin_position,
                     const std::vector<std::int8_t>& image_shift, const NeighborSettings& cfg,
                     const SpringArchive& archive, PairList& list) {
  const std::size_t n = ps.size();
  CellGrid grid = make_grid(bin_position, n, 2.0 * cfg.max_radius_m + cfg.skin_m);
  fill_grid(grid, bin_position, n);
  std::vector<Candidate> cands = find_candidates(ps, bin_position, image_shift, cfg, grid);
  order_plain_first(cands);
  const std::size_t np = cands.size();
  list.first.resize(np);
  list.second.resize(np);
  list.image.resize(np);
  list.spring.resize(np);
  list.n_plain = 0;
  for (std::size_t p = 0; p < np; ++p) {
    list.first[p] = cands[p].first;
    list.second[p] = cands[p].second;
    list.image[p] = cands[p].image;
    if (cands[p].image == 0) ++list.n_plain;
    list.spring[p] = archive.keys.empty() ? Vec3{} : archive.find(key_of(ps, cands[p]));
  }
  list.side_force.assign(2 * np, Vec3{});
  list.side_torque.assign(2 * np, Vec3{});
  build_rows(ps, list);
}

SpringArchive archive_springs(const ParticleStore& ps, const PairList& list) {
  SpringArchive a;
  std::vector<std::size_t> live;
  for (std::size_t p = 0; p < list.size(); ++p)
    if (!(list.spring[p] == Vec3{})) live.push_back(p);
  std::vector<std::pair<PairKey, Vec3>> entries;
  entries.reserve(live.size());
  for (std::size_t p : live)
    entries.push_back({{ps.id[list.first[p]], ps.id[list.second[p]], list.image[p]}, list.spring[p]});
  std::sort(entries.begin(), entries.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  // Two copies of one pair carry the same spring bits: keep one.
  entries.erase(std::unique(entries.begin(), entries.end(),
                            [](const auto& x, const auto& y) { return x.first == y.first; }),
                entries.end());
  for (auto& e : entries) {
    a.keys.push_back(e.first);
    a.springs.push_back(e.second);
  }
  return a;
}

void merge_springs(SpringArchive& archive, std::vector<std::pair<PairKey, Vec3>>& extra) {
  if (extra.empty()) return;
  for (std::size_t e = 0; e < archive.keys.size(); ++e) extra.push_back({archive.keys[e], archive.springs[e]});
  std::sort(extra.begin(), extra.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  extra.erase(std::unique(extra.begin(), extra.end(), [](const auto& x, const auto& y) { return x.first == y.first; }),
              extra.end());
  archive.keys.clear();
  archive.springs.clear();
  for (auto& e : extra) {
    archive.keys.push_back(e.first);
    archive.springs.push_back(e.second);
  }
}

std::vector<std::size_t> spatial_order(const ParticleStore& ps, double cell_size_m) {
  const std::size_t n = ps.n_owned;
  CellGrid g = make_grid(ps.position, n, cell_size_m);
  std::vector<std::pair<std::size_t, std::int64_t>> key(n);
  for (std::size_t k = 0; k < n; ++k) key[k] = {g.cell_of(ps.position[k]), ps.id[k]};
  std::vector<std::size_t> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  std::sort(perm.begin(), perm.end(), [&](std::size_t a, std::size_t b) { return key[a] < key[b]; });
  return perm;
}

}  // namespace sbdem
