// The energy ledger (see the header).
#include "sbdem/engine/energy.hpp"

#include <cmath>

namespace sbdem {

double EnergyBalance::relative_error() const {
  const double scale = std::abs(now.total() - start.total()) + std::abs(work_walls_J) +
                       dissipated_damping_J + dissipated_sliding_J + now.kinetic_translational +
                       now.kinetic_rotational + now.elastic;
  return scale > 0.0 ? residual_J() / scale : 0.0;
}

void book_energy(EnergyLedger& ledger, const ContactPower& power, double walls_W, double dt_s) {
  const double half = 0.5 * dt_s;
  ledger.dissipated_damping_J += half * (ledger.damping_W + power.dashpot_W);
  ledger.dissipated_sliding_J += half * (ledger.sliding_W + power.sliding_W) + power.slide_J;
  ledger.work_walls_J += half * (ledger.walls_W + walls_W);
  ledger.damping_W = power.dashpot_W, ledger.sliding_W = power.sliding_W;
  ledger.walls_W = walls_W;
}

}  // namespace sbdem
