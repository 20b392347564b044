// The wall passes: for each wall, the scalar wall geometry finds the particles of the wall's
// list in contact and fills a chunk of kernel inputs; the law's kernel (Law::evaluate) runs
// over them a pack at a time with the wall as a partner of infinite mass; the results are
// added in list order, after the pairs (see pair_forces.hpp). Helpers shared with the pair
// pass are in pass_lanes.hpp.
#include <algorithm>
#include <type_traits>
#include <variant>

#include "pass_lanes.hpp"
#include "sbdem/contact/laws.hpp"
#include "sbdem/contact/pair_forces.hpp"

// Pack-valued helpers below are only ever inlined into the flatten entry points.
#pragma GCC diagnostic ignored "-Wpsabi"

namespace sbdem {

namespace {

using namespace contact_pass;

// Wall contacts of one chunk of a wall's list: the kernel's inputs, filled by the scalar
// wall geometry, and its results (structure of arrays, so packs load and store).
struct WallChunk {
  static constexpr std::size_t kSize = kChunk + kMaxLanes;
  alignas(64) std::uint32_t entry[kSize];
  alignas(64) double nx[kSize], ny[kSize], nz[kSize], overlap[kSize], branch[kSize];
  alignas(64) double vpx[kSize], vpy[kSize], vpz[kSize], wpx[kSize], wpy[kSize], wpz[kSize];
  alignas(64) double vhx[kSize], vhy[kSize], vhz[kSize], whx[kSize], why[kSize], whz[kSize];
  alignas(64) double fx[kSize], fy[kSize], fz[kSize], tx[kSize], ty[kSize], tz[kSize];
  alignas(64) double sx[kSize], sy[kSize], sz[kSize];
  alignas(64) double vwx[kSize], vwy[kSize], vwz[kSize];  // wall velocity at the contact point
  alignas(64) double power[kSize], sliding[kSize], loss[kSize];  // see ContactPower
};
// With rolling (Law::kRolling): the wall's angular velocity at the contact point (a moving
// wall), the particles' radii and the new rolling angles.
struct RollingWallChunk : WallChunk {
  alignas(64) double wwx[kSize], wwy[kSize], wwz[kSize];  // rad/s, the wall's rotation
  alignas(64) double radius[kSize];                       // m
  alignas(64) double rx[kSize], ry[kSize], rz[kSize];     // rad, new rolling angle
};
template <class Law>
using WallChunkOf = std::conditional_t<Law::kRolling, RollingWallChunk, WallChunk>;

template <int W>
V3<Pack<W>> load3(const double* x, const double* y, const double* z) {
  return {load_pack<W>(x), load_pack<W>(y), load_pack<W>(z)};
}

// Entries [begin, end) of the wall's list in contact into b (returns their count); the
// others get their spring and force cleared. The wall is a partner of infinite mass with
// zero branch length and the wall's velocity at the contact point (kMoving = false: a static
// wall, velocity zero; the relative velocities are the particle's, the same bits as
// subtracting a zero velocity).
template <bool kFriction, bool kMoving, class WallT, class Chunk>
std::size_t wall_contacts(const WallT& wall, WallContacts& wc, const PairKinematics* kin,
                          std::size_t begin, std::size_t end, Chunk& b,
                          const LeavingContacts& leave) {
  constexpr bool kRolling = std::is_same_v<Chunk, RollingWallChunk>;
  std::size_t n = 0;
  for (std::size_t q = begin; q < end; ++q) {
    const std::uint32_t i = wc.particle[q];
    const PairKinematics& r = kin[i];
    const Vec3 x = r.vec(kX);
    const double radius = r.v[kRadius];
    const WallHit hit = wall.hit(x);
    const double overlap = radius - hit.gap_m;
    leave.power.max_overlap_m =
        overlap > leave.power.max_overlap_m ? overlap : leave.power.max_overlap_m;
    if (overlap <= 0.0) {
      if constexpr (kFriction) {
        leave.power.slide_J += leave.half_k_t * norm2(wc.spring[q]);
        wc.spring[q] = Vec3{};
      }
      if constexpr (kFriction && kRolling) {  // R* = a
        leave.power.slide_J += leave.half_k_r_per_r2 * (radius * radius) * norm2(wc.rolling[q]);
        wc.rolling[q] = Vec3{};
      }
      wc.force[q] = Vec3{};
      continue;
    }
    const double branch = radius - 0.5 * overlap;
    Vec3 vp = r.vec(kVPred), vh = r.vec(kVHalf);
    const Vec3 wp = r.vec(kWPred), wh = r.vec(kWHalf);
    if constexpr (kMoving) {
      const Vec3 v_wall = wall.velocity_at(x - branch * hit.normal);
      vp = vp - v_wall, vh = vh - v_wall;
      b.vwx[n] = v_wall.x, b.vwy[n] = v_wall.y, b.vwz[n] = v_wall.z;
      if constexpr (kRolling) {
        const Vec3 w_wall = wall.angular_velocity_at(x - branch * hit.normal);
        b.wwx[n] = w_wall.x, b.wwy[n] = w_wall.y, b.wwz[n] = w_wall.z;
      }
    }
    if constexpr (kRolling) b.radius[n] = radius;
    b.entry[n] = static_cast<std::uint32_t>(q);
    b.nx[n] = hit.normal.x, b.ny[n] = hit.normal.y, b.nz[n] = hit.normal.z;
    b.overlap[n] = overlap, b.branch[n] = branch;
    b.vpx[n] = vp.x, b.vpy[n] = vp.y, b.vpz[n] = vp.z, b.wpx[n] = wp.x, b.wpy[n] = wp.y,
    b.wpz[n] = wp.z;
    b.vhx[n] = vh.x, b.vhy[n] = vh.y, b.vhz[n] = vh.z, b.whx[n] = wh.x, b.why[n] = wh.y,
    b.whz[n] = wh.z;
    ++n;
  }
  return n;
}

template <class Law, bool kFriction, bool kMoving, int W, class WallT>
void wall_pass(const ContactParams& p, double dt_s, const WallT& wall, WallContacts& wc,
               ParticleStore& ps, const PairKinematics* kin, ContactPower& power) {
  using P = Pack<W>;
  static_assert(Law::kSlots == 1 + Law::kRolling, "the lists carry a spring and a rolling angle");
  WallChunkOf<Law> b;
  LeavingContacts leave{power, Law::leaving_half_k_t(p), ps.n_owned};
  if constexpr (Law::kRolling) leave.half_k_r_per_r2 = Law::leaving_half_k_r_per_r2(p);
  for (std::size_t begin = 0; begin < wc.particle.size(); begin += kChunk) {
    const std::size_t end = std::min(wc.particle.size(), begin + kChunk);
    const std::size_t n = wall_contacts<kFriction, kMoving>(wall, wc, kin, begin, end, b, leave);
    if (n == 0) continue;
    for (std::size_t c = n; c % W != 0; ++c) {  // pad with copies of the last contact
      b.entry[c] = b.entry[n - 1];
      for (double* f : {b.nx, b.ny, b.nz, b.overlap, b.branch, b.vpx, b.vpy, b.vpz, b.wpx, b.wpy,
                        b.wpz, b.vhx, b.vhy, b.vhz, b.whx, b.why, b.whz})
        f[c] = f[n - 1];
      if constexpr (Law::kRolling) {
        for (double* f : {b.wwx, b.wwy, b.wwz, b.radius}) f[c] = f[n - 1];
      }
    }
    for (std::size_t c0 = 0; c0 < n; c0 += W) {
      ContactKinematicsOf<P> k;
      k.normal = load3<W>(b.nx + c0, b.ny + c0, b.nz + c0);
      k.overlap = load_pack<W>(b.overlap + c0);
      k.branch_i = load_pack<W>(b.branch + c0);
      k.branch_j = P{};
      k.v_rel_pred = load3<W>(b.vpx + c0, b.vpy + c0, b.vpz + c0);
      k.w_i_pred = load3<W>(b.wpx + c0, b.wpy + c0, b.wpz + c0);
      k.w_j_pred = V3<P>{};
      k.v_rel_half = load3<W>(b.vhx + c0, b.vhy + c0, b.vhz + c0);
      k.w_i_half = load3<W>(b.whx + c0, b.why + c0, b.whz + c0);
      k.w_j_half = V3<P>{};
      if constexpr (Law::kPairShape) {  // the wall: R* = a, m* = m
        k.r_eff = k.branch_i + 0.5 * k.overlap;
        k.m_eff = p.hertz.mass_per_cubic_radius * (k.r_eff * k.r_eff * k.r_eff);
      }
      V3<P> spring{}, theta{};
      if constexpr (Law::kRolling) {  // the wall: I_r = I_i = (7/5) m a^2, R* = a
        const P a = load_pack<W>(b.radius + c0), a2 = a * a;
        k.r_eff = a;
        k.rolling_inertia = (1.4 * p.rolling.mass_per_cubic_radius) * ((a2 * a2) * a);
        if constexpr (kMoving)
          k.w_j_pred = k.w_j_half = load3<W>(b.wwx + c0, b.wwy + c0, b.wwz + c0);
        if constexpr (kFriction) gather<W>(wc.rolling, b.entry + c0, theta);
      }
      if constexpr (kFriction) gather<W>(wc.spring, b.entry + c0, spring);
      const ContactResultOf<P> r = evaluate_law<Law, kFriction>(p, k, dt_s, spring, theta);
      store3<W>(r.force_i, b.fx + c0, b.fy + c0, b.fz + c0);
      store3<W>(r.torque_i, b.tx + c0, b.ty + c0, b.tz + c0);
      store3<W>(spring, b.sx + c0, b.sy + c0, b.sz + c0);
      __builtin_memcpy(b.power + c0, &r.dashpot_power, sizeof(P));
      __builtin_memcpy(b.sliding + c0, &r.sliding_power, sizeof(P));
      __builtin_memcpy(b.loss + c0, &r.slide_loss, sizeof(P));
      if constexpr (Law::kRolling) store3<W>(theta, b.rx + c0, b.ry + c0, b.rz + c0);
    }
    for (std::size_t c = 0; c < n; ++c) {
      const std::uint32_t q = b.entry[c], i = wc.particle[q];
      const Vec3 f{b.fx[c], b.fy[c], b.fz[c]};
      power.dashpot_W += b.power[c];
      power.sliding_W += b.sliding[c];
      power.slide_J += b.loss[c];
      if constexpr (kMoving) power.wall_W += dot(f, Vec3{b.vwx[c], b.vwy[c], b.vwz[c]});
      if constexpr (kFriction) wc.spring[q] = {b.sx[c], b.sy[c], b.sz[c]};
      if constexpr (kFriction && Law::kRolling) wc.rolling[q] = {b.rx[c], b.ry[c], b.rz[c]};
      wc.force[q] = f;
      ps.force[i] += f;
      ps.torque[i] += Vec3{b.tx[c], b.ty[c], b.tz[c]};
    }
  }
}

// The wall type and whether it moves resolved by direct calls, once per wall and pass
// (flatten cannot inline through std::visit's table).
template <class Law, bool kFriction, int W, class WallT>
void wall_pass_typed(const ContactParams& p, double dt_s, const WallT& wall, WallContacts& wc,
                     ParticleStore& ps, const PairKinematics* kin, ContactPower& power) {
  if (moves(wall))
    wall_pass<Law, kFriction, true, W>(p, dt_s, wall, wc, ps, kin, power);
  else
    wall_pass<Law, kFriction, false, W>(p, dt_s, wall, wc, ps, kin, power);
}
template <class Law, bool kFriction, int W>
void wall_pass_any(const ContactParams& p, double dt_s, const Wall& wall, WallContacts& wc,
                   ParticleStore& ps, const PairKinematics* kin, ContactPower& power) {
  static_assert(std::variant_size_v<Wall> == 3, "add the new wall type here");
  if (const auto* w = std::get_if<PlaneWall>(&wall))
    wall_pass_typed<Law, kFriction, W>(p, dt_s, *w, wc, ps, kin, power);
  if (const auto* w = std::get_if<CylinderWall>(&wall))
    wall_pass_typed<Law, kFriction, W>(p, dt_s, *w, wc, ps, kin, power);
  if (const auto* w = std::get_if<SplitBottomWall>(&wall))
    wall_pass_typed<Law, kFriction, W>(p, dt_s, *w, wc, ps, kin, power);
}

#if SBDEM_LANES_X86
template <class Law, bool kFriction>
__attribute__((target("avx512f,avx512dq,avx512vl"), flatten)) void wall_pass_avx512(
    const ContactParams& p, double dt_s, const Wall& wall, WallContacts& wc, ParticleStore& ps,
    const PairKinematics* kin, ContactPower& power) {
  wall_pass_any<Law, kFriction, 8>(p, dt_s, wall, wc, ps, kin, power);
}
template <class Law, bool kFriction>
__attribute__((target("avx2"), flatten)) void wall_pass_avx2(const ContactParams& p, double dt_s,
                                                             const Wall& wall, WallContacts& wc,
                                                             ParticleStore& ps,
                                                             const PairKinematics* kin,
                                                             ContactPower& power) {
  wall_pass_any<Law, kFriction, 4>(p, dt_s, wall, wc, ps, kin, power);
}
#endif
template <class Law, bool kFriction>
__attribute__((flatten)) void wall_pass_baseline(const ContactParams& p, double dt_s,
                                                 const Wall& wall, WallContacts& wc,
                                                 ParticleStore& ps, const PairKinematics* kin,
                                                 ContactPower& power) {
  wall_pass_any<Law, kFriction, 2>(p, dt_s, wall, wc, ps, kin, power);
}

}  // namespace

template <class Law, bool kFriction>
void add_wall_forces(const ContactParams& p, double dt_s, const Wall& wall, WallContacts& contacts,
                     ParticleStore& ps, const PairScratch& staged, ContactPower& power) {
  const PairKinematics* kin = staged.kinematics.data();
  switch (simd_level()) {
#if SBDEM_LANES_X86
    case SimdLevel::avx512:
      return wall_pass_avx512<Law, kFriction>(p, dt_s, wall, contacts, ps, kin, power);
    case SimdLevel::avx2:
      return wall_pass_avx2<Law, kFriction>(p, dt_s, wall, contacts, ps, kin, power);
#endif
    default:  // sse2, or generic in a portable build
      return wall_pass_baseline<Law, kFriction>(p, dt_s, wall, contacts, ps, kin, power);
  }
}

// Every wall pass of every law (the laws' one registration: contact/laws.hpp).
#define SBDEM_INSTANTIATE_WALL_PASSES(Law)                                                     \
  template void add_wall_forces<Law, true>(const ContactParams&, double, const Wall&,          \
                                           WallContacts&, ParticleStore&, const PairScratch&,  \
                                           ContactPower&);                                     \
  template void add_wall_forces<Law, false>(const ContactParams&, double, const Wall&,         \
                                            WallContacts&, ParticleStore&, const PairScratch&, \
                                            ContactPower&);
#define SBDEM_INSTANTIATE_WALL_PASSES_OF(Law) \
  SBDEM_INSTANTIATE_WALL_PASSES(Law) SBDEM_INSTANTIATE_WALL_PASSES(WithRolling<Law>)
SBDEM_CONTACT_LAWS(SBDEM_INSTANTIATE_WALL_PASSES_OF)
#undef SBDEM_INSTANTIATE_WALL_PASSES_OF
#undef SBDEM_INSTANTIATE_WALL_PASSES

}  // namespace sbdem
