// Where a scene argument is read from: a path that exists is used as given; otherwise a
// relative name is looked up among the scenes installed with sbdem, PREFIX/share/sbdem/inputs,
// found from the executable's own location (PREFIX/bin/sbdem), as given and with ".toml"
// added, so that `sbdem info demo` or `sbdem run sweeps/laptop.toml` works from any directory
// after `cmake --install`. A name found nowhere is bad input whose message lists every place
// looked in.
#pragma once
#include <string>
#include <vector>

namespace sbdem {

// The folder of installed scenes beside this executable (it may not exist, e.g. in a build
// tree).
std::string installed_inputs_dir();
// The places a scene argument is looked for, in order.
std::vector<std::string> scene_candidates(const std::string& argument,
                                          const std::string& inputs_dir);
// The scene file for the argument; throws InputError naming the places looked in.
std::string resolve_scene_argument(const std::string& argument);

}  // namespace sbdem
