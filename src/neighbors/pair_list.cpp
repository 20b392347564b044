// Linked cells over the bounding box of all local particles (owned and ghosts), cell edge at
// least the largest interaction range 2 a_max + skin, then a 27-cell stencil search that
// keeps each pair once from its lower-id side (per pair of local copies). The search visits
// the lower-id members in increasing order key (owned particles are already in that order,
// ghosts are merged in) and sorts each one's partners by (id, image), which is the list
// order the force pass sums in (see the header). Incidence rows are sorted by partner id.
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

struct OrderKey {
  std::uint64_t cell;
  std::int64_t id;
  std::uint32_t local;  // ties between copies of one particle: owned copy first
  auto operator<=>(const OrderKey&) const = default;
};

// Local particles (owned and ghosts) in increasing order key.
std::vector<std::uint32_t> row_order(const ParticleStore& ps, double cell) {
  auto key = [&](std::size_t k) {
    return OrderKey{order_cell(ps.position_at_rebuild[k], cell), ps.id[k], static_cast<std::uint32_t>(k)};
  };
  std::vector<OrderKey> ghosts;
  for (std::size_t k = ps.n_owned; k < ps.size(); ++k) ghosts.push_back(key(k));
  std::sort(ghosts.begin(), ghosts.end());
  std::vector<std::uint32_t> order;
  order.reserve(ps.size());
  std::size_t g = 0;
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    const OrderKey own = key(k);
    for (; g < ghosts.size() && ghosts[g] < own; ++g) order.push_back(ghosts[g].local);
    order.push_back(own.local);
  }
  for (; g < ghosts.size(); ++g) order.push_back(ghosts[g].local);
  return order;
}

// What the search needs of a particle, packed in cell order for locality.
struct Item {
  Vec3 x;  // m, bin position
  double radius;
  std::int64_t id;
  std::uint32_t local;
  std::uint8_t free, ghost;
};

// The pair of two local copies if it is to be listed (canonical orientation), else false.
bool listed_pair(const Item& a, const Item& b, double skin, const std::vector<std::int8_t>& shift,
                 Candidate& out) {
  const double reach = a.radius + b.radius + skin;
  if (norm2(a.x - b.x) >= reach * reach) return false;  // most candidates end here
  if (a.id == b.id || (a.ghost && b.ghost) || !(a.free || b.free)) return false;
  const Item& lo = a.id < b.id ? a : b;
  const Item& hi = a.id < b.id ? b : a;
  out = {lo.local, hi.local, static_cast<std::int8_t>(shift[hi.local] - shift[lo.local])};
  return true;
}

// All pairs within range, each found once (half stencil: the cell itself and its 13 forward
// neighbours), then put in list order: grouped by first in row order, by (id, image) within.
std::vector<Candidate> find_candidates(const ParticleStore& ps, const std::vector<Vec3>& pos,
                                       const std::vector<std::int8_t>& shift,
                                       const NeighborSettings& cfg, const CellGrid& g) {
  std::vector<Item> items(g.items.size());
  for (std::size_t s = 0; s < items.size(); ++s) {
    const std::uint32_t k = g.items[s];
    items[s] = {pos[k], ps.radius[k], ps.id[k], k, static_cast<std::uint8_t>(ps.motion[k] == kFree),
                static_cast<std::uint8_t>(k >= ps.n_owned)};
  }
  std::vector<Candidate> found;
  found.reserve(6 * ps.size());
  Candidate c;
  for (int iz = 0; iz < g.nz; ++iz)
    for (int iy = 0; iy < g.ny; ++iy)
      for (int ix = 0; ix < g.nx; ++ix) {
        const std::size_t cell = (static_cast<std::size_t>(iz) * g.ny + iy) * g.nx + ix;
        for (std::uint32_t sa = g.start[cell]; sa < g.start[cell + 1]; ++sa) {
          const Item& a = items[sa];
          for (std::uint32_t sb = sa + 1; sb < g.start[cell + 1]; ++sb)
            if (listed_pair(a, items[sb], cfg.skin_m, shift, c)) found.push_back(c);
          for (int dz = 0; dz <= 1; ++dz)
            for (int dy = dz == 0 ? 0 : -1; dy <= 1; ++dy)
              for (int dx = (dz == 0 && dy == 0) ? 1 : -1; dx <= 1; ++dx) {
                const int cx = ix + dx, cy = iy + dy, cz = iz + dz;
                if (cx < 0 || cx >= g.nx || cy < 0 || cy >= g.ny || cz >= g.nz) continue;
                const std::size_t nb = (static_cast<std::size_t>(cz) * g.ny + cy) * g.nx + cx;
                for (std::uint32_t sb = g.start[nb]; sb < g.start[nb + 1]; ++sb)
                  if (listed_pair(a, items[sb], cfg.skin_m, shift, c)) found.push_back(c);
              }
        }
      }
  // Counting sort by first's row position, then each row by (second's id, image).
  const std::vector<std::uint32_t> order = row_order(ps, cfg.cell());
  std::vector<std::uint32_t> row_of(ps.size()), begin(ps.size() + 1, 0);
  for (std::size_t r = 0; r < order.size(); ++r) row_of[order[r]] = static_cast<std::uint32_t>(r);
  for (const Candidate& f : found) ++begin[row_of[f.first] + 1];
  std::partial_sum(begin.begin(), begin.end(), begin.begin());
  std::vector<Candidate> out(found.size());
  std::vector<std::uint32_t> fill(begin.begin(), begin.end() - 1);
  for (const Candidate& f : found) out[fill[row_of[f.first]]++] = f;
  for (std::size_t r = 0; r < order.size(); ++r)
    std::sort(out.begin() + begin[r], out.begin() + begin[r + 1], [&](const Candidate& a, const Candidate& b) {
      return std::pair(ps.id[a.second], a.image) < std::pair(ps.id[b.second], b.image);
    });
  return out;
}

// Incidence rows of owned particles, each sorted by (partner id, image seen from the row).
// A row holds first the sides where the particle is second (lower-id partners; sorted here)
// and then those where it is first (higher-id partners: its pairs, already in that order).
void build_rows(const ParticleStore& ps, PairList& list) {
  const std::size_t n_owned = ps.n_owned;
  std::vector<std::uint32_t> n_low(n_owned, 0);
  list.row_begin.assign(n_owned + 1, 0);
  for (std::size_t p = 0; p < list.size(); ++p) {
    if (list.first[p] < n_owned) ++list.row_begin[list.first[p] + 1];
    if (list.second[p] < n_owned) ++list.row_begin[list.second[p] + 1], ++n_low[list.second[p]];
  }
  std::partial_sum(list.row_begin.begin(), list.row_begin.end(), list.row_begin.begin());
  list.row_side.resize(list.row_begin[n_owned]);
  std::vector<std::uint32_t> low(list.row_begin.begin(), list.row_begin.end() - 1), high(low);
  for (std::size_t k = 0; k < n_owned; ++k) high[k] += n_low[k];
  for (std::size_t p = 0; p < list.size(); ++p) {
    if (list.first[p] < n_owned) list.row_side[high[list.first[p]]++] = static_cast<std::uint32_t>(2 * p);
    if (list.second[p] < n_owned) list.row_side[low[list.second[p]]++] = static_cast<std::uint32_t>(2 * p + 1);
  }
  auto partner_key = [&](std::uint32_t side) {  // an odd side: the partner is first
    const std::size_t p = side / 2;
    return std::pair<std::int64_t, int>(ps.id[list.first[p]], -list.image[p]);
  };
  for (std::size_t k = 0; k < n_owned; ++k) {
    auto b = list.row_side.begin() + list.row_begin[k];
    std::sort(b, b + n_low[k], [&](std::uint32_t x, std::uint32_t y) { return partner_key(x) < partner_key(y); });
  }
}

// Springs of the listed pairs from the archive. The archive is sorted by key, so the
// entries of one lower id are consecutive and sorted by (higher id, image), like the pairs of
// one first in the list: a table from lower id to its first entry, then a walk per group.
// (Global ids are 0..N-1, so the table is indexed by id.)
void restore_springs(const ParticleStore& ps, const SpringArchive& archive, PairList& list) {
  const std::size_t np = list.size();
  list.spring.assign(np, Vec3{});
  if (archive.keys.empty()) return;
  const auto no_entry = static_cast<std::uint32_t>(archive.keys.size());
  std::vector<std::uint32_t> entry_of(static_cast<std::size_t>(archive.keys.back().lo) + 1, no_entry);
  for (std::size_t e = archive.keys.size(); e-- > 0;)
    entry_of[static_cast<std::size_t>(archive.keys[e].lo)] = static_cast<std::uint32_t>(e);
  for (std::size_t p = 0; p < np;) {
    const std::int64_t lo = ps.id[list.first[p]];
    const std::size_t end_of_group = [&] {
      std::size_t e = p + 1;
      while (e < np && list.first[e] == list.first[p]) ++e;
      return e;
    }();
    std::size_t e = static_cast<std::size_t>(lo) < entry_of.size() ? entry_of[static_cast<std::size_t>(lo)] : no_entry;
    for (; p < end_of_group; ++p) {
      const PairKey key{lo, ps.id[list.second[p]], list.image[p]};
      while (e < archive.keys.size() && archive.keys[e].lo == lo && archive.keys[e] < key) ++e;
      if (e < archive.keys.size() && archive.keys[e] == key) list.spring[p] = archive.springs[e];
    }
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
                     const WedgeTransform& wedge, const SpringArchive& archive, PairList& list) {
  const std::size_t n = ps.size();
  CellGrid grid = make_grid(bin_position, n, cfg.cell());
  fill_grid(grid, bin_position, n);
  const std::vector<Candidate> cands = find_candidates(ps, bin_position, image_shift, cfg, grid);
  const std::size_t np = cands.size();
  list.first.resize(np);
  list.second.resize(np);
  list.image.resize(np);
  for (std::size_t p = 0; p < np; ++p) {
    list.first[p] = cands[p].first;
    list.second[p] = cands[p].second;
    list.image[p] = cands[p].image;
  }
  restore_springs(ps, archive, list);
  list.force.assign(np, Vec3{});
  list.touching.assign(np, 1);  // the first pass clears what is not in contact
  list.wedge = wedge;
  build_rows(ps, list);
}

SpringArchive archive_springs(const ParticleStore& ps, const PairList& list) {
  // Groups of pairs with the same first are sorted by (second's id, image) already: sort
  // the groups by first's id, and the whole only if two copies of one particle both lead.
  struct Group {
    std::int64_t lo;
    std::size_t begin, end;
  };
  std::vector<Group> groups;
  const std::size_t np = list.size();
  for (std::size_t b = 0; b < np;) {
    std::size_t e = b + 1;
    while (e < np && list.first[e] == list.first[b]) ++e;
    bool live = false;
    for (std::size_t p = b; p < e && !live; ++p) live = !(list.spring[p] == Vec3{});
    if (live) groups.push_back({ps.id[list.first[b]], b, e});
    b = e;
  }
  std::sort(groups.begin(), groups.end(), [](const Group& x, const Group& y) { return x.lo < y.lo; });
  SpringArchive a;
  for (const Group& g : groups)
    for (std::size_t p = g.begin; p < g.end; ++p)
      if (!(list.spring[p] == Vec3{})) {
        a.keys.push_back({g.lo, ps.id[list.second[p]], list.image[p]});
        a.springs.push_back(list.spring[p]);
      }
  if (!std::is_sorted(a.keys.begin(), a.keys.end())) {
    std::vector<std::pair<PairKey, Vec3>> entries;
    for (std::size_t e = 0; e < a.keys.size(); ++e) entries.push_back({a.keys[e], a.springs[e]});
    std::stable_sort(entries.begin(), entries.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
    a.keys.clear(), a.springs.clear();
    for (auto& e : entries) a.keys.push_back(e.first), a.springs.push_back(e.second);
  }
  // Two copies of one pair carry the same spring bits: keep one.
  std::size_t kept = 0;
  for (std::size_t e = 0; e < a.keys.size(); ++e) {
    if (kept > 0 && a.keys[kept - 1] == a.keys[e]) continue;
    a.keys[kept] = a.keys[e], a.springs[kept] = a.springs[e], ++kept;
  }
  a.keys.resize(kept), a.springs.resize(kept);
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

std::uint64_t order_cell(Vec3 x, double cell_m) {
  auto coord = [&](double v) {  // 21 bits per axis, the grid centred on the origin
    return static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(v / cell_m)) + (1 << 20)) &
           0x1FFFFF;
  };
  return coord(x.z) << 42 | coord(x.y) << 21 | coord(x.x);
}

std::vector<std::size_t> spatial_order(const ParticleStore& ps, const NeighborSettings& cfg) {
  const std::size_t n = ps.n_owned;
  std::vector<std::pair<std::uint64_t, std::int64_t>> key(n);
  for (std::size_t k = 0; k < n; ++k) key[k] = {order_cell(ps.position_at_rebuild[k], cfg.cell()), ps.id[k]};
  std::vector<std::size_t> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  std::sort(perm.begin(), perm.end(), [&](std::size_t a, std::size_t b) { return key[a] < key[b]; });
  return perm;
}

}  // namespace sbdem
