// The lane helpers that need an architecture's instructions (pack.hpp) against their
// definitions, lane by lane and bit for bit: a pack's square root is every lane's std::sqrt,
// a mask's bits are its lanes, the compaction appends the entries of the set bits in order.
// Checked for the helpers of this build (x86 intrinsics or portable C++, NEON on aarch64) and,
// in an x86-64 build, for the portable ones against the intrinsics on every width the CPU has
// (the x86 helpers run inside entry points of their instruction set, as in the passes).
// (Exact comparison: a regression check, no tolerance.)
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "sbdem/core/lanes.hpp"
#include "sbdem/core/lanes_portable.hpp"

#pragma GCC diagnostic ignored "-Wpsabi"

namespace {

using namespace sbdem;

// Inputs: random magnitudes over many decades, both signs, and the special values.
std::vector<double> inputs() {
  std::mt19937_64 rng(30);
  std::uniform_real_distribution<double> mantissa(1.0, 2.0);
  std::uniform_int_distribution<int> exponent(-300, 300);
  std::vector<double> x = {0.0,    -0.0, 1.0,   2.0, 4.0, std::numeric_limits<double>::infinity(),
                           1e-310, 0.25, 1e300, 3.0, 5.0, std::numeric_limits<double>::min()};
  for (int k = 0; k < 4000; ++k) {
    const double v = std::ldexp(mantissa(rng), exponent(rng));
    x.push_back(k % 7 == 0 ? -v : v);
  }
  while (x.size() % 8 != 0) x.push_back(1.0);
  return x;
}

// What a helper set gives for W lanes from memory: square roots, and the bits of a < b.
struct Ops {
  double root[8];
  unsigned bits;
};

template <int W, bool kX86>
void ops(const double* a, const double* b, Ops& out) {
  const Pack<W> x = load_pack<W>(a), y = load_pack<W>(b);
#if SBDEM_LANES_X86
  if constexpr (kX86) {
    const Pack<W> r = x86_lanes::lane_sqrt(x);
    std::memcpy(out.root, &r, sizeof r);
    out.bits = x86_lanes::lane_bits(x < y);
    return;
  }
#endif
  const Pack<W> r = portable_lanes::lane_sqrt(x);
  std::memcpy(out.root, &r, sizeof r);
  out.bits = portable_lanes::lane_bits(x < y);
}

void same_root(double got, double want, const char* what, double x) {
  if (std::isnan(want)) {
    EXPECT_TRUE(std::isnan(got)) << what << " sqrt(" << x << ")";
  } else {
    EXPECT_EQ(std::memcmp(&got, &want, sizeof got), 0) << what << " sqrt(" << x << ") = " << got;
  }
}

// Every group of W inputs through `f` against std::sqrt and the lane-by-lane comparison.
template <int W, class F>
void check_ops(F f, const char* what) {
  const std::vector<double> x = inputs();
  for (std::size_t k = 0; k + 2 * W <= x.size(); k += W) {
    Ops o{};
    f(x.data() + k, x.data() + k + W, o);
    unsigned want_bits = 0;
    for (int l = 0; l < W; ++l) {
      same_root(o.root[l], std::sqrt(x[k + l]), what, x[k + l]);
      want_bits |= static_cast<unsigned>(x[k + l] < x[k + W + l]) << l;
    }
    EXPECT_EQ(o.bits, want_bits) << what;
  }
}

TEST(Lanes, PortableHelpersMatchTheirDefinitions) {
  check_ops<2>(ops<2, false>, "portable, 2 lanes");
  check_ops<4>(ops<4, false>, "portable, 4 lanes");
  check_ops<8>(ops<8, false>, "portable, 8 lanes");
}

// Compaction of 4 list entries: the first popcount(bits) slots hold the entries of the set
// bits in lane order (the slots after them are not part of the result).
struct Slots {
  std::uint32_t pair[4], first[4], second[4];
  std::int32_t image[4];
};

template <class F>
void check_compaction(F compact, const char* what) {
  const std::uint32_t first[4] = {11, 12, 13, 14}, second[4] = {21, 22, 23, 24};
  const std::int8_t image[4] = {0, -1, 1, 0};
  for (unsigned bits = 0; bits < 16; ++bits) {
    Slots out{};
    compact(out, 0, 100u, first, second, image, bits);
    int n = 0;
    for (unsigned l = 0; l < 4; ++l) {
      if (!(bits >> l & 1u)) continue;
      EXPECT_EQ(out.pair[n], 100u + l) << what << " bits " << bits;
      EXPECT_EQ(out.first[n], first[l]) << what << " bits " << bits;
      EXPECT_EQ(out.second[n], second[l]) << what << " bits " << bits;
      EXPECT_EQ(out.image[n], image[l]) << what << " bits " << bits;
      ++n;
    }
  }
}

TEST(Lanes, PortableCompactionKeepsTheSetLanesInOrder) {
  check_compaction(portable_lanes::compact_quad<Slots>, "portable");
}

#if SBDEM_LANES_X86
// The x86 helpers inside entry points of their instruction sets (as the passes call them).
__attribute__((flatten)) void x86_ops2(const double* a, const double* b, Ops& o) {
  ops<2, true>(a, b, o);
}
__attribute__((target("avx2"), flatten)) void x86_ops4(const double* a, const double* b, Ops& o) {
  ops<4, true>(a, b, o);
}
__attribute__((target("avx512f,avx512dq,avx512vl"), flatten)) void x86_ops8(const double* a,
                                                                            const double* b,
                                                                            Ops& o) {
  ops<8, true>(a, b, o);
}
__attribute__((target("avx2"), flatten)) void x86_compact(Slots& out, std::size_t n,
                                                          std::uint32_t q0,
                                                          const std::uint32_t* first,
                                                          const std::uint32_t* second,
                                                          const std::int8_t* image, unsigned bits) {
  x86_lanes::compact_quad(out, n, q0, first, second, image, bits);
}

TEST(Lanes, X86HelpersGiveThePortableBits) {
  check_ops<2>(x86_ops2, "sse2");
  if (static_cast<int>(best_simd_level()) >= static_cast<int>(SimdLevel::avx2)) {
    check_ops<4>(x86_ops4, "avx2");
    check_compaction(x86_compact, "avx2");
  }
  if (best_simd_level() == SimdLevel::avx512) check_ops<8>(x86_ops8, "avx512");
}
#endif

}  // namespace
