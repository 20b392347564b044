// Blocking error estimate (blocking.hpp) on series whose error is known.
//   * AR(1), x_t = phi x_t-1 + e_t with unit-variance e: the standard error of the mean of n
//     samples is sqrt(n var(mean)), var(mean) = (1/n^2) sum_{|k|<n} (n - |k|) phi^|k| / (1 -
//     phi^2). For phi = 0.9 and n = 2^14 one series' estimate lies within 25 % of it (physics:
//     the estimate's own scatter with ~60 blocks is about 10 %);
//   * coverage: over 400 independent AR(1) series (phi = 0.8, n = 4096) the true mean 0 lies
//     within the stated 1-sigma error in 68 % +- 5 % of them (3 binomial sigma of 2.3 %);
//   * white noise: the first level is chosen and n_eff is about n; a constant: error 0.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "sbdem/averaging/blocking.hpp"

namespace {

using namespace sbdem;

std::vector<double> ar1(double phi, std::size_t n, std::mt19937_64& rng) {
  std::normal_distribution<double> e(0.0, 1.0);
  std::vector<double> x(n);
  double v = e(rng) / std::sqrt(1.0 - phi * phi);  // stationary start
  for (std::size_t t = 0; t < n; ++t) x[t] = v = phi * v + e(rng);
  return x;
}

double ar1_stderr(double phi, std::size_t n) {
  double s = 0.0;
  for (std::size_t k = 1; k < n; ++k) s += 2.0 * (n - k) * std::pow(phi, static_cast<double>(k));
  return std::sqrt((n + s) / (1.0 - phi * phi)) / static_cast<double>(n);
}

TEST(Blocking, Ar1ErrorIsFoundFromTheData) {
  std::mt19937_64 rng(2024);
  const std::size_t n = 1 << 14;
  const BlockingResult r = blocking_error(ar1(0.9, n, rng));
  const double truth = ar1_stderr(0.9, n);
  const double naive = 1.0 / std::sqrt(1.0 - 0.81) / std::sqrt(static_cast<double>(n));
  std::printf(
      "AR(1) phi 0.9, n %zu: stderr %.4e (true %.4e, naive %.4e), level %d, n_eff %.0f "
      "(true %.0f), converged %d\n",
      n, r.stderr_of_mean, truth, naive, r.level, r.n_eff, n * (1 - 0.9) / (1 + 0.9), r.converged);
  EXPECT_TRUE(r.converged);
  EXPECT_NEAR(r.stderr_of_mean / truth, 1.0, 0.25);
  EXPECT_GT(r.level, 2);  // far past the naive (level 0) estimate, 4.4x too small
}

TEST(Blocking, StatedErrorsCoverTheTruthAboutTwoThirdsOfTheTime) {
  std::mt19937_64 rng(99);
  const int series = 400;
  int covered = 0, converged = 0;
  for (int s = 0; s < series; ++s) {
    const std::vector<double> x = ar1(0.8, 4096, rng);
    double mean = 0.0;
    for (double v : x) mean += v;
    mean /= static_cast<double>(x.size());
    const BlockingResult r = blocking_error(x);
    covered += std::fabs(mean) <= r.stderr_of_mean;
    converged += r.converged;
  }
  const double coverage = static_cast<double>(covered) / series;
  std::printf("coverage of the 1-sigma error over %d AR(1) series: %.3f (%d converged)\n", series,
              coverage, converged);
  EXPECT_NEAR(coverage, 0.6827, 0.05);
}

TEST(Blocking, WhiteNoiseAndConstants) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> e(0.0, 2.0);
  std::vector<double> x(4096);
  for (double& v : x) v = e(rng);
  const BlockingResult r = blocking_error(x);
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.level, 0);
  EXPECT_NEAR(r.stderr_of_mean, 2.0 / 64.0, 0.1 * 2.0 / 64.0);
  EXPECT_NEAR(r.n_eff, 4096.0, 0.05 * 4096.0);  // level 0: n_eff is n (up to the corrections)
  const BlockingResult c = blocking_error(std::vector<double>(100, 0.61));
  EXPECT_EQ(c.stderr_of_mean, 0.0);
  EXPECT_EQ(c.n_eff, 100.0);
  EXPECT_EQ(blocking_error({1.0, 2.0}).stderr_of_mean, 0.0);  // too short for any level
  EXPECT_NEAR(chi_square_99(1), 6.635, 0.07);
  EXPECT_NEAR(chi_square_99(10), 23.209, 0.05);
}

}  // namespace
