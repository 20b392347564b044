// The protocol as one table: each phase with the engine setup it runs with, how it ends, what
// follows it and the phase after it. A run enters the table where its start puts it
// (StartKind) and follows `next` until Phase::done; a restart enters at its checkpoint's
// phase. Cadences (KE checks, snapshots, checkpoints) count global steps from fixed origins,
// so a restarted run takes the same decisions at the same steps as the uninterrupted one.
#pragma once
#include <cstdint>

#include "sbdem/protocol/phase.hpp"

namespace sbdem {

enum class Ending {
  settled,     // the kinetic-energy criterion, checked every kSettleCheckEvery steps after the
               // phase's minimum time, or preparation.settle_max of simulated time
  run_length,  // the run's steps (time.steps, duration or rotation_degrees) from the phase's start
  at_once,     // no steps: the state is already what the phase stands for
};

enum class Then {
  nothing,
  glue_and_prepare,  // glue the wall shells, write prepared.h5 (its bed must have settled)
  write_prepared,    // write prepared.h5 (its bed must have settled)
};

struct PhaseStep {
  Phase phase;
  bool friction;    // tangential springs and sliding as the scene's material says (else off)
  bool walls_turn;  // the rotating walls and glued particles at the drive rate (else at rest)
  bool averaging;   // field samples ([averaging] section) and warnings of large overlaps
  Ending ends;
  Then then;
  Phase next;
};

// clang-format off
inline constexpr PhaseStep kProtocol[] = {
  // phase            friction  walls turn  fields  ends when            then                    next
  {Phase::settle,     false,    false,      false,  Ending::settled,     Then::glue_and_prepare, Phase::shear},
  {Phase::resettle,   false,    false,      false,  Ending::settled,     Then::write_prepared,   Phase::shear},
  {Phase::prepared,   false,    false,      false,  Ending::at_once,     Then::nothing,          Phase::shear},
  {Phase::shear,      true,     true,       true,   Ending::run_length,  Then::nothing,          Phase::done},
  {Phase::run,        true,     true,       true,   Ending::run_length,  Then::nothing,          Phase::done},
};
// clang-format on

// How a run begins, and the phase it enters the table at.
enum class StartKind {
  fill,            // split_bottom: the lattice fill                       -> settle
  lammps_packing,  // split_bottom, [preparation] packing a LAMMPS data file -> settle
  prepared,        // a prepared.h5 of the same g and k_n                  -> prepared
  prepared_other,  // a prepared.h5 settled under another g or k_n         -> resettle
  particles,       // kind particles: the listed particles                 -> run
  checkpoint,      // --restart                                   -> the checkpoint's phase
};

inline constexpr std::int64_t kSettleCheckEvery = 200;    // steps between KE checks
inline constexpr double kResettleMinContactTimes = 50.0;  // a resettle runs at least this many t_c

const PhaseStep& protocol_step(Phase phase);

}  // namespace sbdem
