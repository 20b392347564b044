// The lane helpers in x86-64 intrinsics (see pack.hpp): a pack's square root by the
// instruction of its width (correctly rounded, like std::sqrt), a comparison mask's lanes as
// bits (movemask), and the compaction of four list entries by one permutation (a table of
// lane orders, AVX vpermilps). Each function carries the target attribute of its instruction
// set; it is inlined into the flatten entry points of that set (the contact passes).
#pragma once
#include <immintrin.h>

#include <cstddef>
#include <cstdint>

#include "sbdem/core/pack.hpp"

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"  // packs never cross a non-inlined call

namespace sbdem::x86_lanes {

inline Pack<2> lane_sqrt(Pack<2> x) {
  return _mm_sqrt_pd(x);
}
__attribute__((target("avx"))) inline Pack<4> lane_sqrt(Pack<4> x) {
  return _mm256_sqrt_pd(x);
}
__attribute__((target("avx512f"))) inline Pack<8> lane_sqrt(Pack<8> x) {
  return _mm512_mask_sqrt_pd(x, 0xFF, x);
}

// Lane l of a comparison mask as bit l.
inline unsigned lane_bits(PackOf<2>::bits m) {
  return static_cast<unsigned>(_mm_movemask_pd(reinterpret_cast<__m128d>(m)));
}
__attribute__((target("avx"))) inline unsigned lane_bits(PackOf<4>::bits m) {
  return static_cast<unsigned>(_mm256_movemask_pd(reinterpret_cast<__m256d>(m)));
}
__attribute__((target("avx512f,avx512dq"))) inline unsigned lane_bits(PackOf<8>::bits m) {
  return static_cast<unsigned>(_mm512_movepi64_mask(reinterpret_cast<__m512i>(m)));
}

// Lanes of the set bits of a 4-bit mask, in order (the rest: 0).
alignas(64) inline constexpr std::int32_t kCompact4[16][4] = {
    {0, 0, 0, 0}, {0, 0, 0, 0}, {1, 0, 0, 0}, {0, 1, 0, 0}, {2, 0, 0, 0}, {0, 2, 0, 0},
    {1, 2, 0, 0}, {0, 1, 2, 0}, {3, 0, 0, 0}, {0, 3, 0, 0}, {1, 3, 0, 0}, {0, 1, 3, 0},
    {2, 3, 0, 0}, {0, 2, 3, 0}, {1, 2, 3, 0}, {0, 1, 2, 3}};

// The 32-bit lanes of v in the order `lanes` gives (AVX vpermilps).
__attribute__((target("avx2"))) inline __m128i permute4(__m128i v, __m128i lanes) {
  return _mm_castps_si128(_mm_permutevar_ps(_mm_castsi128_ps(v), lanes));
}

// Appends the list entries q0 + l of the set bits of `bits` (4 lanes) to b at n: pair, first,
// second and image moved by one permutation each (AVX: four 32-bit lanes). b: any struct of
// arrays pair, first, second (std::uint32_t) and image (std::int32_t). All four slots are
// written; those past the count of set bits hold lane 0's entry.
template <class Slots>
__attribute__((target("avx2"))) inline void compact_quad(Slots& b, std::size_t n, std::uint32_t q0,
                                                         const std::uint32_t* first,
                                                         const std::uint32_t* second,
                                                         const std::int8_t* image, unsigned bits) {
  const __m128i lanes = _mm_load_si128(reinterpret_cast<const __m128i*>(kCompact4[bits]));
  std::int32_t img4 = 0;
  __builtin_memcpy(&img4, image, 4);
  const __m128i q = _mm_add_epi32(_mm_set1_epi32(static_cast<int>(q0)), lanes);
  _mm_storeu_si128(reinterpret_cast<__m128i*>(b.pair + n), q);
  _mm_storeu_si128(reinterpret_cast<__m128i*>(b.first + n),
                   permute4(_mm_loadu_si128(reinterpret_cast<const __m128i*>(first)), lanes));
  _mm_storeu_si128(reinterpret_cast<__m128i*>(b.second + n),
                   permute4(_mm_loadu_si128(reinterpret_cast<const __m128i*>(second)), lanes));
  _mm_storeu_si128(reinterpret_cast<__m128i*>(b.image + n),
                   permute4(_mm_cvtepi8_epi32(_mm_cvtsi32_si128(img4)), lanes));
}

}  // namespace sbdem::x86_lanes

#pragma GCC diagnostic pop
