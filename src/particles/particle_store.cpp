// Particle store operations: every state field is visited through the one field list, so a
// new field is resized, permuted and copied without touching this file.
#include "sbdem/particles/particle_store.hpp"

#include <cstring>

namespace sbdem {

std::size_t ParticleStore::push_back(std::int64_t gid, Vec3 x, Vec3 v, Vec3 w, double radius_m,
                                     double mass_kg, Motion motion_kind) {
  const std::size_t k = size();
  resize(k + 1);
  id[k] = gid;
  position[k] = x;
  velocity[k] = v;
  angular_velocity[k] = w;
  radius[k] = radius_m;
  mass[k] = mass_kg;
  motion[k] = static_cast<std::uint8_t>(motion_kind);
  anchor[k] = x;
  position_at_rebuild[k] = x;
  if (n_owned == k) n_owned = k + 1;
  return k;
}

void ParticleStore::reserve_for(std::size_t n) {
  if (n <= id.capacity()) return;
  const std::size_t capacity = n + n / 8;
#define SBDEM_RESERVE_FIELD(type, name, doc) name.reserve(capacity);
  SBDEM_PARTICLE_STATE_FIELDS(SBDEM_RESERVE_FIELD)
#undef SBDEM_RESERVE_FIELD
  force.reserve(capacity);
  torque.reserve(capacity);
  velocity_pred.reserve(capacity);
  angular_velocity_pred.reserve(capacity);
}

void ParticleStore::resize(std::size_t n) {
  reserve_for(n);
#define SBDEM_RESIZE_FIELD(type, name, doc) name.resize(n);
  SBDEM_PARTICLE_STATE_FIELDS(SBDEM_RESIZE_FIELD)
#undef SBDEM_RESIZE_FIELD
  force.resize(n);
  torque.resize(n);
  velocity_pred.resize(n);
  angular_velocity_pred.resize(n);
  if (n_owned > n) n_owned = n;
}

void ParticleStore::shrink_to_fit() {
#define SBDEM_SHRINK_FIELD(type, name, doc) name.shrink_to_fit();
  SBDEM_PARTICLE_STATE_FIELDS(SBDEM_SHRINK_FIELD)
#undef SBDEM_SHRINK_FIELD
  force.shrink_to_fit();
  torque.shrink_to_fit();
  velocity_pred.shrink_to_fit();
  angular_velocity_pred.shrink_to_fit();
  inv_mass.shrink_to_fit();
  inv_inertia.shrink_to_fit();
}

void ParticleStore::refresh_inverses() {
  inv_mass.resize(n_owned);
  inv_inertia.resize(n_owned);
  for (std::size_t k = 0; k < n_owned; ++k) {
    inv_mass[k] = 1.0 / mass[k];
    inv_inertia[k] = 1.0 / (0.4 * mass[k] * radius[k] * radius[k]);
  }
}

namespace {
template <class T>
void permute_array(std::vector<T>& a, const std::vector<std::size_t>& perm) {
  std::vector<T> out(perm.size());
  for (std::size_t k = 0; k < perm.size(); ++k) out[k] = a[perm[k]];
  std::copy(out.begin(), out.end(), a.begin());
}
}  // namespace

void ParticleStore::permute(const std::vector<std::size_t>& perm) {
#define SBDEM_PERMUTE_FIELD(type, name, doc) permute_array(name, perm);
  SBDEM_PARTICLE_STATE_FIELDS(SBDEM_PERMUTE_FIELD)
#undef SBDEM_PERMUTE_FIELD
  permute_array(force, perm);
  permute_array(torque, perm);
  permute_array(velocity_pred, perm);
  permute_array(angular_velocity_pred, perm);
}

void ParticleStore::copy_entry(std::size_t dst, std::size_t src) {
#define SBDEM_COPY_FIELD(type, name, doc) name[dst] = name[src];
  SBDEM_PARTICLE_STATE_FIELDS(SBDEM_COPY_FIELD)
#undef SBDEM_COPY_FIELD
  force[dst] = force[src];
  torque[dst] = torque[src];
  velocity_pred[dst] = velocity_pred[src];
  angular_velocity_pred[dst] = angular_velocity_pred[src];
}

std::size_t ParticleStore::bytes_per_particle() {
  std::size_t bytes = 4 * sizeof(Vec3) + 2 * sizeof(double);
#define SBDEM_FIELD_BYTES(type, name, doc) bytes += sizeof(type);
  SBDEM_PARTICLE_STATE_FIELDS(SBDEM_FIELD_BYTES)
#undef SBDEM_FIELD_BYTES
  return bytes;
}

std::size_t ParticleStore::state_bytes() {
  std::size_t bytes = 0;
#define SBDEM_FIELD_BYTES(type, name, doc) bytes += sizeof(type);
  SBDEM_PARTICLE_STATE_FIELDS(SBDEM_FIELD_BYTES)
#undef SBDEM_FIELD_BYTES
  return bytes;
}

void ParticleStore::pack_state(std::size_t k, unsigned char* out) const {
#define SBDEM_PACK_FIELD(type, name, doc)   \
  std::memcpy(out, &name[k], sizeof(type)); \
  out += sizeof(type);
  SBDEM_PARTICLE_STATE_FIELDS(SBDEM_PACK_FIELD)
#undef SBDEM_PACK_FIELD
}

void ParticleStore::unpack_state(std::size_t k, const unsigned char* in) {
#define SBDEM_UNPACK_FIELD(type, name, doc) \
  std::memcpy(&name[k], in, sizeof(type));  \
  in += sizeof(type);
  SBDEM_PARTICLE_STATE_FIELDS(SBDEM_UNPACK_FIELD)
#undef SBDEM_UNPACK_FIELD
}

void ParticleStore::remove_owned(const std::vector<bool>& drop) {
  std::size_t kept = 0;
  for (std::size_t k = 0; k < n_owned; ++k) {
    if (drop[k]) continue;
    if (kept != k) copy_entry(kept, k);
    ++kept;
  }
  n_owned = kept;
  resize(kept);
}

}  // namespace sbdem
