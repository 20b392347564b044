// The partition census (src/domain/partition_census.cpp) on a small jittered ring of about
// 4,700 spheres, P = 2 ... 64, sectors (where they fit), METIS and sector x radius:
//  - listed_pairs() finds exactly the pairs an O(N^2) search finds;
//  - every rank owns its share (the owned counts sum to N) and the listed pairs charged to
//    the ranks are the pairs plus the pairs crossing a boundary once more;
//  - the halo is complete: each rank receives at least as many ghosts as a brute-force count
//    of the foreign particles that form a listed pair with one of its own (the particles it
//    must see), and all ranks together not wildly more (sector maps 3x, METIS cells 8x: cells send
//    whole 26-cell neighbourhoods of cells at least one range wide).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <set>
#include <vector>

#include "sbdem/domain/ownership.hpp"
#include "sbdem/domain/partition_census.hpp"

namespace {

using namespace sbdem;

constexpr double kSkin = 0.3e-3, kAMax = 0.8e-3;

struct Ring {
  std::vector<Vec3> x;
  std::vector<double> a;
};

// A cubic lattice of 1.4 mm in 10 mm < r < 25 mm, 0 < z < 8 mm, jittered by a fixed LCG.
Ring ring() {
  Ring out;
  std::uint64_t s = 12345;
  auto u = [&] {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(s >> 11) / 9007199254740992.0;
  };
  const double h = 1.4e-3;
  for (double z = 0.5 * h; z < 8e-3; z += h)
    for (double y = -25e-3; y < 25e-3; y += h)
      for (double x = -25e-3; x < 25e-3; x += h) {
        const double r = std::sqrt(x * x + y * y);
        if (r < 10.5e-3 || r > 24.5e-3) continue;
        out.x.push_back({x + 0.2 * h * (u() - 0.5), y + 0.2 * h * (u() - 0.5), z});
        out.a.push_back(0.5e-3 + (kAMax - 0.5e-3) * u());
      }
  return out;
}

TEST(PartitionCensus, ListedPairsMatchBruteForce) {
  const Ring r = ring();
  const auto pairs = listed_pairs(r.x, r.a, kSkin);
  std::size_t brute = 0;
  for (std::size_t i = 0; i < r.x.size(); ++i)
    for (std::size_t j = i + 1; j < r.x.size(); ++j) {
      const Vec3 d = r.x[i] - r.x[j];
      const double reach = r.a[i] + r.a[j] + kSkin;
      brute += dot(d, d) < reach * reach;
    }
  EXPECT_GT(r.x.size(), 2000u);
  EXPECT_EQ(pairs.size(), brute);
}

TEST(PartitionCensus, HaloCompleteAndCountsAddUp) {
  const Ring r = ring();
  const auto pairs = listed_pairs(r.x, r.a, kSkin);
  const double range = 2.0 * kAMax + kSkin;
  const WedgeTransform full(360.0);
  for (CensusMap map : {CensusMap::sectors, CensusMap::metis, CensusMap::sector_radius})
    for (int p = 2; p <= 64; p *= 2) {
      const PartitionCensus c = take_partition_census(r.x, pairs, full, map, p, range);
      SCOPED_TRACE(std::string(census_map_name(map)) + " on " + std::to_string(p) + " ranks");
      if (!c.feasible) {
        EXPECT_EQ(map, CensusMap::sectors) << c.reason;  // only sectors run out here
        EXPECT_GT(p, 16);
        continue;
      }
      ASSERT_EQ(c.owner.size(), r.x.size());
      std::int64_t owned = 0, listed = 0, cross = 0;
      for (const RankCensus& rc : c.rank) owned += rc.owned, listed += rc.pairs;
      std::vector<std::set<std::uint32_t>> need(p);
      for (const auto& [i, j] : pairs)
        if (c.owner[i] != c.owner[j])
          ++cross, need[c.owner[j]].insert(i), need[c.owner[i]].insert(j);
      EXPECT_EQ(owned, static_cast<std::int64_t>(r.x.size()));
      EXPECT_EQ(listed, static_cast<std::int64_t>(pairs.size()) + cross);
      std::int64_t ghosts = 0, needed = 0;
      for (int q = 0; q < p; ++q) {
        EXPECT_GE(c.rank[q].ghosts, static_cast<std::int64_t>(need[q].size())) << "rank " << q;
        ghosts += c.rank[q].ghosts, needed += static_cast<std::int64_t>(need[q].size());
      }
      EXPECT_LE(ghosts, (map == CensusMap::metis ? 8.0 : 3.0) * needed);
    }
}

}  // namespace
