// The spatial error over azimuthal sub-sectors (averaging/subsectors.hpp), against known
// answers:
//   jackknife of a mean: exactly the sample standard deviation over sqrt(K);
//   ratio (mu = tau / p) through derive_fields: synthetic sub-sector records whose stress is
//     [[P, T, 0], [T, P, 0], [0, 0, P]] (tau = T, p = P), against a brute-force delete-one
//     jackknife of sum T / sum P written out here; nu (linear) against sd / sqrt(K);
//   coverage: 4000 synthetic wedges of K = 8 sub-sectors with independent noise of known
//     variance in T and P: the mean jackknife variance of the ratio over its variance across
//     the wedges within 10 % of 1;
//   the averager: a lattice bed with 4 sub-sectors states a spatial error where 12 samples
//     leave the time error NaN (not for the mean flow's fields), NAME_stderr is the larger of
//     the two, the checkpoint carries the sub-sector sums, and a checkpoint without them (an
//     older sbdem) continues with the time error alone.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "sbdem/averaging/subsectors.hpp"
#include "sbdem/averaging/toroidal.hpp"
#include "support/beds.hpp"

namespace {

using namespace sbdem;

// One bin (or several) per sub-sector record: valid, with volume v, stress diag P, shear T.
void fill_record(double* s, double samples, double v, double p, double t, double bin_volume) {
  for (int e = 0; e < kSumFields; ++e) s[e] = 0.0;
  s[kSumCount] = 10.0 * samples;
  s[kSumMass] = 1e-3 * samples;
  s[kSumVolume] = v * samples;
  // stress = Contact / (material x V): the contact sum of this sub-sector's share of the bin
  const double nv = samples * bin_volume;
  s[kSumContact + 0] = s[kSumContact + 4] = s[kSumContact + 8] = p * nv;
  s[kSumContact + 1] = s[kSumContact + 3] = t * nv;
}

TEST(Subsectors, JackknifeOfAMeanIsTheStandardErrorOfTheMean) {
  const std::vector<double> x{1.0, 2.5, 0.3, 4.0, 2.2, 1.9, 3.1};
  const int k = static_cast<int>(x.size());
  double sum = 0.0;
  for (double v : x) sum += v;
  std::vector<double> loo;
  for (double v : x) loo.push_back((sum - v) / (k - 1));
  double mean = sum / k, ss = 0.0;
  for (double v : x) ss += (v - mean) * (v - mean);
  EXPECT_NEAR(jackknife_stderr(loo.data(), k), std::sqrt(ss / (k - 1) / k), 1e-14);
  const std::vector<double> same(5, 2.0);
  EXPECT_TRUE(std::isnan(jackknife_stderr(same.data(), 5))) << "no spread: not stated";
  EXPECT_TRUE(std::isnan(jackknife_stderr(x.data(), 1)));
}

TEST(Subsectors, RatioThroughTheFieldsAgainstABruteForceJackknife) {
  const int k = 6;
  const double samples = 50.0, wedge = 0.5 * std::numbers::pi;
  ToroidalGrid g = ToroidalGrid::from_spacing(0.02, 0.03, 0.0, 0.01, 0.01, 0.01, wedge);
  ToroidalGrid sector = g;
  sector.wedge_rad = wedge / k;
  const FieldConstants c{2e-3, 2000.0, 100.0, 1.0, 0.5, 0.0};
  const std::vector<double> open{1.0};
  const double p[k] = {100.0, 120.0, 90.0, 110.0, 130.0, 95.0};
  const double t[k] = {30.0, 45.0, 20.0, 33.0, 50.0, 27.0};
  const double v[k] = {0.58, 0.61, 0.60, 0.57, 0.63, 0.59};
  std::vector<double> sectors(static_cast<std::size_t>(k) * kSumFields), total(kSumFields, 0.0);
  for (int j = 0; j < k; ++j)
    fill_record(&sectors[static_cast<std::size_t>(j) * kSumFields], samples,
                v[j] * sector.volume(0), p[j], t[j], sector.volume(0));
  for (int j = 0; j < k; ++j)
    for (int e = 0; e < kSumFields; ++e) total[e] += sectors[j * kSumFields + e];
  total[kSumMaterial] = total[kSumBelow] = total[kSumBulk] = samples;  // material fraction 1
  const std::vector<double> err =
      subsector_errors(g, c, sectors.data(), k, total.data(), open, samples);
  FieldValues fv = derive_fields(g, c, total.data(), open, samples);
  ASSERT_TRUE(fv.valid[0]);
  std::vector<double> flat;
  flatten_fields(fv, flat);
  ASSERT_EQ(err.size(), flat.size());
  // Where mu, p and nu sit in the flattened order: find them by their values.
  double loo_mu[k], loo_p[k], sp = 0.0, st = 0.0, sv = 0.0;
  for (int j = 0; j < k; ++j) sp += p[j], st += t[j], sv += v[j];
  for (int j = 0; j < k; ++j) {
    loo_mu[j] = (st - t[j]) / (sp - p[j]);
    loo_p[j] = (sp - p[j]) / (k - 1);
  }
  std::size_t at_mu = flat.size(), at_p = flat.size(), at_nu = flat.size();
  for (std::size_t e = 0; e < flat.size(); ++e) {
    if (std::fabs(flat[e] - st / sp) < 1e-12) at_mu = e;
    if (std::fabs(flat[e] - sp / k) < 1e-9 && at_p == flat.size()) at_p = e;
    if (std::fabs(flat[e] - sv / k) < 1e-12 && at_nu == flat.size()) at_nu = e;
  }
  ASSERT_LT(at_mu, flat.size());
  EXPECT_NEAR(fv.mu[0], st / sp, 1e-12);
  EXPECT_NEAR(fv.tau[0], st / k, 1e-9);
  const double bf_mu = jackknife_stderr(loo_mu, k), bf_p = jackknife_stderr(loo_p, k);
  double mean_v = sv / k, ss = 0.0;
  for (double x : v) ss += (x - mean_v) * (x - mean_v);
  EXPECT_NEAR(err[at_mu], bf_mu, 1e-9 * bf_mu) << "mu: the jackknife of the ratio of sums";
  EXPECT_NEAR(err[at_p], bf_p, 1e-9 * bf_p);
  EXPECT_NEAR(err[at_nu], std::sqrt(ss / (k - 1) / k), 1e-9) << "nu: linear, sd / sqrt(K)";
  // A sub-sector's leave-one-out sum that is invalid (no material left) makes the bin's
  // errors NaN, not a number from the rest.
  std::vector<double> broken = sectors;
  for (int j = 1; j < k; ++j) broken[j * kSumFields + kSumCount] = 0.0;
  broken[kSumCount] = total[kSumCount];
  const std::vector<double> none =
      subsector_errors(g, c, broken.data(), k, total.data(), open, samples);
  EXPECT_TRUE(std::isnan(none[at_mu]));
}

TEST(Subsectors, RatioErrorsCoverSyntheticWedgesOfKnownVariance) {
  const int k = 8, trials = 4000;
  std::mt19937_64 rng(26);
  std::normal_distribution<double> noise(0.0, 1.0);
  double sum = 0.0, sum2 = 0.0, var_jack = 0.0;
  for (int n = 0; n < trials; ++n) {
    double p[k], t[k], sp = 0.0, st = 0.0;
    for (int j = 0; j < k; ++j) {
      p[j] = 100.0 + 15.0 * noise(rng);
      t[j] = 0.35 * p[j] + 6.0 * noise(rng);  // tau follows p, with its own spread
      sp += p[j], st += t[j];
    }
    double loo[k];
    for (int j = 0; j < k; ++j) loo[j] = (st - t[j]) / (sp - p[j]);
    const double se = jackknife_stderr(loo, k);
    var_jack += se * se / trials;
    const double mu = st / sp;
    sum += mu / trials, sum2 += mu * mu / trials;
  }
  const double var_true = sum2 - sum * sum;
  EXPECT_NEAR(var_jack / var_true, 1.0, 0.1)
      << "mean jackknife variance " << var_jack << " against " << var_true;
}

TEST(Subsectors, SubsectorOfAndTheAutomaticCount) {
  const double w = 0.5 * std::numbers::pi;
  EXPECT_EQ(subsector_of({1.0, 1e-9, 0.0}, w, 8), 0);
  EXPECT_EQ(subsector_of({1e-9, 1.0, 0.0}, w, 8), 7);
  EXPECT_EQ(subsector_of({std::cos(0.3), std::sin(0.3), 0.0}, w, 4), 0);
  EXPECT_EQ(subsector_of({std::cos(0.5), std::sin(0.5), 0.0}, w, 4), 1);
  EXPECT_EQ(subsector_of({std::cos(1.5), std::sin(1.5), 0.0}, w, 4), 3);
  EXPECT_EQ(subsector_of({1.0, -1e-12, 0.0}, w, 4), 3) << "clamped";
  // The demo: a 90-degree wedge, r 10-52 mm, d 2.2 mm: 48.7 mm at mid radius, 7 of 6.6 mm.
  EXPECT_EQ(auto_error_subsectors(w, 0.010, 0.052, 2.2e-3), 7);
  EXPECT_EQ(auto_error_subsectors(w, 0.010, 0.020, 2.2e-3), 0) << "under 4: off";
  EXPECT_EQ(auto_error_subsectors(2.0 * std::numbers::pi, 0.1, 0.2, 1e-3), 16);
  AveragerConfig a;
  a.r_inner_m = 0.01, a.r_outer_m = 0.02, a.z_top_m = 0.01, a.dr_m = a.dz_m = 0.005;
  a.diameter_mean_m = 1e-3, a.density_kg_m3 = 2000.0, a.stiffness_N_m = 100.0;
  a.error_subsectors = 2;
  EXPECT_THROW(ToroidalAverager{a}, std::invalid_argument);
  a.error_subsectors = 1;
  EXPECT_EQ(ToroidalAverager(a).error_subsectors(), 0);
}

const FieldDataset& dataset(const FieldsFile& f, const std::string& name) {
  const FieldDataset* d = f.find(name);
  if (d == nullptr) throw std::runtime_error("no dataset " + name);
  return *d;
}

TEST(Subsectors, TheAveragerStatesTheLargerErrorAndCheckpointsItsSums) {
  sbdem::testing::BedSpec b;
  b.layers = 4;
  b.sector_degrees = 90.0;
  b.r_outer_m = 0.025;
  b.friction = 0.3;
  Simulation sim(MPI_COMM_WORLD, sbdem::testing::bed_config(b), sbdem::testing::lattice_bed(b),
                 sbdem::testing::bed_walls(b));
  sim.run_steps(400);
  AveragerConfig ac;
  ac.r_inner_m = b.r_inner_m, ac.r_outer_m = b.r_outer_m, ac.z_top_m = 0.015;
  ac.dr_m = ac.dz_m = 4e-3, ac.sector_degrees = b.sector_degrees;
  ac.diameter_mean_m = 2e-3, ac.density_kg_m3 = 2000.0, ac.stiffness_N_m = 100.0;
  ac.wall_margin_m = 0.5e-3, ac.min_bulk_fraction = 0.5;
  ac.error_subsectors = 4;
  ToroidalAverager avg(ac), first(ac), old(ac);
  avg.set_walls(sim, MPI_COMM_WORLD);
  first.set_walls(sim, MPI_COMM_WORLD);
  for (int s = 0; s < 12; ++s) {
    sim.run_steps(20);
    avg.sample(sim, MPI_COMM_WORLD);
    if (s < 6) first.sample(sim, MPI_COMM_WORLD);
    if (s == 5) {
      ToroidalAverager::Arrays arrays = first.checkpoint_arrays(MPI_COMM_WORLD);
      bool found = false;
      for (const auto& [name, v] : arrays)
        if (name == "averaging_error_subsectors") found = v == std::vector<double>{4.0};
      EXPECT_TRUE(found);
      std::erase_if(arrays, [](const auto& a) {
        return a.first.starts_with("averaging_subsector_") ||
               a.first == "averaging_error_subsectors";
      });
      ASSERT_TRUE(old.restore(arrays, MPI_COMM_WORLD)) << "an older checkpoint still reads";
      EXPECT_EQ(old.error_subsectors(), 0) << "its window has no sub-sector sums";
    }
    if (s >= 6) old.sample(sim, MPI_COMM_WORLD);
  }
  const FieldsFile f = avg.fields(MPI_COMM_WORLD, {}, {});
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (rank != 0) return;
  int stated = 0;
  for (const char* name : {"p", "mu", "nu"}) {
    const std::vector<double>& all = dataset(f, std::string(name) + "_stderr").values;
    const std::vector<double>& tm = dataset(f, std::string(name) + "_stderr_time").values;
    const std::vector<double>& sp = dataset(f, std::string(name) + "_stderr_space").values;
    for (std::size_t bin = 0; bin < f.valid.size(); ++bin) {
      if (!f.valid[bin]) continue;
      EXPECT_TRUE(std::isnan(tm[bin])) << name << ": 12 samples state no time error";
      if (std::isfinite(sp[bin])) ++stated;
      EXPECT_TRUE(all[bin] == sp[bin] || (std::isnan(all[bin]) && std::isnan(sp[bin])))
          << name << " bin " << bin;
    }
  }
  EXPECT_GT(stated, 0) << "the sub-sectors state errors where the time error cannot";
  for (const char* name : {"angular_velocity", "gammadot", "velocity"})
    for (double e : dataset(f, std::string(name) + "_stderr_space").values)
      EXPECT_TRUE(std::isnan(e) || e == 0.0) << name << ": the mean flow has no spatial error";
  const FieldsFile o = old.fields(MPI_COMM_WORLD, {}, {});
  for (std::size_t bin = 0; bin < o.valid.size(); ++bin)
    if (o.valid[bin]) {
      EXPECT_TRUE(std::isnan(dataset(o, "p_stderr_space").values[bin]));
    }
}

}  // namespace
