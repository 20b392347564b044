// Blocking error estimate with the automatic choice of level (see the header).
#include "sbdem/averaging/blocking.hpp"

#include <algorithm>
#include <cmath>

namespace sbdem {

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

BlockingResult choose_block_level(const std::vector<BlockLevel>& levels) {
  BlockingResult r;
  std::size_t usable = 0;
  while (usable < levels.size() && levels[usable].n >= static_cast<double>(kMinBlocks)) ++usable;
  if (usable == 0) return r;
  const BlockLevel& l0 = levels[0];
  const double var0 = l0.n > 1.0 ? l0.var * l0.n / (l0.n - 1.0) : 0.0;
  std::size_t chosen = usable - 1;
  double m = 0.0;
  std::vector<double> tail(usable, 0.0);  // tail[j] = M_j
  for (std::size_t k = usable; k-- > 0;) {
    const BlockLevel& l = levels[k];
    const double rho = l.var > 0.0 ? l.lag1_cov / l.var : 0.0;
    m += l.n * rho * rho;
    tail[k] = m;
  }
  for (std::size_t j = 0; j < usable; ++j)
    if (tail[j] < chi_square_99(static_cast<int>(usable - j))) {
      chosen = j;
      r.converged = levels[j].n >= static_cast<double>(kConvergedBlocks);
      break;
    }
  const BlockLevel& l = levels[chosen];
  r.level = static_cast<int>(chosen);
  const double rho = std::clamp(l.var > 0.0 ? l.lag1_cov / l.var : 0.0, 0.0, 0.8);
  r.stderr_of_mean = std::sqrt(l.var / (l.n - 1.0)) * std::sqrt((1.0 + rho) / (1.0 - rho)) *
                     (1.0 + 0.5 / (l.n - 1.0));
  r.n_eff = r.stderr_of_mean > 0.0 ? var0 / (r.stderr_of_mean * r.stderr_of_mean) : l0.n;
  return r;
}

BlockingResult blocking_error(const std::vector<double>& series) {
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
  return choose_block_level(levels);
}

}  // namespace sbdem
