// ExactSum: the sum of doubles is the same bits in any order and over any split into partial
// sums combined limb by limb (as over ranks), close to the true sum (long double reference
// on a well-conditioned set, exact on a cancelling one), NaN after inf or an out-of-range term.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "sbdem/core/exact_sum.hpp"

namespace sbdem {
namespace {

std::vector<double> terms(unsigned seed, int n) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> e(-60, 20);
  std::vector<double> t(n);
  for (double& x : t) x = std::ldexp(u(rng), e(rng));
  return t;
}

double sum_of(const std::vector<double>& t) {
  ExactSum s;
  for (double x : t) s += x;
  return s.value();
}

TEST(ExactSum, SameBitsInAnyOrderAndSplit) {
  std::vector<double> t = terms(3, 20000);
  const double ref = sum_of(t);
  std::mt19937_64 rng(5);
  for (int trial = 0; trial < 5; ++trial) {
    std::shuffle(t.begin(), t.end(), rng);
    EXPECT_EQ(sum_of(t), ref);
    ExactSum a, b, c;  // three "ranks"
    for (std::size_t k = 0; k < t.size(); ++k) (k % 3 == 0 ? a : k % 3 == 1 ? b : c) += t[k];
    a += b;
    a += c;
    EXPECT_EQ(a.value(), ref);
  }
  long double naive = 0.0L;
  for (double x : t) naive += x;
  EXPECT_NEAR(ref, static_cast<double>(naive), 1e-12 * std::fabs(ref) + 1e-15);
}

TEST(ExactSum, CancellationIsExact) {
  ExactSum s;
  s += 1e20, s += 3.0, s += -1e20, s += -1.0;
  EXPECT_EQ(s.value(), 2.0);
  ExactSum n;
  n += -0.25, n += 1e-30, n += -1e-30;
  EXPECT_EQ(n.value(), -0.25);
  EXPECT_EQ(ExactSum{}.value(), 0.0);
}

TEST(ExactSum, NonFiniteOrHugeTermsGiveNaN) {
  ExactSum s;
  s += 1.0, s += INFINITY;
  EXPECT_TRUE(std::isnan(s.value()));
  ExactSum h;
  h += 1e300;
  EXPECT_TRUE(std::isnan(h.value()));
}

}  // namespace
}  // namespace sbdem
