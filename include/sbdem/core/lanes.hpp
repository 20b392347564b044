// Packs of W doubles for running the one contact kernel over W contacts at once.
//
// A pack is a GCC vector extension (`double` x W); its +, -, *, / and comparisons are the
// element-wise IEEE operations, so every lane computes exactly what the scalar code computes
// (with -ffp-contract=off there is no FMA contraction, and nothing is reordered): a pack
// kernel gives the same bits as the scalar kernel, lane by lane, on any instruction set.
// Branches become selects (`pick`): both sides are computed, the mask chooses one, which is
// bitwise the same as branching. Masks are the comparison results (0 or all ones per lane;
// `bool` for scalars), combined with `&`.
//
// The pack code is compiled for the instruction set of the function it is finally inlined
// into: callers are `flatten` functions with a `target` attribute (the contact passes), and
// lane_sqrt picks that set's square-root instruction (correctly rounded, like std::sqrt).
// Comparisons against a scalar, and `&` of two masks, must be avoided in such code: GCC 12
// lowers them lane by lane there (compare packs with packs, nest selects instead).
// The helpers that need an architecture's instructions (lane_sqrt, lane_bits, compact_quad)
// are x86-64 intrinsics or portable C++, chosen once per build (pack.hpp); the rest is the
// same C++ on every target.
#pragma once
#include <cmath>
#include <cstdint>
#include <type_traits>

#include "sbdem/core/pack.hpp"
#include "sbdem/core/vec3.hpp"
#if SBDEM_LANES_X86
#include "sbdem/core/lanes_x86.hpp"
#else
#include "sbdem/core/lanes_portable.hpp"
#endif

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"  // packs never cross a non-inlined call

namespace sbdem {

// Pack width of the contact passes and the neighbour search: chosen once from the CPU, or set
// (e.g. to compare the paths). Every width gives the same bits. An x86-64 build has sse2, avx2
// and avx512 (value: doubles per pack); a portable build (pack.hpp) has only `generic`, the
// portable lanes on packs of 2 (the pass of sse2 in portable C++).
enum class SimdLevel { generic = 1, sse2 = 2, avx2 = 4, avx512 = 8 };
SimdLevel best_simd_level();           // widest the CPU and the build support
SimdLevel simd_level();                // in use (best_simd_level() unless set)
void set_simd_level(SimdLevel level);  // throws std::invalid_argument if CPU or build lack it
const char* simd_name(SimdLevel level);

#if SBDEM_LANES_X86
using x86_lanes::compact_quad;
using x86_lanes::lane_bits;
using x86_lanes::lane_sqrt;
#else
using portable_lanes::compact_quad;
using portable_lanes::lane_bits;
using portable_lanes::lane_sqrt;
#endif

// Vector of three packs (lane l holds one contact's vector), with Vec3's operations.
template <class R>
struct V3 {
  R x, y, z;
};
template <class R>
inline V3<R> operator+(V3<R> a, V3<R> b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
template <class R>
inline V3<R> operator-(V3<R> a, V3<R> b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
template <class R>
inline V3<R> operator-(V3<R> a) {
  return {-a.x, -a.y, -a.z};
}
template <class R, class S>
inline V3<R> operator*(S s, V3<R> a) {
  return {s * a.x, s * a.y, s * a.z};
}
template <class R>
inline V3<R>& operator+=(V3<R>& a, V3<R> b) {
  return a = a + b;
}
template <class R>
inline R dot(V3<R> a, V3<R> b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <class R>
inline V3<R> cross(V3<R> a, V3<R> b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
template <class R>
inline R norm2(V3<R> a) {
  return dot(a, a);
}

// The vector type of the kernel for a number type: Vec3 for double, V3 for packs.
template <class R>
using Vec3Of = std::conditional_t<std::is_same_v<R, double>, Vec3, V3<R>>;

// Selects: lane-wise m ? a : b.
template <class M, class R>
inline R pick(M m, R a, R b) {
  return m ? a : b;
}
template <class M>
inline Vec3 pick(M m, Vec3 a, Vec3 b) {
  return {m ? a.x : b.x, m ? a.y : b.y, m ? a.z : b.z};
}
template <class M, class R>
inline V3<R> pick(M m, V3<R> a, V3<R> b) {
  return {m ? a.x : b.x, m ? a.y : b.y, m ? a.z : b.z};
}

// |x| by clearing the sign bit, like std::fabs (also for -0.0 and NaN).
inline double lane_abs(double x) {
  return std::fabs(x);
}
template <class R>
inline R lane_abs(R x) {
  using Bits = decltype(x < x);
  return reinterpret_cast<R>(reinterpret_cast<Bits>(x) & (Bits{} + INT64_MAX));
}

inline double lane_sqrt(double x) {
  return std::sqrt(x);
}

// Two packs driven as one of twice the lanes: every operation applies to both halves, one
// after the other in the code, so the two halves' dependency chains (the kernel's square
// roots and divisions) overlap in the core instead of waiting in turn. The AVX2 pair pass
// runs the kernel on Twin<Pack<4>> (8 lanes, like the AVX-512 pass); each lane still does the
// scalar operations, so the bits do not change.
template <class P>
struct Twin {
  P lo, hi;
};
template <class M>
struct TwinMask {
  M lo, hi;
};
template <class P>
inline Twin<P> operator+(Twin<P> a, Twin<P> b) {
  return {a.lo + b.lo, a.hi + b.hi};
}
template <class P>
inline Twin<P> operator-(Twin<P> a, Twin<P> b) {
  return {a.lo - b.lo, a.hi - b.hi};
}
template <class P>
inline Twin<P> operator*(Twin<P> a, Twin<P> b) {
  return {a.lo * b.lo, a.hi * b.hi};
}
template <class P>
inline Twin<P> operator/(Twin<P> a, Twin<P> b) {
  return {a.lo / b.lo, a.hi / b.hi};
}
template <class P>
inline Twin<P> operator*(double s, Twin<P> a) {
  return {s * a.lo, s * a.hi};
}
template <class P>
inline Twin<P> operator/(double s, Twin<P> a) {
  return {s / a.lo, s / a.hi};
}
template <class P>
inline Twin<P> operator-(Twin<P> a) {
  return {-a.lo, -a.hi};
}
template <class P>
inline Twin<P>& operator+=(Twin<P>& a, Twin<P> b) {
  return a = a + b;
}
template <class P>
inline auto operator<(Twin<P> a, Twin<P> b) {
  return TwinMask<decltype(a.lo < b.lo)>{a.lo < b.lo, a.hi < b.hi};
}
template <class P>
inline auto operator>(Twin<P> a, Twin<P> b) {
  return b < a;
}
template <class P>
inline auto operator!=(Twin<P> a, Twin<P> b) {
  return TwinMask<decltype(a.lo != b.lo)>{a.lo != b.lo, a.hi != b.hi};
}
template <class M, class P>
inline Twin<P> pick(TwinMask<M> m, Twin<P> a, Twin<P> b) {
  return {m.lo ? a.lo : b.lo, m.hi ? a.hi : b.hi};
}
template <class M, class P>
inline V3<Twin<P>> pick(TwinMask<M> m, V3<Twin<P>> a, V3<Twin<P>> b) {
  return {pick(m, a.x, b.x), pick(m, a.y, b.y), pick(m, a.z, b.z)};
}
template <class P>
inline Twin<P> lane_abs(Twin<P> x) {
  return {lane_abs(x.lo), lane_abs(x.hi)};
}
template <class P>
inline Twin<P> lane_sqrt(Twin<P> x) {
  return {lane_sqrt(x.lo), lane_sqrt(x.hi)};
}

// W consecutive doubles from memory as a pack (no alignment needed).
template <int W>
inline Pack<W> load_pack(const double* x) {
  Pack<W> v;
  __builtin_memcpy(&v, x, sizeof(Pack<W>));
  return v;
}

// In-place transpose of a W x W block: row r (lane r's W consecutive fields) becomes
// column r (field r of every lane). Shuffles only: values are moved, never computed.
template <int W>
inline void transpose(Pack<W>* m);
template <>
inline void transpose<2>(Pack<2>* m) {
  const Pack<2> a = m[0], b = m[1];
  m[0] = __builtin_shufflevector(a, b, 0, 2);
  m[1] = __builtin_shufflevector(a, b, 1, 3);
}
template <>
inline void transpose<4>(Pack<4>* m) {
  const Pack<4> t0 = __builtin_shufflevector(m[0], m[1], 0, 4, 2, 6);
  const Pack<4> t1 = __builtin_shufflevector(m[0], m[1], 1, 5, 3, 7);
  const Pack<4> t2 = __builtin_shufflevector(m[2], m[3], 0, 4, 2, 6);
  const Pack<4> t3 = __builtin_shufflevector(m[2], m[3], 1, 5, 3, 7);
  m[0] = __builtin_shufflevector(t0, t2, 0, 1, 4, 5);
  m[1] = __builtin_shufflevector(t1, t3, 0, 1, 4, 5);
  m[2] = __builtin_shufflevector(t0, t2, 2, 3, 6, 7);
  m[3] = __builtin_shufflevector(t1, t3, 2, 3, 6, 7);
}
template <>
inline void transpose<8>(Pack<8>* m) {
  Pack<8> t[8], u[8];
  for (int k = 0; k < 8; k += 2) {  // pairs of rows: 2 x 2 blocks
    t[k] = __builtin_shufflevector(m[k], m[k + 1], 0, 8, 2, 10, 4, 12, 6, 14);
    t[k + 1] = __builtin_shufflevector(m[k], m[k + 1], 1, 9, 3, 11, 5, 13, 7, 15);
  }
  for (int k = 0; k < 8; k += 4) {  // 4 x 4 blocks
    u[k] = __builtin_shufflevector(t[k], t[k + 2], 0, 1, 8, 9, 4, 5, 12, 13);
    u[k + 1] = __builtin_shufflevector(t[k + 1], t[k + 3], 0, 1, 8, 9, 4, 5, 12, 13);
    u[k + 2] = __builtin_shufflevector(t[k], t[k + 2], 2, 3, 10, 11, 6, 7, 14, 15);
    u[k + 3] = __builtin_shufflevector(t[k + 1], t[k + 3], 2, 3, 10, 11, 6, 7, 14, 15);
  }
  for (int k = 0; k < 4; ++k) {  // 8 x 8
    m[k] = __builtin_shufflevector(u[k], u[k + 4], 0, 1, 2, 3, 8, 9, 10, 11);
    m[k + 4] = __builtin_shufflevector(u[k], u[k + 4], 4, 5, 6, 7, 12, 13, 14, 15);
  }
}

}  // namespace sbdem

#pragma GCC diagnostic pop
