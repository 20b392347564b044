// From a validated scene to the engine of each phase: its configuration, the initial state of
// a scene of kind particles, what the engine continues from a checkpoint, and the report of a
// prepared packing.
#pragma once
#include <functional>
#include <memory>
#include <vector>

#include "sbdem/engine/simulation.hpp"
#include "sbdem/geometry/split_bottom.hpp"
#include "sbdem/io/checkpoint.hpp"
#include "sbdem/model/derived.hpp"
#include "sbdem/protocol/record.hpp"
#include "sbdem/scene/scene.hpp"

namespace sbdem {

EngineConfig engine_config(const Scene& scene, const DerivedParameters& d);

// What the engine continues from a checkpoint (or prepared packing) besides its particles:
// springs, clock and drive.
RestartState restart_state(const Checkpoint& c);

struct InitialState {
  ParticleStore particles;
  std::vector<Wall> walls;
};
// Particles (ids = list order) and plane walls of a scene of kind "particles".
InitialState particles_scene_state(const Scene& scene);

// Collective: the prepared packing's report (fill height, packing fraction of the free
// particles below it, over the wedge annulus; the glued shells summed over the ranks).
PackingReport packing_report(const Scene& scene, const DerivedParameters& d, const Simulation& sim,
                             const GlueCounts& glued);

// The walls of a phase (a split_bottom cell's rotating ones at omega; a particles scene's
// as given) and its engine configuration (friction on or off).
std::vector<Wall> phase_walls(const Scene& scene, double omega_rad_s);
EngineConfig phase_config(const Scene& scene, const DerivedParameters& d, bool friction);

// Collective, the starts of the protocol table: a new run (the scene's particles, or the
// cell filled; nullptr on every rank when stop() said so during the fill on any rank), a
// LAMMPS packing's particles (at rest unless the file gives velocities, frictionless), and
// the engine continuing a checkpoint or prepared packing with the given friction and walls
// (no force recomputed: the stored accelerations and springs are the state).
std::unique_ptr<Simulation> fresh_simulation(MPI_Comm comm, const Scene& scene,
                                             const DerivedParameters& d,
                                             const std::function<bool()>& stop);
std::unique_ptr<Simulation> imported_simulation(MPI_Comm comm, const Scene& scene,
                                                const DerivedParameters& d,
                                                const ParticleStore& particles);
std::unique_ptr<Simulation> continued_simulation(MPI_Comm comm, const Scene& scene,
                                                 const DerivedParameters& d, const Checkpoint& c,
                                                 bool friction, double walls_omega_rad_s);

// Did a packing's own scene settle under other gravity or stiffness than this scene?
bool packing_needs_resettle(const Scene& scene, const Scene& packing_scene);

}  // namespace sbdem
