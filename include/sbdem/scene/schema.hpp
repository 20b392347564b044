// The one schema of scene files: every section and key with its type, the scene kinds that
// use it, its unit, its meaning, its default and how to read its value off a Scene. From it:
//   - the reader (io/scene_file.cpp) takes the names of sections and keys (unknown ones are
//     errors that suggest the closest known name; --set accepts exactly these keys);
//   - `sbdem keys` prints the table as markdown: docs/scene-keys.md is that output (a test
//     compares them);
//   - scene_as_run_toml() (below) renders a Scene key by key through the value getters,
//     so the scene as run has every key with its value.
// A key's documented default is its value in a default Scene of its kind, unless the key
// gives a default in words (a default that depends on other keys, or "not set").
#pragma once
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sbdem/scene/scene.hpp"

namespace sbdem {

enum class KeyType { boolean, integer, number, string, vector3, number_or_vector3, tables };
enum class KindUse { both, split_bottom, particles };

struct KeySpec {
  std::string_view name;
  KeyType type;
  KindUse kinds;
  std::string_view unit;          // SI unit ("" for dimensionless, strings and booleans)
  std::string_view meaning;       // what it does, its range
  std::string_view default_note;  // the default in words ("": the value in a default Scene)
  // The key's value in the scene (entry: the index in an array of tables) as TOML text, or
  // nullopt when the key is not set (or does not apply to this entry).
  std::function<std::optional<std::string>(const Scene&, std::size_t entry)> value;
};

struct SectionSpec {
  std::string_view name;  // "scene" ... ; "walls" and "particles.list" are arrays of tables
  bool tables;            // an array of tables ([[walls]], [[particles.list]])
  KindUse kinds;
  std::string_view meaning;
  std::vector<KeySpec> keys;
};

// Sections in the order the scene as run writes them.
const std::vector<SectionSpec>& scene_schema();
const SectionSpec* find_section_spec(std::string_view name);
bool kind_uses(KindUse use, SceneKind kind);
const char* kind_name(SceneKind kind);

// docs/scene-keys.md: every section and key with type, kinds, unit, default and meaning.
std::string scene_keys_markdown();

// The scene as run, fully resolved: every key its kind uses with its value (defaults
// expanded, --set overrides applied, unset optional keys as comments), in schema order, as
// TOML text that parse_scene (io/scene_file.hpp) reads back to the same Scene (a scene whose
// particles come from particles.file names the file instead of listing them). Written into
// checkpoints, prepared packings, run.json and particles.h5.
std::string scene_as_run_toml(const Scene& scene);

}  // namespace sbdem
