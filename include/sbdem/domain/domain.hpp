// The rank's view of the decomposition: which particles it owns, which ghosts it holds and
// how they are refreshed. Only this folder talks to MPI about particles.
//
// Ownership comes from an OwnershipMap (azimuthal sectors, or METIS parts of a cylindrical
// cell graph); both feed the one mechanism here:
//   rebuild steps:  wrap owned particles back into the wedge (rotating their state; every
//                   rank learns every wrap), migrate particles that left this rank's region
//                   with their contact springs, check the global count, then plan the ghosts
//                   (who needs which particle under which wedge image) and send their state;
//   every step:     replay the plan, sending positions and velocities only.
// A ghost keeps its owner's (real) coordinates and carries the wedge image that places it
// next to us; bin_position() gives the placed position for the neighbour search.
#pragma once
#include <mpi.h>

#include <cstdint>
#include <string>
#include <vector>

#include "sbdem/contact/history.hpp"
#include "sbdem/contact/pair_forces.hpp"
#include "sbdem/core/bytes.hpp"
#include "sbdem/domain/ownership.hpp"
#include "sbdem/geometry/wedge.hpp"
#include "sbdem/particles/particle_store.hpp"

namespace sbdem {

// automatic: sectors when the ranks fit them (a sector at least one interaction range wide at
// the innermost particle), METIS otherwise; decided at every partition() from the particles.
enum class DecompositionKind { sectors, metis, automatic };
const char* decomposition_name(DecompositionKind kind);

class Domain {
 public:
  // Bytes per ghost per step in update_ghosts(): position, velocity, angular velocity and
  // the predicted velocities (rebuild steps send ParticleStore::state_bytes() + 1 instead).
  static constexpr std::size_t kGhostRecordBytes = 5 * sizeof(Vec3);

  Domain(MPI_Comm comm, const WedgeTransform& wedge, DecompositionKind kind, double range_m);

  int rank() const { return rank_; }
  int size() const { return size_; }
  MPI_Comm comm() const { return comm_; }
  double range() const { return range_m_; }

  // Collective: (re)build the ownership map from the current particles.
  void partition(const ParticleStore& ps);
  // The decomposition in use (sectors or metis; automatic resolved by partition()).
  DecompositionKind kind_in_use() const { return in_use_; }
  // Keep only the particles this rank owns (after partition() on a full initial set that
  // every rank built identically).
  void discard_foreign(ParticleStore& ps) const;
  // Collective, rebuild steps. ps must hold no ghosts. Returns every rank's wraps.
  std::vector<WrapRecord> wrap_owned(ParticleStore& ps) const;
  // Particles that left this rank's region go to their owner with their springs.
  void migrate(ParticleStore& ps, ContactHistory& history) const;
  // Throws std::runtime_error naming the lost or duplicated ids when the owned ids over all
  // ranks are not exactly 0..n_total-1.
  void check_count(const ParticleStore& ps, std::int64_t n_total) const;
  void make_ghosts(ParticleStore& ps);
  // Collective, every step: refresh the ghosts' positions and velocities from their owners
  // (the owners' staged records: the step's predicted velocities are kept there only).
  void update_ghosts(ParticleStore& ps, const PairScratch& staged) const;

  const std::vector<Vec3>& bin_position() const { return bin_position_; }
  const std::vector<std::int8_t>& image_shift() const { return image_shift_; }
  std::int64_t ghost_bytes_per_step() const;

  double sum(double v) const;
  double max(double v) const;
  std::int64_t sum(std::int64_t v) const;
  bool any(bool v) const;
  // The element-wise maximum over all ranks of v[0..n), in place (one all-reduce).
  void max_in_place(double* v, int n) const;

 private:
  int owner(Vec3 x) const;
  void ghost_targets(Vec3 x, std::vector<GhostTarget>& out) const;

  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
  WedgeTransform wedge_;
  DecompositionKind kind_;
  DecompositionKind in_use_;
  double range_m_;
  std::vector<OwnershipMap> map_;  // one entry once partition() ran
  // Ghost plan: send_index[q] are local indices sent to rank q (with send_image[q]);
  // ghosts from rank q sit at [recv_offset[q], recv_offset[q] + recv_count[q]).
  std::vector<std::vector<std::uint32_t>> send_index_;
  std::vector<std::vector<std::int8_t>> send_image_;
  std::vector<int> recv_count_, recv_offset_;
  // The ranks this one sends ghosts to or receives them from (ascending), and the per-step
  // buffers of update_ghosts, one per peer, kept to reuse their memory.
  std::vector<int> peers_;
  mutable std::vector<Bytes> peer_out_, peer_in_;
  std::vector<Vec3> bin_position_;
  std::vector<std::int8_t> image_shift_;
};

// Error for a decomposition that cannot work (too many ranks): exit code 2 by the caller.
std::string sectors_limit_message(int n_ranks, int max_ranks);

}  // namespace sbdem
