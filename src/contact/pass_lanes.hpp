// Shared by the contact passes (pair_forces.cpp, wall_forces.cpp): the chunk size, the
// record offsets, what a leaving contact needs, and the pack helpers both passes call (stores
// of lanes, the gather of the springs). Constants, one struct and templates: each pass inlines
// them into its flatten entry points, so a helper here compiles to the code it did in one file.
#pragma once
#include <cstdint>
#include <vector>

#include "sbdem/contact/pair_forces.hpp"

// Pack-valued helpers below are only ever inlined into the flatten entry points.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"

namespace sbdem::contact_pass {

inline constexpr std::size_t kChunk = 128;  // pairs per chunk: the chunk's buffers stay in L1
inline constexpr std::size_t kMaxLanes = 8;

// Field offsets in PairKinematics.
inline constexpr int kX = PairKinematics::kX, kRadius = PairKinematics::kRadius;
inline constexpr int kVPred = PairKinematics::kVPred, kWPred = PairKinematics::kWPred;
inline constexpr int kVHalf = PairKinematics::kVHalf, kWHalf = PairKinematics::kWHalf;

// What a pair that leaves contact needs besides the list: the energy its spring still held
// is lost (sliding dissipation; counted by the rank that owns the first particle).
struct LeavingContacts {
  ContactPower& power;
  double half_k_t;  // N/m, k_t / 2
  std::size_t n_owned;
  double half_k_r_per_r2 = 0.0;    // N m/rad/m^2, rolling: k_r / (2 R*^2) of a leaving contact
  const double* radius = nullptr;  // m, the particles' radii (rolling: R* of a leaving pair)
};

// The lanes to consecutive doubles from `at` (no alignment needed).
template <int W>
void store_lanes(const Pack<W>& v, double* at) {
  __builtin_memcpy(at, &v, sizeof(Pack<W>));
}
template <int W>
void store_lanes(const Twin<Pack<W>>& v, double* at) {
  store_lanes<W>(v.lo, at), store_lanes<W>(v.hi, at + W);
}
template <int W, class R>
void store3(V3<R> v, double* x, double* y, double* z) {
  store_lanes<W>(v.x, x), store_lanes<W>(v.y, y), store_lanes<W>(v.z, z);
}

// Lane l := field[index[l]] (the springs, one Vec3 per pair).
template <int W>
Pack<W> build(const double* e, std::size_t stride) {
  if constexpr (W == 2) {
    return Pack<2>{e[0], e[stride]};
  } else {
    const Pack<W / 2> lo = build<W / 2>(e, stride), hi = build<W / 2>(e + W / 2 * stride, stride);
    if constexpr (W == 4)
      return __builtin_shufflevector(lo, hi, 0, 1, 2, 3);
    else
      return __builtin_shufflevector(lo, hi, 0, 1, 2, 3, 4, 5, 6, 7);
  }
}
template <int W>
void gather(const std::vector<Vec3>& field, const std::uint32_t* index, V3<Pack<W>>& out) {
  Vec3 e[W];
  for (int l = 0; l < W; ++l) e[l] = field[index[l]];
  out = {build<W>(&e[0].x, 3), build<W>(&e[0].y, 3), build<W>(&e[0].z, 3)};
}
template <int W>
void gather(const std::vector<Vec3>& field, const std::uint32_t* index, V3<Twin<Pack<W>>>& out) {
  V3<Pack<W>> lo, hi;
  gather<W>(field, index, lo);
  gather<W>(field, index + W, hi);
  out = {{lo.x, hi.x}, {lo.y, hi.y}, {lo.z, hi.z}};
}

}  // namespace sbdem::contact_pass

#pragma GCC diagnostic pop
