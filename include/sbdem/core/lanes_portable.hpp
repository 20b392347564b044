// The lane helpers in portable C++ (see pack.hpp), for any target: the same results as the
// x86 intrinsics, lane by lane. A pack's square root is each lane's correctly rounded square
// root (NEON's fsqrt on aarch64, std::sqrt per lane elsewhere); a mask's lanes become bits by a
// loop; the compaction appends one entry per lane and advances by the lane's bit (no branch).
// GCC maps the 16-byte packs to NEON registers on aarch64 and splits wider ones.
#pragma once
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "sbdem/core/pack.hpp"

#if defined(__aarch64__)
#include <arm_neon.h>
#endif

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"  // packs never cross a non-inlined call

namespace sbdem::portable_lanes {

inline Pack<2> lane_sqrt(Pack<2> x) {
#if defined(__aarch64__)
  return reinterpret_cast<Pack<2>>(vsqrtq_f64(reinterpret_cast<float64x2_t>(x)));
#else
  return Pack<2>{std::sqrt(x[0]), std::sqrt(x[1])};
#endif
}
// Wider packs: W / 2 packs of 2.
template <int W>
inline Pack<W> sqrt_by_pairs(Pack<W> x) {
  Pack<2> part[W / 2];
  __builtin_memcpy(part, &x, sizeof x);
  for (Pack<2>& p : part) p = lane_sqrt(p);
  __builtin_memcpy(&x, part, sizeof x);
  return x;
}
inline Pack<4> lane_sqrt(Pack<4> x) {
  return sqrt_by_pairs<4>(x);
}
inline Pack<8> lane_sqrt(Pack<8> x) {
  return sqrt_by_pairs<8>(x);
}

// Lane l of a comparison mask (0 or all ones per lane) as bit l.
template <int W>
inline unsigned mask_bits(typename PackOf<W>::bits m) {
  unsigned bits = 0;
  for (int l = 0; l < W; ++l) bits |= static_cast<unsigned>(m[l] & 1) << l;
  return bits;
}
inline unsigned lane_bits(PackOf<2>::bits m) {
  return mask_bits<2>(m);
}
inline unsigned lane_bits(PackOf<4>::bits m) {
  return mask_bits<4>(m);
}
inline unsigned lane_bits(PackOf<8>::bits m) {
  return mask_bits<8>(m);
}

// Appends the list entries q0 + l of the set bits of `bits` (4 lanes) to b at n, in order
// (b: any struct of arrays pair, first, second and image). Every lane's entry is written at the
// current count, which then advances by the lane's bit: slots past the count of set bits hold
// a skipped entry.
template <class Slots>
inline void compact_quad(Slots& b, std::size_t n, std::uint32_t q0, const std::uint32_t* first,
                         const std::uint32_t* second, const std::int8_t* image, unsigned bits) {
  for (unsigned l = 0; l < 4; ++l) {
    b.pair[n] = q0 + l, b.first[n] = first[l], b.second[n] = second[l], b.image[n] = image[l];
    n += bits >> l & 1u;
  }
}

}  // namespace sbdem::portable_lanes

#pragma GCC diagnostic pop
