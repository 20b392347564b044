// ExactSum (see the header). A term x = M 2^e with the integer |M| < 2^53 (frexp) lands at bit
// p = e - kLowestBit: |M| shifted by p mod 32 spans at most 85 bits, three limbs from p / 32,
// each receiving less than 2^32 in magnitude (with the term's sign). Carries are propagated
// every kAddsBeforeCarry additions (each limb then stays below 2^63) and before words() and
// value(). value() takes the magnitude (negating the limbs when the top one is negative) and
// sums the limbs from the top down in long double, which holds the leading 64 bits.
#include "sbdem/core/exact_sum.hpp"

#include <cmath>
#include <limits>

namespace sbdem {

ExactSum& ExactSum::operator+=(double x) {
  if (x == 0.0) return *this;
  if (!std::isfinite(x) || std::fabs(x) >= std::ldexp(1.0, kHighestBit)) {
    out_of_range_ = true;
    return *this;
  }
  int e = 0;
  const double m = std::frexp(std::fabs(x), &e);                  // |x| = m 2^e, m in [0.5, 1)
  auto mantissa = static_cast<std::uint64_t>(std::ldexp(m, 53));  // exact: |x| = M 2^(e-53)
  int p = e - 53 - kLowestBit;
  if (p < 0) {  // below the lowest bit: truncated, this term alone
    mantissa = -p >= 64 ? 0 : mantissa >> -p;
    p = 0;
  }
  __extension__ typedef unsigned __int128 u128;
  const u128 shifted = static_cast<u128>(mantissa) << (p % 32);
  const std::int64_t sign = x < 0.0 ? -1 : 1;
  const int j = p / 32;
  for (int k = 0; k < 3 && j + k < kLimbs; ++k)
    limb_[j + k] += sign * static_cast<std::int64_t>((shifted >> (32 * k)) & 0xffffffffu);
  if (++adds_ >= kAddsBeforeCarry) propagate_carries();
  return *this;
}

ExactSum& ExactSum::operator+=(const ExactSum& other) {
  const std::array<std::int64_t, kWords> a = words(), b = other.words();
  std::array<std::int64_t, kWords> s{};
  for (int k = 0; k < kWords; ++k) s[k] = a[k] + b[k];
  return *this = from_words(s);
}

// Every limb but the top one into [0, 2^32), its excess carried up (arithmetic shift: floor).
void ExactSum::propagate_carries() {
  for (int j = 0; j + 1 < kLimbs; ++j) {
    const std::int64_t carry = limb_[j] >> 32;
    limb_[j] -= carry * (std::int64_t{1} << 32);
    limb_[j + 1] += carry;
  }
  adds_ = 0;
}

std::array<std::int64_t, ExactSum::kWords> ExactSum::words() const {
  ExactSum c = *this;
  c.propagate_carries();
  std::array<std::int64_t, kWords> w{};
  for (int j = 0; j < kLimbs; ++j) w[j] = c.limb_[j];
  w[kLimbs] = c.out_of_range_ ? 1 : 0;
  return w;
}

ExactSum ExactSum::from_words(const std::array<std::int64_t, kWords>& w) {
  ExactSum s;
  for (int j = 0; j < kLimbs; ++j) s.limb_[j] = w[j];
  s.out_of_range_ = w[kLimbs] != 0;
  s.propagate_carries();
  return s;
}

double ExactSum::value() const {
  if (out_of_range_) return std::numeric_limits<double>::quiet_NaN();
  ExactSum c = *this;
  c.propagate_carries();
  const bool negative = c.limb_[kLimbs - 1] < 0;
  if (negative) {
    for (std::int64_t& l : c.limb_) l = -l;
    c.propagate_carries();
  }
  long double v = 0.0L;
  for (int j = kLimbs - 1; j >= 0; --j)
    v += std::ldexp(static_cast<long double>(c.limb_[j]), kLowestBit + 32 * j);
  const auto d = static_cast<double>(v);
  return negative ? -d : d;
}

}  // namespace sbdem
