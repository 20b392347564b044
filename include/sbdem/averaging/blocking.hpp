// Standard error of a time average of correlated samples, with the block length chosen from
// the data (SPEC section 4: "block lengths chosen from the data, longer than the correlation
// time, with the effective number of independent samples"; "a standard error that cannot be
// trusted (blocking without a plateau) is flagged, never reported as a small number").
//
// Method (blocking, Flyvbjerg and Petersen 1989, with the automatic choice of Jonsson 2018):
// level 0 holds the series in its finest blocks; level k+1 merges neighbouring pairs of level
// k (an odd block at the start of a level is dropped, the oldest). At level k, with n_k block
// values x_i of mean m, the biased variance s2_k = sum (x_i - m)^2 / n_k and the lag-1
// autocovariance g_k = sum_{i < n_k-1} (x_i - m)(x_i+1 - m) / n_k. Without correlation left at
// levels >= j, each n_k (g_k / s2_k)^2 is about chi-square with one degree of freedom, so
// M_j = sum_{k >= j} n_k (g_k / s2_k)^2 is about chi-square with (levels - j) degrees; the
// candidate level is the first j with M_j below the 99 % quantile. Its error is
// e_j = sqrt(s2_j / (n_j - 1)) times two corrections that make a 1-sigma error cover the
// truth about 68 % of the time (checked on AR(1) series in tests/test_blocking.cpp): the
// correlation the test could not resolve, sqrt((1 + r)/(1 - r)) with r = g_j / s2_j clamped
// to [0, 0.8] (the variance of a mean of AR(1) values), and Student's t for n_j - 1 degrees
// of freedom at one sigma, 1 + 1 / (2 (n_j - 1)).
//
// The error is stated only where the blocking has a plateau that can be trusted; elsewhere
// stderr_of_mean is NaN (never a small number, never 0) and verdict says why:
//   * the candidate level has at least kConvergedBlocks blocks (its error is then known to
//     about 20 %; the test has power there) and the raw errors e_{j+1}, e_{j+2} of the next two
//     levels do not exceed the stated error by more than their joint 1-sigma uncertainty
//     sqrt(1/(2(n_j-1)) + 1/(2(n_k-1))) (the curve has stopped rising): else no_plateau;
//   * the window holds at least kMinIndependent effective independent samples
//     (n_eff >= kMinIndependent): else few_independent. With fewer, the test passes by chance
//     on the series whose error came out small, and the errors it passes are biased low: on
//     AR(1) series of 14-28 correlation times, the errors that pass are 1.7-3.9x too small in
//     variance (tests/test_blocking.cpp, validation/error_coverage/README.md);
//   * the series varies by more than rounding (a constant series has no error to state:
//     constant) and has at least kMinBlocks blocks at level 0 (too_short).
// The effective number of independent samples is n_eff = var_0 / stderr^2 (var_0 the unbiased
// variance of the level-0 values): the number of independent level-0 blocks worth as much. It
// is given also where the error is flagged (the estimate at the candidate level, an upper
// bound when the window is short), and is NaN for a constant or too short series.
#pragma once
#include <cstddef>
#include <limits>
#include <vector>

namespace sbdem {

inline constexpr std::size_t kMinBlocks = 4;         // blocks a level needs to enter the test
inline constexpr std::size_t kConvergedBlocks = 16;  // blocks behind a stated error
inline constexpr double kMinIndependent = 32.0;      // independent samples behind a stated error

// Why an error is stated or not (see above).
enum class BlockingVerdict { stated, too_short, constant, no_plateau, few_independent };

// "stated", "too short", "constant", "no plateau", "few independent samples".
const char* verdict_name(BlockingVerdict v);

// The rule in one sentence (run.json's band-centre errors).
inline constexpr const char* kBlockingRule =
    "blocking standard error (Jonsson's M-test, AR(1) and Student-t corrections), stated (else "
    "null) where the chosen block length has at least 16 blocks, the errors of the next two "
    "block lengths do not rise above it by more than their 1-sigma uncertainty (a plateau) and "
    "the window holds at least 32 effective independent samples (NAME_neff)";

struct BlockLevel {
  double n = 0.0;         // blocks at this level
  double var = 0.0;       // biased variance of the block values
  double lag1_cov = 0.0;  // lag-1 autocovariance of the block values (biased, 1/n)
};

struct BlockingResult {
  double stderr_of_mean = std::numeric_limits<double>::quiet_NaN();  // NaN unless stated
  double n_eff = std::numeric_limits<double>::quiet_NaN();           // effective independent blocks
  int level = 0;  // candidate level (block length 2^level level-0 blocks)
  BlockingVerdict verdict = BlockingVerdict::too_short;
  bool stated() const { return verdict == BlockingVerdict::stated; }
};

// The statistics of one level from its block values (n >= 1).
BlockLevel block_level(const double* x, std::size_t n);

// Chooses the level from the statistics of levels 0, 1, ... and says whether its error can be
// stated (see above). scale: the magnitude of the values (e.g. |mean|); a series whose level-0
// standard deviation is below kRoundoff times it varies by rounding only and counts as
// constant.
inline constexpr double kRoundoff = 1e-12;
BlockingResult choose_block_level(const std::vector<BlockLevel>& levels, double scale = 0.0);

// The whole method on a plain series of equally weighted samples (level 0 = the samples).
BlockingResult blocking_error(const std::vector<double>& series);

// 99 % quantile of the chi-square distribution with dof degrees of freedom (Wilson-Hilferty,
// within 1 % of the exact value from one degree up).
double chi_square_99(int dof);

}  // namespace sbdem
