// The checks of `check` and `run` that need the derived parameters, before anything is
// written (exit 2 naming the key, or a warning in d.warnings): the run plan means something
// (steps to run, a drive that turns for a run measured in rotation, samples in the averaging
// window, output cadences of at least dt, initial speeds below a radius per step), the
// particles fit this machine's memory, the sectors fit the ranks.
#pragma once

#include "sbdem/model/derived.hpp"
#include "sbdem/scene/scene.hpp"

namespace sbdem {

// A split_bottom run measured in rotation with rotation_hz = 0, a run without steps,
// averaging.start_degrees at or beyond the end of the run (and too few samples),
// snapshot_interval below dt (checkpoint_interval: a warning), huge snapshot output, an
// initial speed that moves a particle (or a plane) a radius per step; warnings for the
// averaging grid's rounding of dr and for g = 0 with a fill.
void check_run_plan(const Scene& scene, DerivedParameters& d);

// Refuses (InputError naming particles.count or geometry.fill_height) a run whose particles
// need more memory per rank than this machine has.
void check_memory(const Scene& scene, const DerivedParameters& d, int ranks);

// Refuses (InputError naming parallel.decomposition) more ranks than sectors allow, before
// anything is written (the engine checks again on the real particle positions).
void check_decomposition(const Scene& scene, const DerivedParameters& d, int ranks);

// Estimated memory per particle (store, pair list with springs, ghosts), bytes.
double memory_per_particle_bytes();

}  // namespace sbdem
