// The one particle store: structure of arrays, owned particles first (indices
// [0, n_owned)), ghosts after ([n_owned, size())). Every particle carries a global id.
//
// The list of per-particle fields is declared once, in SBDEM_PARTICLE_STATE_FIELDS; ghost
// packing, migration, checkpoints and HDF5 output iterate over that list, so adding a field
// cannot miss a path. Work arrays (forces, torques) are not state and are not in the list.
#pragma once
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "sbdem/core/vec3.hpp"

namespace sbdem {

// How a particle moves. Free particles are integrated; the others have prescribed motion.
enum class Motion : std::uint8_t {
  free = 0,      // integrated with the contact, wall and gravity forces
  fixed = 1,     // never moves (static glued particle or a fixed particle of a scene)
  rotating = 2,  // glued to a part rotating rigidly about z at the drive rate Omega
};

// X(type, name, unit/meaning). State that defines a particle and must travel with it.
#define SBDEM_PARTICLE_STATE_FIELDS(X)                                                       \
  X(std::int64_t, id, "global id, unique, stable for the whole run")                         \
  X(Vec3, position, "m, centre position")                                                    \
  X(Vec3, velocity, "m/s, centre velocity")                                                  \
  X(Vec3, angular_velocity, "rad/s")                                                         \
  X(double, radius, "m")                                                                     \
  X(double, mass, "kg")                                                                      \
  X(std::uint8_t, motion, "Motion enum")                                                     \
  X(Vec3, anchor, "m, position at rotation angle 0 (rotating particles), else unused")       \
  X(Vec3, position_at_rebuild, "m, position at the last neighbour-list rebuild")             \
  X(Vec3, accel_prev, "m/s^2, acceleration of the last force evaluation (integrator state)") \
  X(Vec3, ang_accel_prev, "rad/s^2, angular acceleration of the last force evaluation")

struct ParticleStore {
#define SBDEM_DECLARE_FIELD(type, name, doc) std::vector<type> name;
  SBDEM_PARTICLE_STATE_FIELDS(SBDEM_DECLARE_FIELD)
#undef SBDEM_DECLARE_FIELD

  // Work arrays, sized like the state, not communicated as state.
  std::vector<Vec3> force;   // N, total force of the current step
  std::vector<Vec3> torque;  // N m, total torque of the current step
  // Predicted at t+dt (dashpots): the ghosts' (received every step), and the owned particles'
  // only as predict_velocities or a force recompute left them: each step's predictions of the
  // owned particles go straight into the pair pass's records (advance, stage_for_pairs).
  std::vector<Vec3> velocity_pred;          // m/s
  std::vector<Vec3> angular_velocity_pred;  // rad/s
  // 1/kg and 1/(kg m^2): 1/mass and 1/(2/5 m a^2) of the owned particles, derived from mass
  // and radius by refresh_inverses() (the engine calls it after every reordering, i.e. every
  // rebuild, and in every force recompute); not resized, permuted or copied with the rest.
  std::vector<double> inv_mass, inv_inertia;

  std::size_t n_owned = 0;  // particles [0, n_owned) are owned by this rank

  std::size_t size() const {
    return id.size();
  }
  std::size_t n_ghost() const {
    return size() - n_owned;
  }

  // Append one particle (as owned if no ghosts exist yet); returns its local index.
  std::size_t push_back(std::int64_t gid, Vec3 x, Vec3 v, Vec3 w, double radius_m, double mass_kg,
                        Motion motion_kind);
  // Resize every field (state and work, not the derived inverses) to n entries; when the
  // capacity must grow, it grows to n + n/8 (reserve_for): ghost and migration counts change
  // the size by a few per cent, and std::vector's doubling would leave each rank of a
  // decomposition holding arrays for twice its share.
  void resize(std::size_t n);
  void reserve_for(std::size_t n);
  // Drop all ghosts: size() becomes n_owned.
  void drop_ghosts() {
    resize(n_owned);
  }
  // Capacity of every array down to its size (after a large removal).
  void shrink_to_fit();
  // inv_mass and inv_inertia of the owned particles from their mass and radius.
  void refresh_inverses();
  // Reorder entries [0, perm.size()) so that new index k holds old index perm[k].
  void permute(const std::vector<std::size_t>& perm);
  // Copy entry src onto entry dst (all state fields).
  void copy_entry(std::size_t dst, std::size_t src);
  // Bytes of memory held per particle by the store (state plus work arrays).
  static std::size_t bytes_per_particle();

  // Serialised state of one particle (every field of the list, in list order).
  static std::size_t state_bytes();
  void pack_state(std::size_t k, unsigned char* out) const;
  void unpack_state(std::size_t k, const unsigned char* in);
  // Drop owned particles whose flag is set, keeping the others in order (no ghosts present).
  void remove_owned(const std::vector<bool>& drop);
};

}  // namespace sbdem
