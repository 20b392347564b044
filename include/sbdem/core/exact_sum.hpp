// A sum of doubles that does not depend on the order of its terms: each term is added exactly
// to a fixed-point number of kLimbs 32-bit limbs (held in int64 so that many additions can
// wait before their carries are propagated) whose lowest bit is 2^kLowestBit. A term whose
// bits fall below 2^kLowestBit is truncated toward zero on its own, before it is added, so
// even that is independent of the order; terms above 2^kHighestBit, infinities and NaNs make
// the sum NaN. Two ranks' sums add limb by limb (integers: exact, associative), so a sum over
// ranks has the same bits on any number of ranks in any order (domain/collective.hpp
// sum_in_place). value() rounds the exact sum to a double (to within one unit in the last
// place, the same bits for the same sum).
#pragma once
#include <array>
#include <cstdint>

namespace sbdem {

class ExactSum {
 public:
  static constexpr int kLimbs = 20;
  static constexpr int kLowestBit = -340;  // weight of the lowest bit: 2^-340 (about 4e-103)
  static constexpr int kHighestBit = 280;  // terms of magnitude >= 2^280 (about 2e84): NaN
  static constexpr std::int64_t kAddsBeforeCarry = std::int64_t{1} << 30;

  ExactSum& operator+=(double x);
  ExactSum& operator+=(const ExactSum& other);
  // The sum rounded to a double (NaN after a term out of range).
  double value() const;

  // The limbs (carries propagated) and the out-of-range flag, for a sum over ranks: limb-wise
  // integer sums of two ExactSums' words are the words of their sum.
  static constexpr int kWords = kLimbs + 1;
  std::array<std::int64_t, kWords> words() const;
  static ExactSum from_words(const std::array<std::int64_t, kWords>& w);

 private:
  void propagate_carries();
  std::array<std::int64_t, kLimbs> limb_{};  // limb j weighs 2^(kLowestBit + 32 j)
  std::int64_t adds_ = 0;                    // additions since the carries were propagated
  bool out_of_range_ = false;
};

}  // namespace sbdem
