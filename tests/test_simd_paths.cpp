// The pair and wall passes run the contact kernel over packs of 2, 4 or 8 contacts (SSE2,
// AVX2, AVX-512, chosen at run time). Every lane does the scalar kernel's IEEE operations,
// so every width must give the same bits: a small split-bottom cell (90-degree wedge, so
// seam pairs too) settles without friction, then shears with friction and rotating walls,
// once per width this CPU has; every state field of every particle, every spring and the
// energy ledger (the passes' dissipation and wall work) must be bitwise equal to the SSE2 run.
// A portable build (pack.hpp: aarch64, or SBDEM_SIMD=generic) has one path, generic: its run
// prints the reference cell's digest (a hash of those bits), which tools/cross_test compares
// with the digest of the x86 build (the same bits across builds and machines).
// With each contact law (Hooke; Hertz-Mindlin, E = 1e6 Pa, impact speed 0.3 m/s), and with
// each law plus rolling resistance (mu_r 0.1, 0.05: the rolling angles compared too).
// (Exact comparison: a regression check, no tolerance.)
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <vector>

#include "sbdem/contact/pair_forces.hpp"
#include "sbdem/geometry/split_bottom.hpp"
#include "sbdem/protocol/setup.hpp"
#include "support/sheared_cell.hpp"

namespace {

using namespace sbdem;

struct Result {
  std::vector<unsigned char> state;  // rows by id
  SpringArchive springs;
  std::vector<Vec3> forces;  // by id
  EnergyLedger ledger;       // the energy figures of the contact passes, summed in list order
};

Result run(SimdLevel level, bool store_pair_forces = true, bool look_every_step = false,
           ContactLawKind law = ContactLawKind::hooke, double mu_r = 0.0) {
  set_simd_level(level);
  Scene s;
  s.material.contact_law = law;
  s.material.rolling_friction = mu_r;
  s.material.youngs_modulus_Pa = 1e6, s.material.impact_speed_m_s = 0.3;  // (Hertz-Mindlin)
  s.kind = SceneKind::split_bottom;
  s.seed = 5;
  s.geometry = {0.010, 0.030, 0.040, 90.0, 0.5, 0.010};
  s.particles.count = 900;
  EngineConfig cfg = engine_config(s, derive_parameters(s));
  cfg.store_pair_forces = store_pair_forces;
  const auto sim = sbdem::testing::sheared_cell(MPI_COMM_SELF, s, cfg, 1500, 1000, look_every_step);
  const ParticleStore& ps = sim->particles();
  const std::size_t sb = ParticleStore::state_bytes();
  Result r;
  r.state.resize(ps.n_owned * sb);
  r.forces.resize(ps.n_owned);
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    ps.pack_state(k, r.state.data() + static_cast<std::size_t>(ps.id[k]) * sb);
    r.forces[static_cast<std::size_t>(ps.id[k])] = ps.force[k];
  }
  r.springs = sim->contact_history().pairs;
  r.ledger = sim->energy_ledger();
  set_simd_level(best_simd_level());
  return r;
}

// The narrowest path of this build: sse2 on x86-64, generic in a portable build.
SimdLevel reference_level() {
  return SBDEM_LANES_X86 ? SimdLevel::sse2 : SimdLevel::generic;
}

// FNV-1a, 64 bits, over the bytes of a run's result (state rows, forces, spring keys and
// springs, ledger), in that order.
std::uint64_t digest(const Result& r) {
  std::uint64_t h = 0xcbf29ce484222325u;
  auto add = [&h](const void* data, std::size_t bytes) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t k = 0; k < bytes; ++k) h = (h ^ p[k]) * 0x100000001b3u;
  };
  add(r.state.data(), r.state.size());
  add(r.forces.data(), r.forces.size() * sizeof(Vec3));
  for (const PairKey& k : r.springs.keys) {  // by field: PairKey has padding
    add(&k.lo, sizeof k.lo), add(&k.hi, sizeof k.hi), add(&k.image, sizeof k.image);
  }
  add(r.springs.springs.data(), r.springs.springs.size() * sizeof(Vec3));
  add(&r.ledger, sizeof(EnergyLedger));
  return h;
}

// The lines tools/cross_test reads: the same on every build and machine.
TEST(SimdPaths, DigestOfTheReferenceCell) {
  const Result ref = run(reference_level());
  std::printf("reference cell digest: %016llx (%s, %zu particles, %zu springs)\n",
              static_cast<unsigned long long>(digest(ref)), simd_name(reference_level()),
              ref.forces.size(), ref.springs.keys.size());
}
// The same cell with Hertz-Mindlin (its dt and equivalent k_n come from std::pow).
TEST(SimdPaths, DigestOfTheReferenceCellWithHertzMindlin) {
  const Result ref = run(reference_level(), true, false, ContactLawKind::hertz_mindlin);
  std::printf("hertz-mindlin cell digest: %016llx (%s, %zu particles, %zu springs)\n",
              static_cast<unsigned long long>(digest(ref)), simd_name(reference_level()),
              ref.forces.size(), ref.springs.keys.size());
}

void expect_every_width_same_bits(ContactLawKind law, double mu_r = 0.0,
                                  std::size_t more_springs_than = 100) {
  const Result ref = run(reference_level(), true, false, law, mu_r);
  if (mu_r > 0.0) {
    EXPECT_EQ(ref.springs.rolling.size(), ref.springs.keys.size());
  }
  EXPECT_GT(ref.springs.keys.size(), more_springs_than)
      << "too few frictional contacts to test the springs";
  for (SimdLevel level : {SimdLevel::avx2, SimdLevel::avx512}) {
    if (static_cast<int>(best_simd_level()) < static_cast<int>(level)) {
      std::printf("%s: not in this build or on this CPU, skipped\n", simd_name(level));
      continue;
    }
    const Result r = run(level, true, false, law, mu_r);
    ASSERT_EQ(r.state.size(), ref.state.size());
    EXPECT_EQ(std::memcmp(r.state.data(), ref.state.data(), r.state.size()), 0) << simd_name(level);
    EXPECT_EQ(std::memcmp(r.forces.data(), ref.forces.data(), r.forces.size() * sizeof(Vec3)), 0)
        << simd_name(level);
    ASSERT_TRUE(r.springs.keys == ref.springs.keys) << simd_name(level);
    EXPECT_EQ(std::memcmp(r.springs.springs.data(), ref.springs.springs.data(),
                          r.springs.springs.size() * sizeof(Vec3)),
              0)
        << simd_name(level);
    ASSERT_EQ(r.springs.rolling.size(), ref.springs.rolling.size());
    EXPECT_EQ(std::memcmp(r.springs.rolling.data(), ref.springs.rolling.data(),
                          r.springs.rolling.size() * sizeof(Vec3)),
              0)
        << simd_name(level) << ": rolling angles";
    EXPECT_EQ(std::memcmp(&r.ledger, &ref.ledger, sizeof(EnergyLedger)), 0) << simd_name(level);
    EXPECT_GT(r.ledger.dissipated_sliding_J, 0.0) << "no sliding: the ledger test is empty";
    std::printf("%s: %zu particles, %zu springs, same bits as %s\n", simd_name(level),
                r.forces.size(), r.springs.keys.size(), simd_name(reference_level()));
  }
}

TEST(SimdPaths, EveryPackWidthGivesTheSameBits) {
  expect_every_width_same_bits(ContactLawKind::hooke);
}
TEST(SimdPaths, EveryPackWidthGivesTheSameBitsWithHertzMindlin) {
  expect_every_width_same_bits(ContactLawKind::hertz_mindlin);
}
TEST(SimdPaths, EveryPackWidthGivesTheSameBitsWithRolling) {
  expect_every_width_same_bits(ContactLawKind::hooke, 0.1);
  expect_every_width_same_bits(ContactLawKind::hertz_mindlin, 0.05, 90);  // (100 springs)
}

// The pass specialised not to keep the pairs' forces (no averaging) moves the particles
// exactly as the one that keeps them.
TEST(SimdPaths, SkippingThePairForceStoreChangesNoBits) {
  const Result kept = run(best_simd_level(), true), skipped = run(best_simd_level(), false);
  ASSERT_EQ(kept.state.size(), skipped.state.size());
  EXPECT_EQ(std::memcmp(kept.state.data(), skipped.state.data(), kept.state.size()), 0);
  EXPECT_EQ(
      std::memcmp(kept.forces.data(), skipped.forces.data(), kept.forces.size() * sizeof(Vec3)), 0);
  EXPECT_TRUE(kept.springs.keys == skipped.springs.keys);
}

// A step leaves its final kick for the next step's advance pass unless something reads the
// particles in between (then it is done at once): both give the same bits, ledger included.
TEST(PendingKick, ReadingTheParticlesAfterEveryStepChangesNoBits) {
  const Result fused = run(best_simd_level()), looked = run(best_simd_level(), true, true);
  ASSERT_EQ(fused.state.size(), looked.state.size());
  EXPECT_EQ(std::memcmp(fused.state.data(), looked.state.data(), fused.state.size()), 0);
  EXPECT_EQ(
      std::memcmp(fused.forces.data(), looked.forces.data(), fused.forces.size() * sizeof(Vec3)),
      0);
  EXPECT_TRUE(fused.springs.keys == looked.springs.keys);
  EXPECT_EQ(std::memcmp(&fused.ledger, &looked.ledger, sizeof(EnergyLedger)), 0);
}

}  // namespace
