// Run-time guards (exit 1 with a diagnostic, the last checkpoint kept): a NaN or infinity in
// any particle state, an overlap above a hard fraction of the mean diameter (a warning above a
// softer one), or a particle escaping the cell. Two levels:
//   every step, at no extra cost: the engine compares each particle with the bounds in its
//     integration pass and keeps the largest overlap of its force passes, both agreed over
//     the ranks in the step's one all-reduce (Simulation::step_checks); the driver compares
//     them with the limits;
//   the full check (check()): when a step's figures are over a limit, every kGuardEvery steps,
//     at the end of every phase and before every checkpoint. Collective: every rank checks its
//     own particles, one all-reduce decides, and the diagnostic of the first failing rank
//     (step, particle id, position, velocity, contact partners) is broadcast so every rank
//     throws the same message.
#pragma once
#include <string>
#include <vector>

#include "sbdem/core/error.hpp"
#include "sbdem/engine/simulation.hpp"
#include "sbdem/model/derived.hpp"

namespace sbdem {

struct GuardLimits {
  double overlap_warn_fraction = 0.05;  // of the mean diameter: warn once
  double overlap_stop_fraction = 0.25;  // of the mean diameter: stop
  bool bounded = false;                 // cell bounds known (split_bottom)
  double r_min_m = 0.0, r_max_m = 0.0, z_min_m = 0.0, z_max_m = 0.0;
};

GuardLimits guard_limits(const Scene& scene, const DerivedParameters& d);
// The engine's per-step bounds of those limits (unbounded: only non-finite positions).
ParticleBounds particle_bounds(const GuardLimits& limits);

class StateGuard {
 public:
  StateGuard(const GuardLimits& limits, double mean_diameter_m);
  // Collective. Throws RunFailure on a bad state; returns warnings to print (rank 0) when
  // warn is set (the falling fill of a settling phase overlaps more than a settled bed).
  // known_overlap_m: an overlap the step checks saw (of the previous force pass), m.
  std::vector<std::string> check(const Simulation& sim, bool warn = true,
                                 double known_overlap_m = 0.0);
  double max_overlap_fraction() const { return max_overlap_fraction_; }
  double stop_overlap_m() const { return limits_.overlap_stop_fraction * diameter_m_; }

 private:
  std::string first_bad_particle(const Simulation& sim) const;
  GuardLimits limits_;
  ParticleBounds bounds_;
  double diameter_m_;
  bool warned_overlap_ = false;
  double max_overlap_fraction_ = 0.0;
};

}  // namespace sbdem
