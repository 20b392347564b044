// Packs of W doubles (GCC vector extensions) and the one choice of lane helpers per build.
//
// The helpers that need instructions of one architecture (a pack's square root, a mask's lanes
// as bits, the compaction of list entries) come in two sets with the same results: x86-64
// intrinsics (SSE2, AVX2, AVX-512, compiled by target attribute and picked at run time), and
// portable C++ (NEON's square root on aarch64), for every other target, or for x86-64 when
// configured with SBDEM_SIMD=generic (CMake; it defines SBDEM_SIMD_GENERIC). The choice is made
// here, once: SBDEM_LANES_X86 is 1 for the intrinsics, 0 for the portable set.
#pragma once
#include <cstdint>

#if defined(__x86_64__) && !defined(SBDEM_SIMD_GENERIC)
#define SBDEM_LANES_X86 1
#else
#define SBDEM_LANES_X86 0
#endif

namespace sbdem {

template <int W>
struct PackOf;
template <>
struct PackOf<2> {
  typedef double type __attribute__((vector_size(16)));
  typedef std::int64_t bits __attribute__((vector_size(16)));
};
template <>
struct PackOf<4> {
  typedef double type __attribute__((vector_size(32)));
  typedef std::int64_t bits __attribute__((vector_size(32)));
};
template <>
struct PackOf<8> {
  typedef double type __attribute__((vector_size(64)));
  typedef std::int64_t bits __attribute__((vector_size(64)));
};
template <int W>
using Pack = typename PackOf<W>::type;

}  // namespace sbdem
