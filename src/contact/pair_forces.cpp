// The pair pass: stage the partners' kinematics, pick the pairs in contact chunk by chunk,
// call the law's kernel (Law::evaluate) a pack of contacts at a time, add the results in list
// order (see the header). The wall passes are in wall_forces.cpp; helpers both use are in
// pass_lanes.hpp.
// Over 400 lines: the SIMD pair pass's three stages, its pack helpers and its entry points.
#include "sbdem/contact/pair_forces.hpp"

#include <algorithm>
#include <cstdlib>
#include <string>
#include <type_traits>
#include <utility>

#include "pass_lanes.hpp"
#include "sbdem/contact/laws.hpp"

// Pack-valued helpers below are only ever inlined into the flatten entry points.
#pragma GCC diagnostic ignored "-Wpsabi"

namespace sbdem {

namespace {

using namespace contact_pass;

// Contacts of one chunk in list order (padded to a whole number of packs) and the kernel's
// results for them, one entry per contact (structure of arrays, so packs load and store).
// Stage 1 compacts the contacts' list entries (pair, first, second, image) here, so the
// kernel and the sums read them from L1 instead of through the list index.
struct ChunkBuffers {
  static constexpr std::size_t kSize = kChunk + kMaxLanes;
  alignas(64) std::uint32_t pair[kSize];                         // list index
  alignas(64) std::uint32_t first[kSize], second[kSize];         // local particle indices
  alignas(64) std::int32_t image[kSize];                         // wedge image of second
  alignas(64) double fx[kSize], fy[kSize], fz[kSize];            // force on first
  alignas(64) double tix[kSize], tiy[kSize], tiz[kSize];         // torque on first
  alignas(64) double tjx[kSize], tjy[kSize], tjz[kSize];         // torque on second (first's frame)
  alignas(64) double sx[kSize], sy[kSize], sz[kSize];            // new spring
  alignas(64) double power[kSize], sliding[kSize], loss[kSize];  // see ContactPower
};
// With rolling (Law::kRolling), the chunk's new rolling angles too.
struct RollingChunkBuffers : ChunkBuffers {
  alignas(64) double rx[kSize], ry[kSize], rz[kSize];  // rad, new rolling angle
};
template <class Law>
using BuffersOf = std::conditional_t<Law::kRolling, RollingChunkBuffers, ChunkBuffers>;

// WedgeTransform::apply(k, v) for the pair pass, bit for bit: (c x - s y, s x + c y, z) with
// s = +-sin, the second component computed as c y - (-s) x (the same value). Written with
// lanes of one sign because GCC 12, in AVX-512 code, turns the scalar formula's mixed - and +
// into a fused multiply-add/subtract although -ffp-contract=off forbids it.
inline Vec3 rotated(double rot_cos, double rot_sin, int k, Vec3 v) {
  if (k == 0) return v;
  const double s = k > 0 ? rot_sin : -rot_sin;
  const Pack<2> r =
      Pack<2>{rot_cos, rot_cos} * Pack<2>{v.x, v.y} - Pack<2>{s, -s} * Pack<2>{v.y, v.x};
  return {r[0], r[1], v.z};
}
inline Vec3 rotated(const PairList& list, int k, Vec3 v) {
  return rotated(list.rot_cos, list.rot_sin, k, v);
}

// A pair that left contact: its spring (and rolling angle) and (kept) force are cleared.
template <bool kFriction, bool kStoreForces, bool kRolling>
void clear_pair(PairList& list, std::size_t q, const LeavingContacts& leave) {
  if constexpr (kFriction) {
    if (list.first[q] < leave.n_owned)
      leave.power.slide_J += leave.half_k_t * norm2(list.spring[q]);
    list.spring[q] = Vec3{};
  }
  if constexpr (kFriction && kRolling) {
    const double a_i = leave.radius[list.first[q]], a_j = leave.radius[list.second[q]];
    const double r_eff = (a_i * a_j) / (a_i + a_j);
    if (list.first[q] < leave.n_owned)
      leave.power.slide_J += leave.half_k_r_per_r2 * (r_eff * r_eff) * norm2(list.rolling[q]);
    list.rolling[q] = Vec3{};
  }
  if constexpr (kStoreForces) list.force[q] = Vec3{};
  list.touching[q] = 0;
}

// Stage 1, one pair: appends it to b if in contact (n counts them).
template <bool kFriction, bool kStoreForces, bool kRolling>
void find_contact(const PairKinematics* kin, PairList& list, std::size_t q, ChunkBuffers& b,
                  std::size_t& n, const LeavingContacts& leave) {
  const std::uint32_t i = list.first[q], j = list.second[q];
  const double* ri = kin[i].v;
  const double* rj = kin[j].v;
  const Vec3 xj = rotated(list, list.image[q], Vec3{rj[0], rj[1], rj[2]});
  const Vec3 d = Vec3{ri[0], ri[1], ri[2]} - xj;
  const double reach = ri[kRadius] + rj[kRadius];
  const unsigned contact = norm2(d) < reach * reach;
  b.pair[n] = static_cast<std::uint32_t>(q), b.first[n] = i, b.second[n] = j;
  b.image[n] = list.image[q];
  n += contact;
  if ((contact ^ 1u) & list.touching[q])
    clear_pair<kFriction, kStoreForces, kRolling>(list, q, leave);
  list.touching[q] = static_cast<std::uint8_t>(contact);
}

template <int W, class R>
V3<R> rotate(const PairList& list, R image, V3<R> v);

// W flag bytes (0 or 1) as W bits, and back (multiplications that move byte k's bit to bit
// 24 + k, and bit k to byte k, without carries).
template <int W>
unsigned byte_bits(const std::uint8_t* f) {
  if constexpr (W == 8) return byte_bits<4>(f) | byte_bits<4>(f + 4) << 4;
  std::uint32_t v = 0;
  __builtin_memcpy(&v, f, W);
  if constexpr (W == 2) return (v | v >> 7) & 3u;
  return (v * 0x01020408u) >> 24 & 0xFu;
}
template <int W>
void store_byte_bits(std::uint8_t* f, unsigned bits) {
  if constexpr (W == 8) {
    store_byte_bits<4>(f, bits & 0xFu), store_byte_bits<4>(f + 4, bits >> 4);
  } else {
    const std::uint32_t v =
        W == 2 ? (bits & 1u) | (bits & 2u) << 7 : (bits * 0x00204081u) & 0x01010101u;
    __builtin_memcpy(f, &v, W);
  }
}

// Appends the W entries q0 + l whose bit is set to b (returns the new count).
template <int W>
std::size_t compact(ChunkBuffers& b, std::size_t n, std::size_t q0, const PairList& list,
                    unsigned bits) {
  const std::uint32_t* first = list.first.data() + q0;
  const std::uint32_t* second = list.second.data() + q0;
  const std::int8_t* image = list.image.data() + q0;
  if constexpr (W == 2) {
    for (int l = 0; l < 2; ++l) {
      b.pair[n] = static_cast<std::uint32_t>(q0 + l), b.first[n] = first[l];
      b.second[n] = second[l], b.image[n] = image[l];
      n += bits >> l & 1u;
    }
    return n;
  } else {
    for (int h = 0; h < W; h += 4) {
      const unsigned quad = bits >> h & 0xFu;
      compact_quad(b, n, static_cast<std::uint32_t>(q0 + h), first + h, second + h, image + h,
                   quad);
      n += static_cast<std::size_t>(__builtin_popcount(quad));
    }
    return n;
  }
}

// Where stage 1 looks ahead for the prefetches: the partner's record (both cache lines) and
// its force and torque, one chunk ahead of the pair being tested.
constexpr std::size_t kPrefetchAhead = kChunk;

// Stage 1: the pairs of [begin, end) in contact, into b (returns their count, and pads the
// buffers to a whole number of packs); every pair's touching flag is set to whether it is in
// contact, and pairs that left contact are cleared. W pairs at a time: the same operations
// per lane as find_contact, so the same decisions. kPrefetch: prefetch the partners of the
// pairs one chunk ahead (their records and force and torque: the accesses that follow no
// stream the hardware could predict).
template <bool kFriction, bool kStoreForces, bool kRolling, bool kPrefetch, int W>
std::size_t find_contacts(const PairKinematics* kin, PairList& list, const ParticleStore& ps,
                          std::size_t begin, std::size_t end, ChunkBuffers& b,
                          const LeavingContacts& leave) {
  using P = Pack<W>;
  constexpr int kRow = W < 4 ? 4 : W;  // fields loaded per record: x, y, z, radius (and more)
  const std::uint32_t* first = list.first.data();
  const std::uint32_t* second = list.second.data();
  const std::size_t size = list.size();
  std::size_t n = 0, q0 = begin;
  for (; q0 + W <= end; q0 += W) {
    if constexpr (kPrefetch) {
      for (int l = 0; l < W; ++l) {
        const std::size_t q = q0 + l + kPrefetchAhead;
        if (q >= size) break;
        const std::uint32_t j = second[q];
        __builtin_prefetch(kin[j].v);
        __builtin_prefetch(kin[j].v + 8);
        __builtin_prefetch(&ps.force[j], 1);
        __builtin_prefetch(&ps.torque[j], 1);
      }
    }
    P xi[kRow], xj[kRow];
    for (int block = 0; block < 4; block += W) {
      for (int l = 0; l < W; ++l) {
        xi[block + l] = load_pack<W>(kin[first[q0 + l]].v + block);
        xj[block + l] = load_pack<W>(kin[second[q0 + l]].v + block);
      }
      transpose<W>(xi + block);
      transpose<W>(xj + block);
    }
    std::uint64_t image_bytes = 0;
    __builtin_memcpy(&image_bytes, list.image.data() + q0, W);
    V3<P> x_j{xj[0], xj[1], xj[2]};
    if (image_bytes != 0) {
      P image;
      for (int l = 0; l < W; ++l) image[l] = list.image[q0 + l];
      x_j = rotate<W>(list, image, x_j);
    }
    const V3<P> d = V3<P>{xi[0], xi[1], xi[2]} - x_j;
    const P reach = xi[kRadius] + xj[kRadius];
    const unsigned contact = lane_bits(norm2(d) < reach * reach);
    std::uint8_t* touching = list.touching.data() + q0;
    unsigned left = byte_bits<W>(touching) & ~contact;
    store_byte_bits<W>(touching, contact);
    n = compact<W>(b, n, q0, list, contact);
    for (int l = 0; left != 0; ++l, left >>= 1)
      if (left & 1u) clear_pair<kFriction, kStoreForces, kRolling>(list, q0 + l, leave);
  }
  for (; q0 < end; ++q0)
    find_contact<kFriction, kStoreForces, kRolling>(kin, list, q0, b, n, leave);
  for (std::size_t c = n; c % kMaxLanes != 0; ++c) {  // pad with copies of the last contact
    b.pair[c] = b.pair[n - 1], b.first[c] = b.first[n - 1], b.second[c] = b.second[n - 1];
    b.image[c] = b.image[n - 1];
  }
  return n;
}

// The kernel's number type in a pass: packs of W lanes, or (kTwin) twins of them, 2W lanes
// (see Twin). The helpers below take W explicitly and the pack or twin by type.
template <int W, bool kTwin>
using Lanes = std::conditional_t<kTwin, Twin<Pack<W>>, Pack<W>>;

template <int W>
double lane(const Pack<W>& r, int l) {
  return r[l];
}
template <int W>
double lane(const Twin<Pack<W>>& r, int l) {
  return l < W ? r.lo[l] : r.hi[l - W];
}
template <int W>
void set_lane(Pack<W>& r, int l, double x) {
  r[l] = x;
}
template <int W>
void set_lane(Twin<Pack<W>>& r, int l, double x) {
  if (l < W)
    r.lo[l] = x;
  else
    r.hi[l - W] = x;
}
// Every lane x, in the shape of `like`.
template <int W>
Pack<W> splat_as(const Pack<W>&, double x) {
  Pack<W> v;
  for (int l = 0; l < W; ++l) v[l] = x;
  return v;
}
template <int W>
Twin<Pack<W>> splat_as(const Twin<Pack<W>>& like, double x) {
  const Pack<W> half = splat_as<W>(like.lo, x);
  return {half, half};
}

// The 16 fields of the particles index[l] (one per lane) as 16 packs or twins.
template <int W>
void load_kinematics(const PairKinematics* kin, const std::uint32_t* index, Pack<W> (&f)[16]) {
  for (int block = 0; block < 16; block += W) {
    for (int l = 0; l < W; ++l) f[block + l] = load_pack<W>(kin[index[l]].v + block);
    transpose<W>(f + block);
  }
}
template <int W>
void load_kinematics(const PairKinematics* kin, const std::uint32_t* index,
                     Twin<Pack<W>> (&f)[16]) {
  Pack<W> lo[16], hi[16];
  load_kinematics<W>(kin, index, lo);
  load_kinematics<W>(kin, index + W, hi);
  for (int k = 0; k < 16; ++k) f[k] = {lo[k], hi[k]};
}

template <class R>
V3<R> field3(const R (&f)[16], int at) {
  return {f[at], f[at + 1], f[at + 2]};
}

// Lane-wise WedgeTransform::apply(image, v): the same operations, chosen by selects.
template <int W, class R>
V3<R> rotate(const PairList& list, R image, V3<R> v) {
  const R zero{};
  const R sin = splat_as<W>(image, list.rot_sin);
  const R s = pick(image > zero, sin, -sin);
  const V3<R> r{list.rot_cos * v.x - s * v.y, s * v.x + list.rot_cos * v.y, v.z};
  return pick(image != zero, r, v);
}

// Stage 2: the kernel over the chunk's n contacts, a pack (or twin) of lanes at a time,
// results into b. Returns the largest overlap of the chunk (a lane-wise select per pack: the
// guard's figure).
template <class Law, bool kFriction, int W, bool kTwin>
double contact_packs(const ContactParams& p, double dt_s, const PairKinematics* kin,
                     const PairList& list, std::size_t n, BuffersOf<Law>& b) {
  using R = Lanes<W, kTwin>;
  constexpr int L = kTwin ? 2 * W : W;
  static_assert(kMaxLanes % L == 0, "chunks are padded to kMaxLanes");
  R max_overlap{};
  for (std::size_t c0 = 0; c0 < n; c0 += L) {
    R fi[16], fj[16];
    load_kinematics<W>(kin, b.first + c0, fi);
    load_kinematics<W>(kin, b.second + c0, fj);
    V3<R> xj = field3(fj, kX), vj_pred = field3(fj, kVPred), wj_pred = field3(fj, kWPred);
    V3<R> vj_half = field3(fj, kVHalf), wj_half = field3(fj, kWHalf);
    bool seam = false;
    for (int l = 0; l < L; ++l) seam |= b.image[c0 + l] != 0;
    if (seam) {  // second's vectors into first's frame
      R image;
      for (int l = 0; l < L; ++l) set_lane<W>(image, l, b.image[c0 + l]);
      xj = rotate<W>(list, image, xj);
      vj_pred = rotate<W>(list, image, vj_pred);
      wj_pred = rotate<W>(list, image, wj_pred);
      vj_half = rotate<W>(list, image, vj_half);
      wj_half = rotate<W>(list, image, wj_half);
    }
    const V3<R> d = field3(fi, kX) - xj;
    const R a_i = fi[kRadius], a_j = fj[kRadius];
    const R dist = lane_sqrt(norm2(d));
    const R overlap = (a_i + a_j) - dist;
    max_overlap = pick(overlap > max_overlap, overlap, max_overlap);
    ContactKinematicsOf<R> k;
    k.normal = (1.0 / dist) * d;
    k.overlap = overlap;
    k.branch_i = a_i - 0.5 * overlap;
    k.branch_j = a_j - 0.5 * overlap;
    k.v_rel_pred = field3(fi, kVPred) - vj_pred;
    k.w_i_pred = field3(fi, kWPred);
    k.w_j_pred = wj_pred;
    if constexpr (Law::kPairShape) {
      const R cube_i = a_i * a_i * a_i, cube_j = a_j * a_j * a_j;
      k.r_eff = (a_i * a_j) / (a_i + a_j);
      k.m_eff = p.hertz.mass_per_cubic_radius * ((cube_i * cube_j) / (cube_i + cube_j));
      if constexpr (Law::kRolling) {  // I_r = 1 / (1/I_i + 1/I_j), I = (7/5) m a^2
        const R fifth_i = cube_i * (a_i * a_i), fifth_j = cube_j * (a_j * a_j);
        k.rolling_inertia =
            (1.4 * p.rolling.mass_per_cubic_radius) * ((fifth_i * fifth_j) / (fifth_i + fifth_j));
      }
    }
    V3<R> spring{}, theta{};
    if constexpr (kFriction) {
      k.v_rel_half = field3(fi, kVHalf) - vj_half;
      k.w_i_half = field3(fi, kWHalf);
      k.w_j_half = wj_half;
      gather<W>(list.spring, b.pair + c0, spring);
      if constexpr (Law::kRolling) gather<W>(list.rolling, b.pair + c0, theta);
    }
    const ContactResultOf<R> r = evaluate_law<Law, kFriction>(p, k, dt_s, spring, theta);
    store3<W>(r.force_i, b.fx + c0, b.fy + c0, b.fz + c0);
    store_lanes<W>(r.dashpot_power, b.power + c0);
    if constexpr (kFriction) {
      store3<W>(r.torque_i, b.tix + c0, b.tiy + c0, b.tiz + c0);
      store3<W>(r.torque_j, b.tjx + c0, b.tjy + c0, b.tjz + c0);
      store3<W>(spring, b.sx + c0, b.sy + c0, b.sz + c0);
      store_lanes<W>(r.sliding_power, b.sliding + c0);
      store_lanes<W>(r.slide_loss, b.loss + c0);
      if constexpr (Law::kRolling) store3<W>(theta, b.rx + c0, b.ry + c0, b.rz + c0);
    }
  }
  double m = 0.0;
  for (int l = 0; l < L; ++l) m = lane<W>(max_overlap, l) > m ? lane<W>(max_overlap, l) : m;
  return m;
}

// Stage 3: store the chunk's springs and forces, add the contacts to first and second in
// list order; the energy figures of the pairs whose first is owned (a pair with a ghost first
// is counted by the rank that owns it) go to power. (Arrays through local pointers and sums in
// locals: a byte store may alias anything, so members read through the list and the store
// would be reloaded after every store.)
template <bool kFriction, bool kStoreForces, class Buffers>
void add_contacts(PairList& list, std::size_t n, const Buffers& b, ParticleStore& ps,
                  ContactPower& power) {
  constexpr bool kRolling = std::is_same_v<Buffers, RollingChunkBuffers>;
  Vec3* theta = kRolling ? list.rolling.data() : nullptr;
  Vec3* pair_force = list.force.data();
  Vec3* spring = list.spring.data();
  Vec3* force = ps.force.data();
  Vec3* torque = ps.torque.data();
  const std::size_t n_owned = ps.n_owned;
  const double rot_cos = list.rot_cos, rot_sin = list.rot_sin;
  double dashpot_W = power.dashpot_W, sliding_W = power.sliding_W, slide_J = power.slide_J;
  for (std::size_t c = 0; c < n; ++c) {
    const std::uint32_t i = b.first[c], j = b.second[c];
    const int img = b.image[c];
    const double counted = i < n_owned ? 1.0 : 0.0;
    dashpot_W += counted * b.power[c];
    if constexpr (kFriction) {
      sliding_W += counted * b.sliding[c];
      slide_J += counted * b.loss[c];
    }
    const Vec3 f{b.fx[c], b.fy[c], b.fz[c]};
    if constexpr (kStoreForces) pair_force[b.pair[c]] = f;
    force[i] += f;
    force[j] += rotated(rot_cos, rot_sin, -img, -f);
    if constexpr (kFriction) {
      spring[b.pair[c]] = {b.sx[c], b.sy[c], b.sz[c]};
      if constexpr (kRolling) theta[b.pair[c]] = {b.rx[c], b.ry[c], b.rz[c]};
      torque[i] += Vec3{b.tix[c], b.tiy[c], b.tiz[c]};
      torque[j] += rotated(rot_cos, rot_sin, -img, Vec3{b.tjx[c], b.tjy[c], b.tjz[c]});
    }
  }
  power.dashpot_W = dashpot_W, power.sliding_W = sliding_W, power.slide_J = slide_J;
}

// Whether stage 1 prefetches (SBDEM_PREFETCH=0|1; default on): read once.
bool prefetch_enabled() {
  static const bool on = [] {
    const char* v = std::getenv("SBDEM_PREFETCH");
    return v == nullptr || std::string(v) != "0";
  }();
  return on;
}

template <class Law, bool kFriction, bool kStoreForces, bool kPrefetch, int W, bool kTwin>
void pair_chunks(const ContactParams& p, double dt_s, ParticleStore& ps, PairList& list,
                 const PairKinematics* kin, ContactPower& power) {
  static_assert(Law::kSlots == 1 + Law::kRolling, "the lists carry a spring and a rolling angle");
  BuffersOf<Law> b;
  LeavingContacts leave{power, Law::leaving_half_k_t(p), ps.n_owned};
  if constexpr (Law::kRolling)
    leave.half_k_r_per_r2 = Law::leaving_half_k_r_per_r2(p), leave.radius = ps.radius.data();
  for (std::size_t begin = 0; begin < list.size(); begin += kChunk) {
    const std::size_t end = std::min(list.size(), begin + kChunk);
    const std::size_t n = find_contacts<kFriction, kStoreForces, Law::kRolling, kPrefetch, W>(
        kin, list, ps, begin, end, b, leave);
    if (n == 0) continue;
    const double m = contact_packs<Law, kFriction, W, kTwin>(p, dt_s, kin, list, n, b);
    power.max_overlap_m = m > power.max_overlap_m ? m : power.max_overlap_m;
    add_contacts<kFriction, kStoreForces>(list, n, b, ps, power);
  }
}

template <class Law, bool kFriction, bool kStoreForces, int W, bool kTwin = false>
void pair_pass(const ContactParams& p, double dt_s, ParticleStore& ps, PairList& list,
               PairScratch& scratch, ContactPower& power) {
  scratch.kinematics.resize(ps.size());
  for (std::size_t k = ps.n_owned; k < ps.size(); ++k) stage_for_pairs(ps, k, scratch);
  const PairKinematics* kin = scratch.kinematics.data();
  if (prefetch_enabled())
    pair_chunks<Law, kFriction, kStoreForces, true, W, kTwin>(p, dt_s, ps, list, kin, power);
  else
    pair_chunks<Law, kFriction, kStoreForces, false, W, kTwin>(p, dt_s, ps, list, kin, power);
}

// One entry per instruction set: the pass compiled for it (flatten inlines the pack code).
// The AVX2 and SSE2 passes run the kernel on twins of packs (8 and 4 lanes, see Twin): the
// pair pass 5-7 % faster than on single packs (37k ring, issue 15); twins of AVX-512 packs
// (16 lanes) were 4 % slower, so that pass keeps single packs. A portable build (pack.hpp) has
// the baseline pass only: the SSE2 pass's code on the portable lanes.
#if SBDEM_LANES_X86
template <class Law, bool kFriction, bool kStoreForces>
__attribute__((target("avx512f,avx512dq,avx512vl"), flatten)) void pair_pass_avx512(
    const ContactParams& p, double dt_s, ParticleStore& ps, PairList& list, PairScratch& scratch,
    ContactPower& power) {
  pair_pass<Law, kFriction, kStoreForces, 8>(p, dt_s, ps, list, scratch, power);
}
template <class Law, bool kFriction, bool kStoreForces>
__attribute__((target("avx2"), flatten)) void pair_pass_avx2(const ContactParams& p, double dt_s,
                                                             ParticleStore& ps, PairList& list,
                                                             PairScratch& scratch,
                                                             ContactPower& power) {
  pair_pass<Law, kFriction, kStoreForces, 4, true>(p, dt_s, ps, list, scratch, power);
}
#endif
template <class Law, bool kFriction, bool kStoreForces>
__attribute__((flatten)) void pair_pass_baseline(const ContactParams& p, double dt_s,
                                                 ParticleStore& ps, PairList& list,
                                                 PairScratch& scratch, ContactPower& power) {
  pair_pass<Law, kFriction, kStoreForces, 2, true>(p, dt_s, ps, list, scratch, power);
}

}  // namespace

void stage_owned_for_pairs(ParticleStore& ps, PairScratch& scratch) {
  scratch.kinematics.resize(ps.size());
  for (std::size_t k = 0; k < ps.n_owned; ++k) stage_for_pairs(ps, k, scratch);
}

template <class Law, bool kFriction, bool kStoreForces>
void compute_pair_forces(const ContactParams& p, double dt_s, ParticleStore& ps, PairList& list,
                         PairScratch& scratch, ContactPower& power) {
  if (list.keeps_forces != kStoreForces) {  // keep the pair forces from now on, or stop
    list.keeps_forces = kStoreForces;
    if (kStoreForces)
      list.force.assign(list.size(), Vec3{});
    else
      std::vector<Vec3>().swap(list.force);
  }
  switch (simd_level()) {
#if SBDEM_LANES_X86
    case SimdLevel::avx512:
      return pair_pass_avx512<Law, kFriction, kStoreForces>(p, dt_s, ps, list, scratch, power);
    case SimdLevel::avx2:
      return pair_pass_avx2<Law, kFriction, kStoreForces>(p, dt_s, ps, list, scratch, power);
#endif
    default:  // sse2, or generic in a portable build
      return pair_pass_baseline<Law, kFriction, kStoreForces>(p, dt_s, ps, list, scratch, power);
  }
}

// Every pair pass of every law (the laws' one registration: contact/laws.hpp).
#define SBDEM_INSTANTIATE_PAIR_PASSES(Law)                                                         \
  template void compute_pair_forces<Law, true, true>(const ContactParams&, double, ParticleStore&, \
                                                     PairList&, PairScratch&, ContactPower&);      \
  template void compute_pair_forces<Law, false, true>(                                             \
      const ContactParams&, double, ParticleStore&, PairList&, PairScratch&, ContactPower&);       \
  template void compute_pair_forces<Law, true, false>(                                             \
      const ContactParams&, double, ParticleStore&, PairList&, PairScratch&, ContactPower&);       \
  template void compute_pair_forces<Law, false, false>(                                            \
      const ContactParams&, double, ParticleStore&, PairList&, PairScratch&, ContactPower&);
#define SBDEM_INSTANTIATE_PAIR_PASSES_OF(Law) \
  SBDEM_INSTANTIATE_PAIR_PASSES(Law) SBDEM_INSTANTIATE_PAIR_PASSES(WithRolling<Law>)
SBDEM_CONTACT_LAWS(SBDEM_INSTANTIATE_PAIR_PASSES_OF)
#undef SBDEM_INSTANTIATE_PAIR_PASSES_OF
#undef SBDEM_INSTANTIATE_PAIR_PASSES

}  // namespace sbdem
