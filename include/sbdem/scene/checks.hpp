// The checks of a whole scene, once every section is read (io/scene_file.cpp runs them):
// what ties sections together. Kind "particles": particles from a list or a file, the mean
// radius of the list, no overlapping pair (on a cell grid), every particle on the particle
// side of every wall; split_bottom: gravity a periodic wedge can hold, a warning for a deep
// fill; the default bins of [averaging]. The physics of the contact law (an overdamped pair,
// the time step) is checked with the derived parameters (model/derived.hpp).
// Throws InputError "FILE: KEY: REASON"; warnings go into scene.warnings.
#pragma once
#include <string>

#include "sbdem/scene/scene.hpp"

namespace sbdem {

void check_scene(Scene& scene, const std::string& file);

}  // namespace sbdem
