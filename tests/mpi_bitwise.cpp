// The guarantee of the MPI decomposition: a run gives the same bits on any rank count.
// A small split-bottom cell goes through the whole protocol (frictionless settling, gluing
// of the wall shells, shear with friction and rotation, crossings of the periodic seam and
// of rank boundaries) on all ranks of MPI_COMM_WORLD, with sectors and with METIS parts;
// rank 0 repeats it alone on MPI_COMM_SELF. Every state field of every particle (by id) and
// every tangential spring (by pair key) must be bitwise equal. Registered at 1-4 ranks.
// With each contact law (Hooke; Hertz-Mindlin, E = 1e6 Pa, nu = 0.3), and with rolling
// resistance (Hooke, mu_r = 0.1: the rolling angles by pair key too).
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cstring>
#include <vector>

#include "sbdem/geometry/split_bottom.hpp"
#include "sbdem/protocol/setup.hpp"
#include "support/sheared_cell.hpp"

namespace {

using namespace sbdem;

Scene small_cell(ContactLawKind law, double mu_r) {
  Scene s;
  s.material.contact_law = law;
  s.material.rolling_friction = mu_r;
  s.material.youngs_modulus_Pa = 1e6;  // Hertz-Mindlin: t_c, and so the steps' simulated time,
  s.material.impact_speed_m_s = 0.3;   // close to Hooke's (dt 1.3e-5 s, 1.24e-5 s)
  s.kind = SceneKind::split_bottom;
  s.seed = 11;
  s.geometry = {0.010, 0.030, 0.040, 90.0, 0.5, 0.010};  // fast rotation: many crossings
  s.particles.count = 900;
  return s;
}

struct Gathered {
  std::vector<unsigned char> state;  // rows by id, ParticleStore::state_bytes() each
  std::vector<PairKey> keys;
  std::vector<Vec3> springs;
  std::vector<Vec3> rolling;  // (rolling resistance on) the rolling angles by key
};

// One pair's history as gathered: key, spring, rolling angle (zero without rolling).
struct Entry {
  PairKey key;
  Vec3 spring, rolling;
};

Gathered run(MPI_Comm comm, DecompositionKind kind, ContactLawKind law, double mu_r) {
  const Scene s = small_cell(law, mu_r);
  EngineConfig cfg = engine_config(s, derive_parameters(s));
  cfg.decomposition = kind;
  const auto owned_sim = sbdem::testing::sheared_cell(comm, s, cfg, 1500, 1500);
  const Simulation& sim = *owned_sim;
  // Gather the state rows and springs to rank 0 of comm.
  const ParticleStore& ps = sim.particles();
  const std::size_t sb = ParticleStore::state_bytes();
  std::vector<unsigned char> mine(ps.n_owned * sb);
  for (std::size_t k = 0; k < ps.n_owned; ++k) ps.pack_state(k, mine.data() + k * sb);
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  auto gather = [&](const void* data, int bytes) {
    std::vector<int> counts(size), displ(size + 1, 0);
    MPI_Gather(&bytes, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, comm);
    for (int q = 0; q < size; ++q) displ[q + 1] = displ[q] + counts[q];
    std::vector<unsigned char> all(rank == 0 ? displ[size] : 0);
    MPI_Gatherv(data, bytes, MPI_BYTE, all.data(), counts.data(), displ.data(), MPI_BYTE, 0, comm);
    return all;
  };
  Gathered g;
  const std::vector<unsigned char> rows = gather(mine.data(), static_cast<int>(mine.size()));
  const SpringArchive springs = sim.contact_history().pairs;
  const bool rolling = !springs.rolling.empty();
  std::vector<Entry> mine_entries(springs.keys.size());  // zero-initialised: padding defined
  std::memset(static_cast<void*>(mine_entries.data()), 0, mine_entries.size() * sizeof(Entry));
  for (std::size_t e = 0; e < springs.keys.size(); ++e) {
    mine_entries[e].key = springs.keys[e], mine_entries[e].spring = springs.springs[e];
    if (rolling) mine_entries[e].rolling = springs.rolling[e];
  }
  const std::vector<unsigned char> all_springs =
      gather(mine_entries.data(), static_cast<int>(mine_entries.size() * sizeof(Entry)));
  if (rank != 0) return g;
  g.state.resize(rows.size());
  for (std::size_t r = 0; r < rows.size() / sb; ++r) {
    std::int64_t id;
    std::memcpy(&id, rows.data() + r * sb, sizeof(id));  // id is the first field of the list
    std::memcpy(g.state.data() + static_cast<std::size_t>(id) * sb, rows.data() + r * sb, sb);
  }
  std::vector<Entry> entries(all_springs.size() / sizeof(Entry));
  std::memcpy(static_cast<void*>(entries.data()), all_springs.data(), all_springs.size());
  std::sort(entries.begin(), entries.end(),
            [](const auto& a, const auto& b) { return a.key < b.key; });
  for (std::size_t e = 0; e < entries.size(); ++e) {
    if (e > 0 && entries[e].key == entries[e - 1].key) {  // one pair on two ranks: same bits
      EXPECT_EQ(std::memcmp(&entries[e].spring, &entries[e - 1].spring, sizeof(Vec3)), 0);
      EXPECT_EQ(std::memcmp(&entries[e].rolling, &entries[e - 1].rolling, sizeof(Vec3)), 0);
      continue;
    }
    g.keys.push_back(entries[e].key);
    g.springs.push_back(entries[e].spring);
    if (rolling) g.rolling.push_back(entries[e].rolling);
  }
  return g;
}

void expect_same_bits(DecompositionKind kind, ContactLawKind law = ContactLawKind::hooke,
                      double mu_r = 0.0) {
  const Gathered world = run(MPI_COMM_WORLD, kind, law, mu_r);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (rank != 0) return;
  const Gathered alone = run(MPI_COMM_SELF, kind, law, mu_r);
  ASSERT_EQ(world.state.size(), alone.state.size());
  const std::size_t sb = ParticleStore::state_bytes();
  std::size_t differing = 0;
  for (std::size_t r = 0; r < world.state.size() / sb; ++r)
    differing += std::memcmp(world.state.data() + r * sb, alone.state.data() + r * sb, sb) != 0;
  EXPECT_EQ(differing, 0u) << "particles whose state differs from the single-rank run";
  ASSERT_EQ(world.keys.size(), alone.keys.size());
  EXPECT_GT(world.keys.size(), 100u) << "too few frictional contacts to test the springs";
  EXPECT_TRUE(world.keys == alone.keys);
  EXPECT_EQ(
      std::memcmp(world.springs.data(), alone.springs.data(), world.springs.size() * sizeof(Vec3)),
      0);
  ASSERT_EQ(world.rolling.size(), mu_r > 0.0 ? world.keys.size() : 0u);
  ASSERT_EQ(alone.rolling.size(), world.rolling.size());
  EXPECT_EQ(
      std::memcmp(world.rolling.data(), alone.rolling.data(), world.rolling.size() * sizeof(Vec3)),
      0)
      << "rolling angles";
}

TEST(Bitwise, SectorsMatchSingleRank) {
  expect_same_bits(DecompositionKind::sectors);
}
TEST(Bitwise, MetisMatchesSingleRank) {
  expect_same_bits(DecompositionKind::metis);
}
TEST(Bitwise, HertzMindlinSectorsMatchSingleRank) {
  expect_same_bits(DecompositionKind::sectors, ContactLawKind::hertz_mindlin);
}
TEST(Bitwise, RollingSectorsMatchSingleRank) {
  expect_same_bits(DecompositionKind::sectors, ContactLawKind::hooke, 0.1);
}
TEST(Bitwise, RollingMetisMatchesSingleRank) {
  expect_same_bits(DecompositionKind::metis, ContactLawKind::hooke, 0.1);
}

}  // namespace
