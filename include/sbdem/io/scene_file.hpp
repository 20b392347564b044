// Scene files (SPEC section 7): TOML text into a validated Scene (scene/scene.hpp), with the
// section and key names taken from the one schema (scene/schema.hpp).
#pragma once
#include <string>
#include <vector>

#include "sbdem/scene/scene.hpp"

namespace sbdem {

// Parse and validate a scene file; overrides are "section.key=value" (TOML value syntax).
// Throws InputError naming the file, the key and the reason.
Scene read_scene_file(const std::string& path, const std::vector<std::string>& overrides = {});
// The same from TOML text (tests, and sweep tools); source_name is used in messages.
Scene parse_scene(const std::string& toml_text, const std::string& source_name,
                  const std::vector<std::string>& overrides = {});

}  // namespace sbdem
