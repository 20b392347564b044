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
#include <stdexcept>
#include <tuple>
#include <utility>

#include "sbdem/core/lanes.hpp"

// Pack-valued helpers below are only ever inlined into the flatten entry points.
#pragma GCC diagnostic ignored "-Wpsabi"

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
    return OrderKey{order_cell(ps.position_at_rebuild[k], cell), ps.id[k],
                    static_cast<std::uint32_t>(k)};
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

// What the search needs of the particles, in cell order (structure of arrays: packs load
// them), padded with kPad entries far away so a pack may read past the last cell.
constexpr std::size_t kPad = 8;
struct Items {
  std::vector<double> x, y, z, radius;  // m, bin positions
  std::vector<std::int64_t> id;
  std::vector<std::uint32_t> local;
  std::vector<std::uint8_t> free, ghost;
};

Items make_items(const ParticleStore& ps, const std::vector<Vec3>& pos, const CellGrid& g) {
  const std::size_t n = g.items.size();
  Items it;
  it.x.assign(n + kPad, 1e300), it.y.assign(n + kPad, 1e300), it.z.assign(n + kPad, 1e300);
  it.radius.assign(n + kPad, 0.0);
  it.id.resize(n), it.local.resize(n), it.free.resize(n), it.ghost.resize(n);
  for (std::size_t s = 0; s < n; ++s) {
    const std::uint32_t k = g.items[s];
    it.x[s] = pos[k].x, it.y[s] = pos[k].y, it.z[s] = pos[k].z, it.radius[s] = ps.radius[k];
    it.id[s] = ps.id[k], it.local[s] = k;
    it.free[s] = ps.motion[k] == kFree, it.ghost[s] = k >= ps.n_owned;
  }
  return it;
}

// Pairs of item a with items [b0, b1) closer than their reach plus the skin, listed (in
// canonical orientation) unless both are copies of one particle, both ghosts or both
// prescribed. The distance test runs W items at a time; its operations per lane are those of
// the scalar test, and do not depend on which of the two is a (the result is symmetric).
template <int W>
void pairs_in_range(const Items& it, std::uint32_t a, std::uint32_t b0, std::uint32_t b1,
                    double skin, const std::vector<std::int8_t>& shift,
                    std::vector<Candidate>& out) {
  using P = Pack<W>;
  P xa, ya, za, ra, sk;
  for (int l = 0; l < W; ++l)
    xa[l] = it.x[a], ya[l] = it.y[a], za[l] = it.z[a], ra[l] = it.radius[a], sk[l] = skin;
  for (std::uint32_t b = b0; b < b1; b += W) {
    const P dx = xa - load_pack<W>(&it.x[b]), dy = ya - load_pack<W>(&it.y[b]);
    const P dz = za - load_pack<W>(&it.z[b]);
    const P reach = (ra + load_pack<W>(&it.radius[b])) + sk;
    const auto near = dx * dx + dy * dy + dz * dz < reach * reach;
    unsigned bits = 0;
    for (int l = 0; l < W; ++l) bits |= static_cast<unsigned>(near[l] != 0) << l;
    if (b1 - b < static_cast<std::uint32_t>(W)) bits &= (1u << (b1 - b)) - 1u;
    for (; bits != 0; bits &= bits - 1) {
      const std::uint32_t c = b + static_cast<std::uint32_t>(__builtin_ctz(bits));
      if (it.id[a] == it.id[c] || (it.ghost[a] && it.ghost[c]) || !(it.free[a] || it.free[c]))
        continue;
      const bool a_lo = it.id[a] < it.id[c];
      const std::uint32_t lo = it.local[a_lo ? a : c], hi = it.local[a_lo ? c : a];
      out.push_back({lo, hi, static_cast<std::int8_t>(shift[hi] - shift[lo])});
    }
  }
}

// All pairs within range, each found once: for every item, the rest of its cell and the
// forward half of the 26 neighbours (rows of three cells along x are contiguous in cell order).
template <int W>
void search(const Items& it, const CellGrid& g, double skin, const std::vector<std::int8_t>& shift,
            std::vector<Candidate>& out) {
  auto cell = [&](int ix, int iy, int iz) {
    return (static_cast<std::size_t>(iz) * g.ny + iy) * g.nx + ix;
  };
  for (int iz = 0; iz < g.nz; ++iz)
    for (int iy = 0; iy < g.ny; ++iy)
      for (int ix = 0; ix < g.nx; ++ix) {
        const std::size_t c = cell(ix, iy, iz);
        const int x0 = std::max(ix - 1, 0), x1 = std::min(ix + 1, g.nx - 1);
        for (std::uint32_t a = g.start[c]; a < g.start[c + 1]; ++a) {
          pairs_in_range<W>(it, a, a + 1, g.start[cell(x1, iy, iz) + 1], skin, shift, out);
          if (iy + 1 < g.ny)
            pairs_in_range<W>(it, a, g.start[cell(x0, iy + 1, iz)],
                              g.start[cell(x1, iy + 1, iz) + 1], skin, shift, out);
          if (iz + 1 < g.nz)
            for (int y = std::max(iy - 1, 0); y <= std::min(iy + 1, g.ny - 1); ++y)
              pairs_in_range<W>(it, a, g.start[cell(x0, y, iz + 1)],
                                g.start[cell(x1, y, iz + 1) + 1], skin, shift, out);
        }
      }
}

// One entry per instruction set (a portable build, pack.hpp: the baseline only).
#if SBDEM_LANES_X86
__attribute__((target("avx512f,avx512dq,avx512vl"), flatten)) void search_avx512(
    const Items& it, const CellGrid& g, double skin, const std::vector<std::int8_t>& shift,
    std::vector<Candidate>& out) {
  search<8>(it, g, skin, shift, out);
}
__attribute__((target("avx2"), flatten)) void search_avx2(const Items& it, const CellGrid& g,
                                                          double skin,
                                                          const std::vector<std::int8_t>& shift,
                                                          std::vector<Candidate>& out) {
  search<4>(it, g, skin, shift, out);
}
#endif
__attribute__((flatten)) void search_baseline(const Items& it, const CellGrid& g, double skin,
                                              const std::vector<std::int8_t>& shift,
                                              std::vector<Candidate>& out) {
  search<2>(it, g, skin, shift, out);
}

// Each row by (second's id, image), in place: rows are short (the partners of one particle),
// and every row's keys are distinct, so the order is the one a full sort gives.
void sort_row(const ParticleStore& ps, PairListData& list, std::uint32_t b, std::uint32_t e) {
  for (std::uint32_t i = b + 1; i < e; ++i) {
    const std::uint32_t second = list.second[i];
    const std::int8_t image = list.image[i];
    const auto key = std::pair(ps.id[second], image);
    std::uint32_t j = i;
    for (; j > b && key < std::pair(ps.id[list.second[j - 1]], list.image[j - 1]); --j) {
      list.second[j] = list.second[j - 1];
      list.image[j] = list.image[j - 1];
    }
    list.second[j] = second;
    list.image[j] = image;
  }
}

// All pairs within range, each found once, then put in list order straight into the list's
// first/second/image: grouped by first in row order (a counting sort), by (id, image) of
// second within a group. Work arrays are sized from the last list (no doubling growth), and
// the search's items are freed before the sort's arrays exist: the rebuild's peak is what
// stays resident in the heap.
void list_pairs(const ParticleStore& ps, const std::vector<Vec3>& pos,
                const std::vector<std::int8_t>& shift, const NeighborSettings& cfg,
                const CellGrid& g, PairListData& list) {
  std::vector<Candidate> found;
  found.reserve(std::max(6 * ps.size(), list.size() + list.size() / 8) + 64);
  {
    const Items items = make_items(ps, pos, g);
    switch (simd_level()) {
#if SBDEM_LANES_X86
      case SimdLevel::avx512:
        search_avx512(items, g, cfg.skin_m, shift, found);
        break;
      case SimdLevel::avx2:
        search_avx2(items, g, cfg.skin_m, shift, found);
        break;
#endif
      default:  // sse2, or generic in a portable build
        search_baseline(items, g, cfg.skin_m, shift, found);
        break;
    }
  }
  const std::vector<std::uint32_t> order = row_order(ps, cfg.cell());
  std::vector<std::uint32_t> row_of(ps.size()), begin(ps.size() + 1, 0);
  for (std::size_t r = 0; r < order.size(); ++r) row_of[order[r]] = static_cast<std::uint32_t>(r);
  for (const Candidate& f : found) ++begin[row_of[f.first] + 1];
  std::partial_sum(begin.begin(), begin.end(), begin.begin());
  const std::size_t np = found.size();
  list.first.resize(np);
  list.second.resize(np);
  list.image.resize(np);
  std::vector<std::uint32_t>& fill = row_of;  // row_of is not needed once each pair has its slot
  for (Candidate& f : found) f.first = row_of[f.first];  // the row, then the slot, in place
  for (std::size_t r = 0; r < order.size(); ++r) fill[r] = begin[r];
  for (const Candidate& f : found) {
    const std::uint32_t at = fill[f.first]++;
    list.first[at] = order[f.first];
    list.second[at] = f.second;
    list.image[at] = f.image;
  }
  for (std::size_t r = 0; r < order.size(); ++r) sort_row(ps, list, begin[r], begin[r + 1]);
}

}  // namespace

// Incidence rows of owned particles, each sorted by (partner id, image seen from the row).
// A row holds first the sides where the particle is second (lower-id partners; sorted here)
// and then those where it is first (higher-id partners: its pairs, already in that order).
void build_incidence_rows(const ParticleStore& ps, const PairList& list, IncidenceRows& rows) {
  const std::size_t n_owned = ps.n_owned;
  std::vector<std::uint32_t> n_low(n_owned, 0);
  rows.begin.assign(n_owned + 1, 0);
  for (std::size_t p = 0; p < list.size(); ++p) {
    if (list.first[p] < n_owned) ++rows.begin[list.first[p] + 1];
    if (list.second[p] < n_owned) ++rows.begin[list.second[p] + 1], ++n_low[list.second[p]];
  }
  std::partial_sum(rows.begin.begin(), rows.begin.end(), rows.begin.begin());
  rows.side.resize(rows.begin[n_owned]);
  std::vector<std::uint32_t> low(rows.begin.begin(), rows.begin.end() - 1), high(low);
  for (std::size_t k = 0; k < n_owned; ++k) high[k] += n_low[k];
  for (std::size_t p = 0; p < list.size(); ++p) {
    if (list.first[p] < n_owned)
      rows.side[high[list.first[p]]++] = static_cast<std::uint32_t>(2 * p);
    if (list.second[p] < n_owned)
      rows.side[low[list.second[p]]++] = static_cast<std::uint32_t>(2 * p + 1);
  }
  auto partner_key = [&](std::uint32_t side) {  // an odd side: the partner is first
    const std::size_t p = side / 2;
    return std::pair<std::int64_t, int>(ps.id[list.first[p]], -list.image[p]);
  };
  for (std::size_t k = 0; k < n_owned; ++k) {
    auto b = rows.side.begin() + rows.begin[k];
    std::sort(b, b + n_low[k],
              [&](std::uint32_t x, std::uint32_t y) { return partner_key(x) < partner_key(y); });
  }
}

void SideForces::throw_not_kept() {
  throw std::logic_error(
      "the pair forces were not kept (EngineConfig::store_pair_forces is off: no averaging)");
}

void build_pair_list(const ParticleStore& ps, const std::vector<Vec3>& bin_position,
                     const std::vector<std::int8_t>& image_shift, const NeighborSettings& cfg,
                     const WedgeTransform& wedge, PairList& list) {
  const std::size_t n = ps.size();
  CellGrid grid = make_grid(bin_position, n, cfg.cell());
  fill_grid(grid, bin_position, n);
  list_pairs(ps, bin_position, image_shift, cfg, grid, list);
  const std::size_t np = list.size();
  list.spring.assign(np, Vec3{});  // contact/history.hpp restores them by key
  if (list.keeps_forces)
    list.force.assign(np, Vec3{});
  else
    std::vector<Vec3>().swap(list.force);
  list.touching.assign(np, 1);  // the first pass clears what is not in contact
  list.wedge = wedge;
  const Vec3 e_x = wedge.apply(1, Vec3{1.0, 0.0, 0.0});  // exactly (cos, sin, 0)
  list.rot_cos = e_x.x, list.rot_sin = e_x.y;
}

std::uint64_t order_cell(Vec3 x, double cell_m) {
  auto coord = [&](double v) {  // 21 bits per axis, the grid centred on the origin
    return static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(v / cell_m)) +
                                      (1 << 20)) &
           0x1FFFFF;
  };
  auto spread = [](std::uint64_t v) {  // bit b of v to bit 3b
    v = (v | v << 32) & 0x1F00000000FFFFull;
    v = (v | v << 16) & 0x1F0000FF0000FFull;
    v = (v | v << 8) & 0x100F00F00F00F00Full;
    v = (v | v << 4) & 0x10C30C30C30C30C3ull;
    v = (v | v << 2) & 0x1249249249249249ull;
    return v;
  };
  return spread(coord(x.z)) << 2 | spread(coord(x.y)) << 1 | spread(coord(x.x));  // Z order
}

std::vector<std::size_t> spatial_order(const ParticleStore& ps, const NeighborSettings& cfg) {
  const std::size_t n = ps.n_owned;
  std::vector<std::pair<std::uint64_t, std::int64_t>> key(n);
  for (std::size_t k = 0; k < n; ++k)
    key[k] = {order_cell(ps.position_at_rebuild[k], cfg.cell()), ps.id[k]};
  std::vector<std::size_t> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  std::sort(perm.begin(), perm.end(),
            [&](std::size_t a, std::size_t b) { return key[a] < key[b]; });
  return perm;
}

}  // namespace sbdem
