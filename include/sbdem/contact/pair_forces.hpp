// Particle-particle and particle-wall force passes over the contact lists.
//
// Pairs: each listed pair is evaluated once in canonical orientation (lower global id first,
// in its frame) by the Hookean kernel; seam pairs bring the partner in and the result back
// through the wedge transform. The pass walks the list in chunks: it picks the pairs in
// contact, runs the kernel over them W at a time (packs of W doubles, W = 8, 4 or 2 by the
// instruction set found at run time; every width gives the same bits), then adds each
// contact's force and torque to first and to second in list order — the order the list is
// sorted in, fixed by ids and rebuild positions (see pair_list.hpp). Walls are added after
// the pairs, in wall order, so every particle's force has one fixed summation order.
// The contact law (contact/laws.hpp) and kFriction are template parameters chosen once per
// run or phase: no branch per contact.
#pragma once
#include <vector>

#include "sbdem/contact/contact_params.hpp"
#include "sbdem/core/lanes.hpp"
#include "sbdem/geometry/walls.hpp"
#include "sbdem/geometry/wedge.hpp"
#include "sbdem/neighbors/pair_list.hpp"
#include "sbdem/neighbors/wall_list.hpp"
#include "sbdem/particles/particle_store.hpp"

namespace sbdem {

// One particle's kinematics as the pair pass reads them, 16 doubles (two cache lines): x, y,
// z (m), radius (m), v_pred (m/s), w_pred (rad/s), v and w at the half step. Copied from the
// store at the start of every pass, so a contact's partner comes in two cache lines, and W
// partners become packs by transposing W records.
struct alignas(64) PairKinematics {
  // Offsets of the fields in v (each vector: three doubles from there).
  static constexpr int kX = 0, kRadius = 3, kVPred = 4, kWPred = 7, kVHalf = 10, kWHalf = 13;
  double v[16];
  Vec3 vec(int at) const { return {v[at], v[at + 1], v[at + 2]}; }
};

// Energy figures of one force pass, added to by the passes (this rank's share): dissipation
// rates (damping; the tangential dashpots of sliding contacts), the energy the Coulomb cut
// and leaving contacts take from the springs, and the work rate of the moving smooth walls on
// the particles (F . v_wall at the contact point). The caller integrates the rates over the
// steps (see Simulation's energy ledger).
struct ContactPower {
  double dashpot_W = 0.0;      // W, normal dashpots and tangential ones of sticking contacts
  double sliding_W = 0.0;      // W, tangential dashpots of sliding contacts
  double slide_J = 0.0;        // J, dissipated by the Coulomb cut and by leaving contacts
  double wall_W = 0.0;         // W, work rate of the smooth walls on the particles
  double max_overlap_m = 0.0;  // m, largest overlap of the pass's contacts (the overlap
                               // guard's figure: one compare per contact, no extra loop)
};

// Work space of the pair pass, kept between passes to avoid reallocation.
struct PairScratch {
  std::vector<PairKinematics> kinematics;  // one per local particle (owned and ghosts)
};

// Copy particle k's kinematics into its record, with the predicted velocities v_pred, w_pred,
// and clear its force and torque: what the pass needs of an owned particle, done by the
// caller while the particle is in cache. The records are where the force passes and the ghost
// exchange read an owned particle's predicted velocities: the integration step hands them
// here and does not store them in the store's velocity_pred arrays (bytes not moved).
// (Copied as whole Vec3s from the arrays: the fields were just stored there, and reading them
// back element by element through temporaries made GCC reload them with wider loads that
// could not be forwarded from the stores, a stall per field.)
inline void stage_for_pairs(ParticleStore& ps, std::size_t k, Vec3 v_pred, Vec3 w_pred,
                            PairScratch& scratch) {
  using K = PairKinematics;
  double* r = scratch.kinematics[k].v;
  __builtin_memcpy(r + K::kX, &ps.position[k], sizeof(Vec3));
  r[K::kRadius] = ps.radius[k];
  __builtin_memcpy(r + K::kVPred, &v_pred, sizeof(Vec3));
  __builtin_memcpy(r + K::kWPred, &w_pred, sizeof(Vec3));
  __builtin_memcpy(r + K::kVHalf, &ps.velocity[k], sizeof(Vec3));
  __builtin_memcpy(r + K::kWHalf, &ps.angular_velocity[k], sizeof(Vec3));
  ps.force[k] = Vec3{};
  ps.torque[k] = Vec3{};
}
// The same with the predicted velocities of the store (ghosts; owned particles right after
// predict_velocities).
inline void stage_for_pairs(ParticleStore& ps, std::size_t k, PairScratch& scratch) {
  stage_for_pairs(ps, k, ps.velocity_pred[k], ps.angular_velocity_pred[k], scratch);
}
// stage_for_pairs for every owned particle.
void stage_owned_for_pairs(ParticleStore& ps, PairScratch& scratch);

// force and torque of all local particles := sum of their pair contacts in list order; the
// list's springs, touching flags and (kStoreForces) forces are updated. The owned particles
// must have been staged (stage_for_pairs) since they last changed; ghosts are staged here. The
// energy figures of the pairs whose first particle is owned are added to power, and its
// largest overlap (of every listed contact, ghosts' included) is folded into
// power.max_overlap_m.
template <class Law, bool kFriction, bool kStoreForces = true>
void compute_pair_forces(const ContactParams& p, double dt_s, ParticleStore& ps, PairList& list,
                         PairScratch& scratch, ContactPower& power);

// force and torque of the particles in the wall's list += their wall contacts; the list's
// springs and forces are updated. Reads the particles' staged records (position, radius and
// velocities as the pair pass saw them).
template <class Law, bool kFriction>
void add_wall_forces(const ContactParams& p, double dt_s, const Wall& wall, WallContacts& contacts,
                     ParticleStore& ps, const PairScratch& staged, ContactPower& power);

}  // namespace sbdem
