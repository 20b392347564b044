// A small split-bottom cell through the whole protocol, for the bitwise tests: filled from the
// scene's seed, settled without friction, wall shells glued, then sheared with friction and
// the rotating walls. Every caller that compares bits runs exactly these steps; with
// look_every_step the particles are read after every step (which completes each step's
// pending final kick at once instead of in the next step's advance pass).
#pragma once
#include <memory>
#include <utility>

#include "sbdem/geometry/split_bottom.hpp"
#include "sbdem/protocol/setup.hpp"

namespace sbdem::testing {

inline std::unique_ptr<Simulation> sheared_cell(MPI_Comm comm, const Scene& s, EngineConfig cfg,
                                                int settle_steps, int shear_steps,
                                                bool look_every_step = false) {
  const DerivedParameters d = derive_parameters(s);
  cfg.friction = false;
  const std::int64_t n = split_bottom_count(s, d.radius_min_m, d.radius_max_m);
  auto sim = std::make_unique<Simulation>(comm, cfg,
                                          fill_split_bottom(s, d.radius_min_m, d.radius_max_m, n),
                                          split_bottom_walls(s.geometry, 0.0));
  auto run_steps = [&](int steps) {
    if (!look_every_step) return sim->run_steps(steps);
    for (int k = 0; k < steps; ++k) {
      sim->step();
      (void)std::as_const(*sim).particles();
    }
  };
  run_steps(settle_steps);  // falling and settling, frictionless
  glue_wall_shells(sim->particles(), s.geometry, 2.0 * d.radius_mean_m);
  sim->set_walls(split_bottom_walls(s.geometry, d.omega_rad_s));
  sim->set_friction(true);
  sim->start_drive(d.omega_rad_s);
  run_steps(shear_steps);
  return sim;
}

}  // namespace sbdem::testing
