// Blocking error estimate (blocking.hpp) on series whose error is known.
//   * AR(1), x_t = phi x_t-1 + e_t with unit-variance e: the standard error of the mean of n
//     samples is sqrt(n var(mean)), var(mean) = (1/n^2) sum_{|k|<n} (n - |k|) phi^|k| / (1 -
//     phi^2). For phi = 0.9 and n = 2^14 one series' estimate lies within 25 % of it (physics:
//     the estimate's own scatter with ~60 blocks is about 10 %);
//   * coverage: over 400 independent AR(1) series (phi = 0.8, n = 4096: 455 independent
//     samples) the errors are stated for at least 95 % of them and the true mean 0 lies within
//     the stated 1-sigma error in 68 % +- 5 % of those (3 binomial sigma of 2.3 %);
//   * short windows: an AR(1) series much shorter than its correlation time (phi = 0.999,
//     n = 1024: about one correlation time) is flagged (NaN), never a small number; of 400
//     series of 14 correlation times (phi = 0.95, n = 555, the demo's 40-degree window at one
//     sample per block) at most 10 % get an error (about 2 %); of 400 series of 56 correlation
//     times at least 75 % do (about 94 %), and the variance of their means over the mean
//     stated variance is 0.6-1.3 (about 1.0);
//   * white noise: the first level is chosen and n_eff is about n; a constant series, or one
//     that varies by rounding only, gets NaN (not 0) and the verdict "constant".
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

double mean_of(const std::vector<double>& x) {
  double m = 0.0;
  for (double v : x) m += v;
  return m / static_cast<double>(x.size());
}

TEST(Blocking, Ar1ErrorIsFoundFromTheData) {
  std::mt19937_64 rng(2024);
  const std::size_t n = 1 << 14;
  const BlockingResult r = blocking_error(ar1(0.9, n, rng));
  const double truth = ar1_stderr(0.9, n);
  const double naive = 1.0 / std::sqrt(1.0 - 0.81) / std::sqrt(static_cast<double>(n));
  std::printf(
      "AR(1) phi 0.9, n %zu: stderr %.4e (true %.4e, naive %.4e), level %d, n_eff %.0f "
      "(true %.0f), %s\n",
      n, r.stderr_of_mean, truth, naive, r.level, r.n_eff, n * (1 - 0.9) / (1 + 0.9),
      verdict_name(r.verdict));
  ASSERT_TRUE(r.stated());
  EXPECT_NEAR(r.stderr_of_mean / truth, 1.0, 0.25);
  EXPECT_GT(r.level, 2);  // far past the naive (level 0) estimate, 4.4x too small
}

TEST(Blocking, StatedErrorsCoverTheTruthAboutTwoThirdsOfTheTime) {
  std::mt19937_64 rng(99);
  const int series = 400;
  int covered = 0, stated = 0;
  for (int s = 0; s < series; ++s) {
    const std::vector<double> x = ar1(0.8, 4096, rng);
    const BlockingResult r = blocking_error(x);
    if (!r.stated()) continue;
    ++stated;
    covered += std::fabs(mean_of(x)) <= r.stderr_of_mean;
  }
  const double coverage = static_cast<double>(covered) / stated;
  std::printf("coverage of the 1-sigma error over %d AR(1) series: %.3f (%d stated)\n", series,
              coverage, stated);
  EXPECT_GE(stated, 0.95 * series);
  EXPECT_NEAR(coverage, 0.6827, 0.05);
}

TEST(Blocking, SeriesShorterThanTheirCorrelationTimeAreFlagged) {
  std::mt19937_64 rng(31);
  for (int s = 0; s < 20; ++s) {  // about one correlation time (tau_int = 2000 samples)
    const BlockingResult r = blocking_error(ar1(0.999, 1024, rng));
    EXPECT_FALSE(r.stated()) << "series " << s << ": " << r.stderr_of_mean;
    EXPECT_TRUE(std::isnan(r.stderr_of_mean)) << "series " << s;
  }
}

// Stated errors over many series of one process: how many are stated, and the variance of the
// series' means (true mean 0) over the mean stated variance.
struct Stated {
  int stated = 0;
  double ratio = 0.0;
};

Stated stated_errors(double phi, std::size_t n, int series, std::mt19937_64& rng) {
  Stated out;
  double spread = 0.0, stated_var = 0.0;
  for (int s = 0; s < series; ++s) {
    const std::vector<double> x = ar1(phi, n, rng);
    const BlockingResult r = blocking_error(x);
    if (!r.stated()) {
      EXPECT_TRUE(std::isnan(r.stderr_of_mean));
      EXPECT_NE(r.verdict, BlockingVerdict::constant);
      continue;
    }
    ++out.stated;
    spread += mean_of(x) * mean_of(x);
    stated_var += r.stderr_of_mean * r.stderr_of_mean;
  }
  out.ratio = out.stated > 0 ? spread / stated_var : 0.0;
  std::printf(
      "AR(1) phi %.3f, n %zu (%.0f independent samples): %d of %d stated, variance ratio "
      "%.2f\n",
      phi, n, n * (1 - phi) / (1 + phi), out.stated, series, out.ratio);
  return out;
}

TEST(Blocking, ShortWindowsAreFlaggedAndLongerOnesCovered) {
  std::mt19937_64 rng(32);
  // 14 correlation times (tau_int = 39 samples in 555: the demo's 40-degree window at one
  // sample per block): hardly any error is stated.
  EXPECT_LE(stated_errors(0.95, 555, 400, rng).stated, 40);
  // 56 correlation times: most are stated, and those agree with the spread.
  const Stated longer = stated_errors(0.95, 2220, 400, rng);
  EXPECT_GE(longer.stated, 300);
  EXPECT_GT(longer.ratio, 0.6);
  EXPECT_LT(longer.ratio, 1.3);
}

TEST(Blocking, WhiteNoiseAndConstants) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> e(0.0, 2.0);
  std::vector<double> x(4096);
  for (double& v : x) v = e(rng);
  const BlockingResult r = blocking_error(x);
  EXPECT_TRUE(r.stated());
  EXPECT_EQ(r.level, 0);
  EXPECT_NEAR(r.stderr_of_mean, 2.0 / 64.0, 0.1 * 2.0 / 64.0);
  EXPECT_NEAR(r.n_eff, 4096.0, 0.05 * 4096.0);  // level 0: n_eff is n (up to the corrections)
  const BlockingResult c = blocking_error(std::vector<double>(100, 0.61));
  EXPECT_TRUE(std::isnan(c.stderr_of_mean));  // never 0: a constant series states no error
  EXPECT_EQ(c.verdict, BlockingVerdict::constant);
  std::vector<double> rounding(100, 0.61);  // varies in its last bits only
  for (std::size_t i = 0; i < rounding.size(); i += 3) rounding[i] = std::nextafter(0.61, 1.0);
  EXPECT_EQ(blocking_error(rounding).verdict, BlockingVerdict::constant);
  const BlockingResult two = blocking_error({1.0, 2.0});  // too short for any level
  EXPECT_TRUE(std::isnan(two.stderr_of_mean));
  EXPECT_EQ(two.verdict, BlockingVerdict::too_short);
  EXPECT_NEAR(chi_square_99(1), 6.635, 0.07);
  EXPECT_NEAR(chi_square_99(10), 23.209, 0.05);
}

TEST(Blocking, FewBlocksOrFewIndependentSamplesAreFlagged) {
  std::mt19937_64 rng(8);
  std::normal_distribution<double> e(0.0, 1.0);
  std::vector<double> x(24);  // white noise, but only 24 independent samples
  for (double& v : x) v = e(rng);
  const BlockingResult r = blocking_error(x);
  EXPECT_FALSE(r.stated());
  EXPECT_TRUE(std::isnan(r.stderr_of_mean));
  EXPECT_EQ(r.verdict, BlockingVerdict::few_independent);
  EXPECT_GT(r.n_eff, 10.0);         // the estimate is still given
  std::vector<double> drift(2048);  // a trend: no plateau at any block length
  for (std::size_t i = 0; i < drift.size(); ++i) drift[i] = 1e-3 * i + 0.1 * e(rng);
  EXPECT_EQ(blocking_error(drift).verdict, BlockingVerdict::no_plateau);
}

}  // namespace
