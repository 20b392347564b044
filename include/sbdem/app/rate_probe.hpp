// The speed `sbdem info` bases its time estimate on, measured on this machine and these
// ranks when info runs, instead of an assumed rate. A scene of kind "particles" is timed
// itself (its first steps). A split_bottom scene is timed on a stand-in for its sheared bed:
// a body-centred cubic lattice of as many spheres (at most kMaxProbeParticles) of its mean
// radius, nearest neighbours compressed by 0.1 % of a diameter (4 contacts and 7 listed pairs
// per particle, about those of a settled bed),
// with its contact law and friction; the lists' rebuild is timed once and charged at the
// interval the drive forces (the outer wall moves half a skin), the rest of the scene's
// output and averaging (about 2 % in the demo) is not.
#pragma once
#include <mpi.h>

#include <cstdint>
#include <string>

#include "sbdem/model/derived.hpp"

namespace sbdem {

struct MeasuredRate {
  double particle_steps_per_s = 0.0;  // all ranks together
  double rebuild_s = 0.0;             // s, one rebuild of the lists of the probe
  std::int64_t particles = 0;         // particles of the probe
  std::int64_t steps = 0;             // steps timed
  double rebuild_every_steps = 0.0;   // steps between rebuilds assumed for the scene (0: none)
  int ranks = 1;
  std::string what;  // what was timed, for the info page
  // s, estimated wall time of n_particles x steps of the scene.
  double seconds(double n_particles, double n_steps) const;
};

inline constexpr std::int64_t kMaxProbeParticles = 50000;

// Collective. Takes about (particles x 250) particle-steps of time (a second at most).
MeasuredRate measure_rate(MPI_Comm comm, const Scene& scene, const DerivedParameters& d);

}  // namespace sbdem
