// The energy books of a short run, for the two-sphere balance tests of each contact law: step
// a simulation from a fresh ledger, keep the worst relative error of the balance over the
// steps, print the books at the end (label names the case) and return the worst error.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "sbdem/engine/simulation.hpp"

namespace sbdem::testing {

inline double worst_balance_error(Simulation& sim, int steps, const std::string& label,
                                  EnergyBalance& b) {
  sim.reset_energy_ledger();
  double worst = 0.0;
  for (int n = 0; n < steps; ++n) {
    sim.step();
    worst = std::max(worst, std::fabs(sim.energy_balance().relative_error()));
  }
  b = sim.energy_balance();
  std::printf("%s: max |rel. error| %.3e  dE %+.4e J  D_damp %.4e J  D_slide %.4e J\n",
              label.c_str(), worst, b.now.total() - b.start.total(), b.dissipated_damping_J,
              b.dissipated_sliding_J);
  return worst;
}

}  // namespace sbdem::testing
