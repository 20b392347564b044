// The Verlet list against a brute-force O(N^2) contact search, step after step, in a dense
// polydisperse packing collapsing under gravity inside a box: every pair in contact
// (overlap > 0) must be listed, no pair may be listed twice, every wall contact must be in
// that wall's list, and the list is rebuilt exactly when some particle has moved more than
// half the skin since the last rebuild (which is what makes the first property hold).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <unordered_map>
#include <vector>

#include "sbdem/contact/contact_params.hpp"
#include "sbdem/engine/simulation.hpp"
#include "sbdem/particles/sphere.hpp"

namespace {

using namespace sbdem;

constexpr double kDensity = 2000.0;   // kg/m^3
constexpr double kStiffness = 100.0;  // N/m
constexpr int kSide = 8;              // 8^3 = 512 particles
constexpr double kSpacing = 2.45e-3;  // m, lattice spacing (largest diameter 2.4 mm)
constexpr double kSkin = 0.2e-3;      // m
constexpr double kLo = -1.4e-3, kHiXY = 7 * kSpacing + 1.4e-3, kHiZ = 25e-3;  // box, m

struct Packing {
  EngineConfig cfg;
  ParticleStore ps;
  std::vector<Wall> walls;
};

Packing packing() {
  Packing s;
  const double m_mean = sphere_mass(1e-3, kDensity);
  const double eta = damping_from_restitution(kStiffness, 0.875, 0.5 * m_mean);
  s.cfg.contact = {kStiffness, eta, 2.0 / 7.0 * kStiffness, 0.25 * eta, 0.5};
  s.cfg.dt_s = contact_time(kStiffness, eta, 0.5 * m_mean) / 50.0;
  s.cfg.skin_m = kSkin;
  s.cfg.gravity_m_s2 = {0, 0, -9.81};
  s.cfg.friction = true;
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> u01(0.0, 1.0), u(-1.0, 1.0);
  std::int64_t id = 0;
  for (int i = 0; i < kSide; ++i)
    for (int j = 0; j < kSide; ++j)
      for (int k = 0; k < kSide; ++k) {
        const double a = 0.8e-3 + 0.4e-3 * u01(rng);
        const Vec3 x{kSpacing * i + 2e-5 * u(rng), kSpacing * j + 2e-5 * u(rng),
                     kSpacing * k + 2e-5 * u(rng)};
        const Vec3 v{0.2 * u(rng), 0.2 * u(rng), 0.2 * u(rng)};
        const Vec3 w{50.0 * u(rng), 50.0 * u(rng), 50.0 * u(rng)};
        // Ids in a scrambled order, so list order, id order and space order all differ.
        const std::int64_t gid = (id++ * 277) % (kSide * kSide * kSide);
        s.ps.push_back(gid, x, v, w, a, sphere_mass(a, kDensity), Motion::free);
      }
  s.walls = {PlaneWall{{0, 0, kLo}, {0, 0, 1}, {}}, PlaneWall{{0, 0, kHiZ}, {0, 0, -1}, {}},
             PlaneWall{{kLo, 0, 0}, {1, 0, 0}, {}}, PlaneWall{{kHiXY, 0, 0}, {-1, 0, 0}, {}},
             PlaneWall{{0, kLo, 0}, {0, 1, 0}, {}}, PlaneWall{{0, kHiXY, 0}, {0, -1, 0}, {}}};
  return s;
}

std::uint64_t key(std::int64_t lo, std::int64_t hi) {
  return (static_cast<std::uint64_t>(lo) << 32) | static_cast<std::uint64_t>(hi);
}

TEST(Neighbor, VerletListHoldsEveryContactAndRebuildsOnlyWhenNeeded) {
  Packing s = packing();
  const std::size_t n = s.ps.size();
  Simulation sim(MPI_COMM_WORLD, s.cfg, std::move(s.ps), s.walls);
  // Positions at the last rebuild, by id (the engine re-sorts particles at rebuilds).
  std::unordered_map<std::int64_t, Vec3> at_rebuild;
  auto record = [&]() {
    const auto& p = sim.particles();
    for (std::size_t k = 0; k < p.n_owned; ++k) at_rebuild[p.id[k]] = p.position[k];
  };
  record();
  std::int64_t rebuilds = sim.rebuild_count();
  EXPECT_GE(rebuilds, 1);
  const int steps = 6000;
  std::int64_t max_contacts = 0, total_contacts = 0, wall_contacts = 0;
  std::vector<std::uint64_t> listed;
  for (int step = 1; step <= steps; ++step) {
    sim.step();
    const auto& p = sim.particles();
    ASSERT_EQ(p.n_owned, n);
    ASSERT_EQ(p.size(), n);  // one rank, no seam: no ghosts

    // Rebuild iff some particle moved more than skin/2 since the last rebuild.
    double max_disp = 0.0;
    for (std::size_t k = 0; k < n; ++k)
      max_disp = std::max(max_disp, norm(p.position[k] - at_rebuild.at(p.id[k])));
    if (sim.rebuild_count() != rebuilds) {
      ASSERT_EQ(sim.rebuild_count(), rebuilds + 1) << "step " << step;
      EXPECT_GT(max_disp, 0.5 * kSkin)
          << "rebuild at step " << step << " with no particle past skin/2";
      rebuilds = sim.rebuild_count();
      record();
    } else {
      ASSERT_LE(max_disp, 0.5 * kSkin) << "missed rebuild at step " << step;
    }

    // The listed pairs by ids: canonical (lower id first), none twice.
    const PairList& pl = sim.pairs();
    listed.clear();
    for (std::size_t q = 0; q < pl.size(); ++q) {
      const std::int64_t a = p.id[pl.first[q]], b = p.id[pl.second[q]];
      ASSERT_LT(a, b) << "pair " << q << " not in canonical orientation, step " << step;
      listed.push_back(key(a, b));
    }
    std::sort(listed.begin(), listed.end());
    ASSERT_TRUE(std::adjacent_find(listed.begin(), listed.end()) == listed.end())
        << "a pair is listed twice at step " << step;

    // Brute force: every pair in contact is listed.
    std::int64_t contacts = 0;
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = i + 1; j < n; ++j) {
        const double reach = p.radius[i] + p.radius[j];
        if (norm2(p.position[i] - p.position[j]) >= reach * reach) continue;
        ++contacts;
        const std::int64_t a = std::min(p.id[i], p.id[j]), b = std::max(p.id[i], p.id[j]);
        ASSERT_TRUE(std::binary_search(listed.begin(), listed.end(), key(a, b)))
            << "contact " << a << "-" << b << " missing from the Verlet list at step " << step;
      }
    max_contacts = std::max(max_contacts, contacts);
    total_contacts += contacts;

    // Every wall contact is in its wall's list.
    for (std::size_t w = 0; w < s.walls.size(); ++w) {
      const auto& wl = sim.wall_contacts()[w].particle;
      for (std::size_t k = 0; k < n; ++k) {
        const double gap =
            std::visit([&](const auto& wall) { return wall.hit(p.position[k]).gap_m; }, s.walls[w]);
        if (gap >= p.radius[k]) continue;
        ++wall_contacts;
        ASSERT_TRUE(std::find(wl.begin(), wl.end(), static_cast<std::uint32_t>(k)) != wl.end())
            << "wall " << w << " contact of particle " << p.id[k] << " not listed at step " << step;
      }
    }
  }
  const std::int64_t rebuilds_in_run = sim.rebuild_count() - 1;  // the first one is at construction
  std::printf(
      "%zu particles, %d steps: contacts per step mean %.1f max %lld, wall contacts per step "
      "%.1f,\n"
      "  %lld rebuilds (one per %.1f steps), %zu listed pairs at the end\n",
      n, steps, static_cast<double>(total_contacts) / steps, static_cast<long long>(max_contacts),
      static_cast<double>(wall_contacts) / steps, static_cast<long long>(rebuilds_in_run),
      static_cast<double>(steps) / std::max<std::int64_t>(rebuilds_in_run, 1), sim.pairs().size());
  RecordProperty("rebuilds", std::to_string(rebuilds_in_run));
  EXPECT_GT(max_contacts, static_cast<std::int64_t>(n));  // a dense packing, not a gas
  EXPECT_GE(rebuilds_in_run, 10);                         // the list did have to follow the motion
  EXPECT_LT(rebuilds_in_run, steps / 5);                  // ... but not every step
}

}  // namespace
