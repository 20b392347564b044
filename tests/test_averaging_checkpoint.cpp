// The toroidal averager's checkpoint state (toroidal_checkpoint.cpp), one rank:
//   the raw sums' offsets are computed from the table (contiguous, distinct; the sums of
//     format-3 checkpoints where they were numbered by hand);
//   the named arrays: one per state number and per sum, of the sizes the grid gives, and a
//     restore from them gives the same arrays and the same fields, bit for bit;
//   format 3 (positional: a state vector read by index, all sums interleaved per bin), as the
//     sbdem before the named arrays wrote it (encoded here from the named arrays), restores
//     to the same averages bit for bit;
//   a sum missing from the checkpoint is refused by name when there are samples, and the
//     averages start afresh when there are none.
#include <gtest/gtest.h>

#include <cstring>
#include <iterator>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "sbdem/averaging/toroidal.hpp"
#include "support/beds.hpp"

namespace {

using namespace sbdem;
using sbdem::testing::BedSpec;
using Arrays = ToroidalAverager::Arrays;

TEST(RawSums, OffsetsAreComputedContiguousAndDistinct) {
  std::set<std::string> names;
  EXPECT_EQ(raw_sum_offset(0), 0);
  for (int k = 0; k < kRawSumCount; ++k) {
    EXPECT_GE(kRawSums[k].components, 1) << kRawSums[k].name;
    EXPECT_EQ(raw_sum_offset(k + 1), raw_sum_offset(k) + kRawSums[k].components)
        << kRawSums[k].name;
    EXPECT_TRUE(names.insert(kRawSums[k].name).second) << "twice: " << kRawSums[k].name;
  }
  EXPECT_EQ(kSumFields, raw_sum_offset(kRawSumCount));
  // Today's table: the offsets the averager had when they were numbered by hand (and the
  // record of format-3 checkpoints).
  const int expected[] = {kSumCount,    kSumVolume, kSumMass,     kSumMomentum, kSumMvv,
                          kSumContact,  kSumFabric, kSumContacts, kSumOmega,    kSumMeanFlow,
                          kSumMaterial, kSumBelow,  kSumBulk};
  const int by_hand[] = {0, 1, 2, 3, 6, 15, 24, 33, 34, 35, 44, 45, 46};
  for (std::size_t k = 0; k < std::size(by_hand); ++k)
    EXPECT_EQ(expected[k], by_hand[k]) << kRawSums[k].name;
}

AveragerConfig bed_averaging(const BedSpec& b) {
  AveragerConfig a;
  a.r_inner_m = b.r_inner_m, a.r_outer_m = b.r_outer_m, a.z_top_m = 0.015;
  a.dr_m = 4e-3, a.dz_m = 4e-3, a.sector_degrees = b.sector_degrees;
  a.diameter_mean_m = 2e-3, a.density_kg_m3 = 2000.0, a.stiffness_N_m = 100.0;
  a.wall_margin_m = 0.5e-3;
  a.min_bulk_fraction = 0.5;
  return a;
}

BedSpec small_bed() {
  BedSpec b;
  b.layers = 4;
  b.sector_degrees = 90.0;
  b.r_outer_m = 0.025;
  b.friction = 0.3;
  return b;
}

// Twelve samples of a small bed settling under gravity (no drive).
void take_samples(ToroidalAverager& avg, const BedSpec& b) {
  Simulation sim(MPI_COMM_WORLD, sbdem::testing::bed_config(b), sbdem::testing::lattice_bed(b),
                 sbdem::testing::bed_walls(b));
  sim.run_steps(400);
  avg.set_walls(sim, MPI_COMM_WORLD);
  for (int s = 0; s < 12; ++s) {
    sim.run_steps(20);
    avg.sample(sim, MPI_COMM_WORLD);
  }
}

const std::vector<double>& array(const Arrays& a, const std::string& name) {
  for (const auto& [n, v] : a)
    if (n == name) return v;
  ADD_FAILURE() << "no array " << name;
  static const std::vector<double> none;
  return none;
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

void expect_same_arrays(const Arrays& a, const Arrays& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].first, b[k].first);
    EXPECT_TRUE(same_bits(a[k].second, b[k].second)) << a[k].first;
  }
}

void expect_same_fields(const ToroidalAverager& a, const ToroidalAverager& b) {
  const FieldsFile fa = a.fields(MPI_COMM_WORLD, {}, {}), fb = b.fields(MPI_COMM_WORLD, {}, {});
  ASSERT_EQ(fa.fields.size(), fb.fields.size());
  for (std::size_t k = 0; k < fa.fields.size(); ++k)
    EXPECT_TRUE(same_bits(fa.fields[k].values, fb.fields[k].values)) << fa.fields[k].name;
  EXPECT_EQ(fa.valid, fb.valid);
}

TEST(AveragingCheckpoint, NamedArraysRoundTripBitForBit) {
  const BedSpec b = small_bed();
  ToroidalAverager a(bed_averaging(b));
  take_samples(a, b);
  const Arrays arrays = a.checkpoint_arrays(MPI_COMM_WORLD);
  EXPECT_EQ(array(arrays, "averaging_format"), std::vector<double>{4.0});
  EXPECT_EQ(array(arrays, "averaging_samples"), std::vector<double>{12.0});
  EXPECT_EQ(array(arrays, "averaging_nr"), std::vector<double>{1.0 * a.grid().nr});
  const std::size_t n_blocks = array(arrays, "averaging_block_counts").size();
  const auto n_bins = static_cast<std::size_t>(a.grid().n_bins());
  EXPECT_EQ(n_blocks, 12u);
  double mass = 0.0;
  for (double m : array(arrays, "averaging_sum_mass")) mass += m;
  EXPECT_GT(mass, 0.0);  // the bed is in the grid
  for (const RawSum& s : kRawSums)
    EXPECT_EQ(array(arrays, std::string("averaging_sum_") + s.name).size(),
              n_blocks * n_bins * static_cast<std::size_t>(s.components))
        << s.name;
  const std::size_t n_surface = static_cast<std::size_t>(a.grid().nr) * kSurfaceBinsPerBin;
  EXPECT_EQ(array(arrays, "averaging_surface_mass").size(), n_blocks * n_surface);
  ToroidalAverager back(bed_averaging(b));
  ASSERT_TRUE(back.restore(arrays, MPI_COMM_WORLD));
  EXPECT_EQ(back.samples(), 12);
  expect_same_arrays(back.checkpoint_arrays(MPI_COMM_WORLD), arrays);
  expect_same_fields(back, a);
}

// Format 3's sums per bin, in their order.
const std::pair<const char*, std::size_t> kFormat3Sums[] = {
    {"count", 1},    {"volume", 1}, {"mass", 1},     {"momentum", 3}, {"mvv", 9},
    {"contact", 9},  {"fabric", 9}, {"contacts", 1}, {"omega", 1},    {"mean_flow", 9},
    {"material", 1}, {"below", 1},  {"bulk", 1}};

// The arrays as format 3 wrote them: averaging_state (format 3, then the state numbers in
// their order), averaging_block_sums (per block: each bin's 47 sums in the order of then, then
// each surface bin's mass and omega), the block counts and the wall envelopes.
Arrays format3(const Arrays& named, const ToroidalGrid& g) {
  std::vector<double> state{3.0};
  for (const char* n :
       {"nr", "nz", "r_min_m", "r_max_m", "z_max_m", "wedge_rad", "binning", "ray_spacing_m",
        "block_length", "samples", "t_first_s", "t_last_s", "probe_radius_m", "wall_margin_m"})
    state.push_back(array(named, std::string("averaging_") + n).at(0));
  const std::vector<double>& counts = array(named, "averaging_block_counts");
  const auto nb = static_cast<std::size_t>(g.n_bins());
  const std::size_t ns = static_cast<std::size_t>(g.nr) * kSurfaceBinsPerBin;
  std::vector<double> blocks;
  for (std::size_t j = 0; j < counts.size(); ++j) {
    for (std::size_t bin = 0; bin < nb; ++bin)
      for (const auto& [name, n] : kFormat3Sums) {
        const std::vector<double>& v = array(named, std::string("averaging_sum_") + name);
        blocks.insert(blocks.end(), v.begin() + static_cast<std::ptrdiff_t>((j * nb + bin) * n),
                      v.begin() + static_cast<std::ptrdiff_t>((j * nb + bin + 1) * n));
      }
    for (std::size_t s = 0; s < ns; ++s)
      for (const char* n : {"averaging_surface_mass", "averaging_surface_omega"})
        blocks.push_back(array(named, n).at(j * ns + s));
  }
  return {{"averaging_state", state},
          {"averaging_block_sums", blocks},
          {"averaging_block_counts", counts},
          {"averaging_wall_envelopes", array(named, "averaging_wall_envelopes")}};
}

TEST(AveragingCheckpoint, PositionalFormat3StillReads) {
  const BedSpec b = small_bed();
  ToroidalAverager a(bed_averaging(b));
  take_samples(a, b);
  const Arrays named = a.checkpoint_arrays(MPI_COMM_WORLD);
  const Arrays old = format3(named, a.grid());
  EXPECT_EQ(samples_averaged(old), 12);
  ToroidalAverager back(bed_averaging(b));
  ASSERT_TRUE(back.restore(old, MPI_COMM_WORLD));
  expect_same_arrays(back.checkpoint_arrays(MPI_COMM_WORLD), named);
  expect_same_fields(back, a);
}

Arrays without(Arrays a, const std::string& name) {
  std::erase_if(a, [&](const auto& e) { return e.first == name; });
  return a;
}

TEST(AveragingCheckpoint, AMissingSumIsNamed) {
  const BedSpec b = small_bed();
  ToroidalAverager a(bed_averaging(b));
  take_samples(a, b);
  ToroidalAverager back(bed_averaging(b));
  try {
    back.restore(without(a.checkpoint_arrays(MPI_COMM_WORLD), "averaging_sum_fabric"),
                 MPI_COMM_WORLD);
    ADD_FAILURE() << "restored without the fabric sum";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("no sum 'fabric'"), std::string::npos) << what;
    EXPECT_NE(what.find("12 samples"), std::string::npos) << what;
  }
  // No samples yet: nothing to lose, the averages start afresh.
  ToroidalAverager empty(bed_averaging(b)), fresh(bed_averaging(b));
  EXPECT_FALSE(fresh.restore(without(empty.checkpoint_arrays(MPI_COMM_WORLD), "averaging_sum_mvv"),
                             MPI_COMM_WORLD));
}

}  // namespace
