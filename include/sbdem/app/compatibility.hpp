// Which checkpoints and prepared packings a scene may continue from: a restart continues the
// same run (the same physics, clock, walls and averaging grid; the run length, outputs and
// decomposition may change), a prepared packing fits only the cell and particles it was made
// for. Mismatches are bad input (exit 2) and name the key that differs.
#pragma once
#include <string>
#include <vector>

#include "sbdem/io/checkpoint.hpp"
#include "sbdem/scene/scene.hpp"

namespace sbdem {

// Why a checkpoint cannot continue this scene ("" if it can): the scene's physics (every key
// but [time] steps/duration/rotation_degrees, [output], [averaging] start_degrees/interval,
// [parallel] and preparation.allow_unsettled) must equal the checkpoint's own scene, so the
// continuation is the same run; a checkpoint holding fields needs the same averaging.dr, dz.
std::string restart_mismatch(const Scene& scene, const Checkpoint& c);
// Why a prepared packing cannot be used by this scene ("" if it can): it must be a
// split_bottom packing (phase "prepared") of the same cell geometry, density and radii.
std::string packing_mismatch(const Scene& scene, const Checkpoint& c);
// What the continued run does differently from the checkpoint's run: one note per key that
// may change on a restart and did ("FILE: KEY is A here but was B in the run of CKPT ...").
std::vector<std::string> restart_notes(const Scene& scene, const Checkpoint& c);

// The scene a checkpoint or packing was made with (its /run/scene, re-read).
Scene checkpoint_scene(const Checkpoint& c);

}  // namespace sbdem
