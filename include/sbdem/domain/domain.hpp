// The rank's view of the decomposition: which particles it owns, which ghosts it holds and
// how they are refreshed. Ghosts are copies of particles owned here or elsewhere that lie
// within interaction range of this rank's particles; a ghost across the periodic seam keeps
// its owner's (real) coordinates and carries the wedge image that places it next to us.
// Only this folder talks to MPI about particles.
//
// Plan on rebuild steps (wrap, migrate, choose ghosts), replay every step (copy state).
#pragma once
#include <mpi.h>

#include <cstdint>
#include <vector>

#include "sbdem/geometry/wedge.hpp"
#include "sbdem/particles/particle_store.hpp"

namespace sbdem {

struct WrapRecord {  // a particle that was rotated back into the wedge at a rebuild
  std::int64_t id;
  int image;         // rotation applied to its state, in wedge steps
};

class Domain {
 public:
  Domain(MPI_Comm comm, const WedgeTransform& wedge);

  int rank() const { return rank_; }
  int size() const { return size_; }
  MPI_Comm comm() const { return comm_; }

  // Rebuild step: wrap owned particles into the wedge (rotating their state), sort them by
  // cell of edge `range_m` (memory locality), then make
  // ghosts for every particle within `range_m` of a boundary. Returns the wraps done.
  std::vector<WrapRecord> rebuild(ParticleStore& ps, double range_m);
  // Every step: refresh the ghosts' state from their sources (positions, velocities).
  void update_ghosts(ParticleStore& ps) const;

  // Position of each local particle in this rank's frame (ghost images rotated) and the image.
  const std::vector<Vec3>& bin_position() const { return bin_position_; }
  const std::vector<std::int8_t>& image_shift() const { return image_shift_; }

  double sum(double v) const;
  double max(double v) const;
  std::int64_t sum(std::int64_t v) const;
  bool any(bool v) const;

 private:
  void make_seam_ghosts(ParticleStore& ps, double range_m);
  void refresh_bin_positions(const ParticleStore& ps);

  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
  WedgeTransform wedge_;
  std::vector<std::uint32_t> ghost_source_;  // local index of each ghost's source (one rank)
  std::vector<Vec3> bin_position_;
  std::vector<std::int8_t> image_shift_;
};

}  // namespace sbdem
