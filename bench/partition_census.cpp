// partition_census: the decomposition counts of the scaling model (docs/SCALING.md) for a
// packing and a list of rank counts, from the partition alone (sbdem's own ownership maps
// and ghost rule, src/domain/partition_census.cpp); no MPI, no run.
//
//   partition_census PACKING [--n N] [--ranks "2 4 8"] [--maps sectors,metis,sector_radius]
//                    [--skin M]
//
// PACKING: a LAMMPS data file (bench/make_packing.py, the peers' settled_N37000.data.gz).
// --n N replicates it to about N particles the way make_packing.py scales the ring (radii
// times s, same height): a box of the packing's bulk (x in [-12.5, 12.5] mm, y in [15, 40] mm
// of the bench ring, every height) is tiled over the scaled annulus, keeping the particles
// whose centres lie inside it (no settling: counts only). One JSON line per map and P:
// owned, ghosts, sent records, peers and listed pairs per rank (mean and max), the bytes per
// step of Domain::update_ghosts (kGhostRecordBytes a ghost) and of a rebuild.
#include "sbdem/domain/partition_census.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "sbdem/domain/domain.hpp"
#include "sbdem/io/lammps_data.hpp"

namespace {

using namespace sbdem;

constexpr double kRi = 7.35e-3, kRo = 55.0e-3;               // the bench ring's radii
constexpr double kBx0 = -12.5e-3, kBy0 = 15e-3, kB = 25e-3;  // the tile, a box of its bulk

struct Packing {
  std::vector<Vec3> x;
  std::vector<double> a;
};

Packing tile(const Packing& in, double s) {
  Packing box, out;
  for (std::size_t k = 0; k < in.x.size(); ++k) {
    const Vec3 p = in.x[k];
    if (p.x >= kBx0 && p.x < kBx0 + kB && p.y >= kBy0 && p.y < kBy0 + kB)
      box.x.push_back({p.x - kBx0, p.y - kBy0, p.z}), box.a.push_back(in.a[k]);
  }
  const double ri = kRi * s, ro = kRo * s;
  const int n = static_cast<int>(std::ceil(ro / kB));
  for (int iy = -n; iy < n; ++iy)
    for (int ix = -n; ix < n; ++ix)
      for (std::size_t k = 0; k < box.x.size(); ++k) {
        const Vec3 p{box.x[k].x + ix * kB, box.x[k].y + iy * kB, box.x[k].z};
        const double r = std::sqrt(p.x * p.x + p.y * p.y);
        if (r >= ri + box.a[k] && r <= ro - box.a[k]) out.x.push_back(p), out.a.push_back(box.a[k]);
      }
  return out;
}

Packing replicate(const Packing& in, double target) {
  double s = std::sqrt(target / static_cast<double>(in.x.size()));
  Packing out = tile(in, s);
  for (int it = 0; it < 3; ++it) {  // the annulus' area is s^2 times the bench ring's
    s *= std::sqrt(target / static_cast<double>(out.x.size()));
    out = tile(in, s);
  }
  std::fprintf(stderr, "partition_census: %zu particles, radii scaled by %.4f\n", out.x.size(), s);
  return out;
}

std::string arg(int argc, char** argv, const std::string& name, const std::string& fallback) {
  for (int i = 2; i + 1 < argc; ++i)
    if (argv[i] == name) return argv[i + 1];
  return fallback;
}

void report(const PartitionCensus& c, CensusMap map, int p, std::size_t n, std::size_t pairs,
            double range) {
  std::printf("{\"n\": %zu, \"map\": \"%s\", \"ranks\": %d, \"range_m\": %.6g, \"feasible\": %s", n,
              census_map_name(map), p, range, c.feasible ? "true" : "false");
  std::printf(", \"listed_pairs\": %zu", pairs);
  std::printf(", \"n_theta\": %d, \"n_r\": %d", c.n_theta, c.n_r);
  if (!c.feasible) {
    std::printf(", \"reason\": \"%s\"}\n", c.reason.c_str());
    return;
  }
  auto stat = [&](const char* name, auto get) {
    double sum = 0.0, mx = 0.0;
    for (const RankCensus& r : c.rank) sum += get(r), mx = std::max(mx, double(get(r)));
    std::printf(", \"%s_mean\": %.6g, \"%s_max\": %.6g", name, sum / p, name, mx);
  };
  stat("owned", [](const RankCensus& r) { return r.owned; });
  stat("pairs", [](const RankCensus& r) { return r.pairs; });
  stat("ghosts", [](const RankCensus& r) { return r.ghosts; });
  stat("sent", [](const RankCensus& r) { return r.sent; });
  stat("send_peers", [](const RankCensus& r) { return r.send_peers; });
  stat("recv_peers", [](const RankCensus& r) { return r.recv_peers; });
  std::printf(", \"ghost_record_bytes\": %zu, \"rebuild_record_bytes\": %zu}\n",
              Domain::kGhostRecordBytes, ParticleStore::state_bytes() + 1);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr,
                 "usage: partition_census PACKING [--n N] [--ranks LIST] [--maps LIST] "
                 "[--skin M]\n");
    return 2;
  }
  const ImportedPacking imp = read_lammps_data(argv[1]);
  Packing pk{imp.particles.position, imp.particles.radius};
  const double n_target = std::atof(arg(argc, argv, "--n", "0").c_str());
  if (n_target > 0) pk = replicate(pk, n_target);
  const double skin = std::atof(arg(argc, argv, "--skin", "0.44e-3").c_str());
  const double range = 2.0 * *std::max_element(pk.a.begin(), pk.a.end()) + skin;  // Simulation's
  const auto pairs = listed_pairs(pk.x, pk.a, skin);
  std::fprintf(stderr, "partition_census: %zu listed pairs (%.2f per particle)\n", pairs.size(),
               static_cast<double>(pairs.size()) / pk.x.size());
  const WedgeTransform ring(360.0);
  std::vector<CensusMap> maps;
  std::istringstream ms(arg(argc, argv, "--maps", "sectors,metis,sector_radius"));
  for (std::string m; std::getline(ms, m, ',');)
    maps.push_back(m == "sectors" ? CensusMap::sectors
                   : m == "metis" ? CensusMap::metis
                                  : CensusMap::sector_radius);
  std::istringstream rs(arg(argc, argv, "--ranks", "2 4 8 16 32 64"));
  for (int p; rs >> p;)
    for (CensusMap m : maps)
      report(take_partition_census(pk.x, pairs, ring, m, p, range), m, p, pk.x.size(), pairs.size(),
             range);
  return 0;
}
