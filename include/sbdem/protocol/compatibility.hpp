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

// Why a checkpoint cannot continue this scene ("" if it can): every key whose schema rule is
// same_run or same_cell (scene/schema.hpp: OnRestart) must equal the checkpoint's own scene,
// so the continuation is the same run; a checkpoint holding fields needs the same grid keys,
// and once they hold samples the same window (averaging.start_degrees, interval and
// wall_margin: samples of two windows, rates or bulk zones would mix); its protocol record
// must read, its dt be the scene's; the run must not end before the checkpoint's step. With
// new_window (--new-window) the checkpoint's averages are discarded, so the grid and window
// keys may change.
std::string restart_mismatch(const Scene& scene, const Checkpoint& c, bool new_window = false);
// Why a prepared packing cannot be used by this scene ("" if it can): it must be a
// split_bottom packing (phase "prepared") sharing the scene's same_cell keys (the cell, the
// density and the radii).
std::string packing_mismatch(const Scene& scene, const Checkpoint& c);
// What the continued run does differently from the checkpoint's run: one note per may_change
// key that did ("FILE: KEY is A here but was B in the run of CKPT ...").
std::vector<std::string> restart_notes(const Scene& scene, const Checkpoint& c);

// The scene a checkpoint or packing was made with (its /run/scene, re-read).
Scene checkpoint_scene(const Checkpoint& c);

}  // namespace sbdem
