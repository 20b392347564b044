// Standard error of a time average of correlated samples, with the block length chosen from
// the data (SPEC section 4: "block lengths chosen from the data, longer than the correlation
// time, with the effective number of independent samples").
//
// Method (blocking, Flyvbjerg and Petersen 1989, with the automatic choice of Jonsson 2018):
// level 0 holds the series in its finest blocks; level k+1 merges neighbouring pairs of level
// k (an odd block at the start of a level is dropped, the oldest). At level k, with n_k block
// values x_i of mean m, the biased variance s2_k = sum (x_i - m)^2 / n_k and the lag-1
// autocovariance g_k = sum_{i < n_k-1} (x_i - m)(x_i+1 - m) / n_k. Without correlation left at
// levels >= j, each n_k (g_k / s2_k)^2 is about chi-square with one degree of freedom, so
// M_j = sum_{k >= j} n_k (g_k / s2_k)^2 is about chi-square with (levels - j) degrees; the
// chosen level is the first j with M_j below the 99 % quantile. The standard error of the
// mean is sqrt(s2_j / (n_j - 1)) times two corrections that make a 1-sigma error cover the
// truth about 68 % of the time (checked on AR(1) series in tests/test_blocking.cpp; without
// them it covers 51-64 %): the correlation the test could not resolve, sqrt((1 + r)/(1 - r))
// with r = g_j / s2_j clamped to [0, 0.8] (the variance of a mean of AR(1) values), and
// Student's t for n_j - 1 degrees of freedom at one sigma, 1 + 1 / (2 (n_j - 1)).
// Levels with fewer than kMinBlocks blocks are not used; converged is true when the test
// passed at a level with at least kConvergedBlocks blocks (the error is then known to about
// 25 %); otherwise the error comes from the last usable level and is a lower bound (the series
// is too short against its correlation time).
// The effective number of independent samples is n_eff = var_0 / stderr^2 (var_0 the unbiased
// variance of the level-0 values): the number of independent level-0 blocks worth as much.
// A constant series has stderr 0 and n_eff = n_0.
#pragma once
#include <cstddef>
#include <vector>

namespace sbdem {

inline constexpr std::size_t kMinBlocks = 4;         // blocks a level needs to enter the test
inline constexpr std::size_t kConvergedBlocks = 16;  // blocks behind an error called converged

struct BlockLevel {
  double n = 0.0;         // blocks at this level
  double var = 0.0;       // biased variance of the block values
  double lag1_cov = 0.0;  // lag-1 autocovariance of the block values (biased, 1/n)
};

struct BlockingResult {
  double stderr_of_mean = 0.0;
  double n_eff = 0.0;      // effective independent level-0 blocks
  int level = 0;           // chosen level (block length 2^level level-0 blocks)
  bool converged = false;  // the test found a level with no correlation left
};

// The statistics of one level from its block values (n >= 1).
BlockLevel block_level(const double* x, std::size_t n);

// Chooses the level from the statistics of levels 0, 1, ... (see above).
BlockingResult choose_block_level(const std::vector<BlockLevel>& levels);

// The whole method on a plain series of equally weighted samples (level 0 = the samples).
BlockingResult blocking_error(const std::vector<double>& series);

// 99 % quantile of the chi-square distribution with dof degrees of freedom (Wilson-Hilferty,
// within 1 % of the exact value from one degree up).
double chi_square_99(int dof);

}  // namespace sbdem
