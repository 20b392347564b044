// The energy ledger of the engine (what the run's energy balance is made of): the energies of
// the free particles and their contacts, the dissipation of the dashpots and of sliding and
// the work of the walls, integrated over the steps, and the balance between them.
#pragma once

#include "sbdem/contact/pair_forces.hpp"

namespace sbdem {

struct Energies {  // global (summed over ranks), J
  double kinetic_translational = 0.0;
  double kinetic_rotational = 0.0;
  double potential_gravity = 0.0;  // -m g . x
  double elastic = 0.0;            // the contacts' (Hooke: k_n d^2/2 + k_t xi^2/2, + k_r theta^2/2)
  double total() const {
    return kinetic_translational + kinetic_rotational + potential_gravity + elastic;
  }
};

// Energy bookkeeping of this rank since the last reset: the dissipation and wall powers of
// every force pass integrated over the steps with the trapezoidal rule (which books a force
// at t for dt/2 on each side, as velocity Verlet applies it), the sliding losses summed. The
// walls are the smooth walls and the prescribed (glued) particles: their work on the free
// particles is -(F . v + T . w) of the forces and torques the free particles put on them.
struct EnergyLedger {
  double dissipated_damping_J = 0.0;
  double dissipated_sliding_J = 0.0;
  double work_walls_J = 0.0;
  double damping_W = 0.0, sliding_W = 0.0, walls_W = 0.0;  // rates at the last force pass
};

// The energy balance since the last reset (global): E_now - E_start = W_walls - D_damping -
// D_sliding up to the integration error, residual = (E_now - E_start) - W + D. The relative
// error divides by the energy that went through the system: |E_now - E_start| + |W| + D
// plus the kinetic and elastic energy now (so that a resting packing is not 0/0).
struct EnergyBalance {
  Energies start, now;
  double dissipated_damping_J = 0.0;
  double dissipated_sliding_J = 0.0;
  double work_walls_J = 0.0;
  double residual_J() const {
    return (now.total() - start.total()) - work_walls_J + dissipated_damping_J +
           dissipated_sliding_J;
  }
  double relative_error() const;
};

// Adds a force pass's energy figures to the ledger: the rates integrated over the step with
// the trapezoidal rule (dt_s = 0: only records the rates). walls_W: the walls' work rate,
// the smooth walls' and the prescribed particles'.
void book_energy(EnergyLedger& ledger, const ContactPower& power, double walls_W, double dt_s);

}  // namespace sbdem
