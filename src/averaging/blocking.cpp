// Blocking error estimate with the automatic choice of level and the plateau checks that
// decide whether the error is stated (see the header).
#include "sbdem/averaging/blocking.hpp"

#include <algorithm>
#include <cmath>

namespace sbdem {

namespace {

// The 1-sigma relative uncertainty of a blocked error from n blocks (chi-square, n - 1 dof).
double relative_uncertainty(double n) {
  return 1.0 / std::sqrt(2.0 * (n - 1.0));
}

double lag1_correlation(const BlockLevel& l) {
  return l.var > 0.0 ? l.lag1_cov / l.var : 0.0;
}

// The raw blocked error sqrt(s2 / (n - 1)) of a level.
double raw_error(const BlockLevel& l) {
  return std::sqrt(l.var / (l.n - 1.0));
}

// The first level from which Jonsson's M_j is below its 99 % quantile, or usable if none.
std::size_t m_test_level(const std::vector<BlockLevel>& levels, std::size_t usable) {
  std::vector<double> tail(usable, 0.0);  // tail[j] = M_j
  double m = 0.0;
  for (std::size_t k = usable; k-- > 0;) {
    const double rho = lag1_correlation(levels[k]);
    m += levels[k].n * rho * rho;
    tail[k] = m;
  }
  for (std::size_t j = 0; j < usable; ++j)
    if (tail[j] < chi_square_99(static_cast<int>(usable - j))) return j;
  return usable;
}

// The error of level j with the AR(1) and Student-t corrections.
double corrected_error(const BlockLevel& l) {
  const double rho = std::clamp(lag1_correlation(l), 0.0, 0.8);
  return raw_error(l) * std::sqrt((1.0 + rho) / (1.0 - rho)) * (1.0 + 0.5 / (l.n - 1.0));
}

// The raw errors of the two levels above j stay within their joint 1-sigma uncertainty of
// the stated error (they approach it from below once the correlation is resolved).
bool has_plateau(const std::vector<BlockLevel>& levels, std::size_t usable, std::size_t j,
                 double error) {
  const double uj = relative_uncertainty(levels[j].n);
  for (std::size_t k = j + 1; k < std::min(usable, j + 3); ++k) {
    const double uk = relative_uncertainty(levels[k].n);
    if (raw_error(levels[k]) > error * (1.0 + std::sqrt(uj * uj + uk * uk))) return false;
  }
  return true;
}

}  // namespace

const char* verdict_name(BlockingVerdict v) {
  switch (v) {
    case BlockingVerdict::stated:
      return "stated";
    case BlockingVerdict::too_short:
      return "too short";
    case BlockingVerdict::constant:
      return "constant";
    case BlockingVerdict::no_plateau:
      return "no plateau";
    case BlockingVerdict::few_independent:
      return "few independent samples";
  }
  return "?";
}

double chi_square_99(int dof) {
  const double k = dof, z = 2.3263478740408408;  // standard normal 99 % quantile
  const double c = 1.0 - 2.0 / (9.0 * k) + z * std::sqrt(2.0 / (9.0 * k));
  return k * c * c * c;
}

BlockLevel block_level(const double* x, std::size_t n) {
  BlockLevel l;
  l.n = static_cast<double>(n);
  if (n == 0) return l;
  double mean = 0.0;
  for (std::size_t i = 0; i < n; ++i) mean += x[i];
  mean /= l.n;
  double var = 0.0, cov = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double d = x[i] - mean;
    var += d * d;
    if (i + 1 < n) cov += d * (x[i + 1] - mean);
  }
  l.var = var / l.n;
  l.lag1_cov = cov / l.n;
  return l;
}

BlockingResult choose_block_level(const std::vector<BlockLevel>& levels, double scale) {
  BlockingResult r;
  std::size_t usable = 0;
  while (usable < levels.size() && levels[usable].n >= static_cast<double>(kMinBlocks)) ++usable;
  if (usable == 0) return r;  // too short
  const BlockLevel& l0 = levels[0];
  const double var0 = l0.var * l0.n / (l0.n - 1.0);
  const double floor = kRoundoff * std::fabs(scale);
  if (!(var0 > floor * floor) || !std::isfinite(var0)) {
    r.verdict = BlockingVerdict::constant;
    return r;
  }
  const std::size_t passed = m_test_level(levels, usable);
  const std::size_t j = std::min(passed, usable - 1);
  const BlockLevel& l = levels[j];
  const double error = corrected_error(l);
  r.level = static_cast<int>(j);
  r.n_eff = error > 0.0 ? var0 / (error * error) : std::numeric_limits<double>::quiet_NaN();
  if (!(error > 0.0)) {
    r.verdict = BlockingVerdict::constant;  // a level whose blocks all agree
  } else if (passed == usable || l.n < static_cast<double>(kConvergedBlocks) ||
             !has_plateau(levels, usable, j, error)) {
    r.verdict = BlockingVerdict::no_plateau;
  } else if (r.n_eff < kMinIndependent) {
    r.verdict = BlockingVerdict::few_independent;
  } else {
    r.verdict = BlockingVerdict::stated;
    r.stderr_of_mean = error;
  }
  return r;
}

BlockingResult blocking_error(const std::vector<double>& series) {
  double mean = 0.0;
  for (double v : series) mean += v;
  if (!series.empty()) mean /= static_cast<double>(series.size());
  std::vector<BlockLevel> levels;
  std::vector<double> x = series;
  while (x.size() >= 2) {
    levels.push_back(block_level(x.data(), x.size()));
    const std::size_t skip = x.size() % 2;  // the oldest block of an odd level is dropped
    std::vector<double> next((x.size() - skip) / 2);
    for (std::size_t i = 0; i < next.size(); ++i)
      next[i] = 0.5 * (x[skip + 2 * i] + x[skip + 2 * i + 1]);
    x.swap(next);
  }
  return choose_block_level(levels, mean);
}

}  // namespace sbdem
