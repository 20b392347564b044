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

// What a key may do between a checkpoint and the scene that continues it (or a prepared
// packing and the scene that starts from it); protocol/compatibility.cpp derives its checks
// from these rules, so a new key is classified where it is declared:
//   same_run    decides the trajectory: a restart must have it equal (the default);
//   same_cell   also decides which prepared packings fit (the cell, the density, the radii);
//   grid        the averaging grid and binning: equal when the checkpoint holds fields;
//   may_change  run length, outputs, decomposition: a restart may change it (and says so);
//   free        changes nothing that a restart or a packing compares (author, masks).
enum class OnRestart { same_run, same_cell, grid, may_change, free };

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
  OnRestart on_restart = OnRestart::same_run;
};

struct SectionSpec {
  std::string_view name;  // "scene" ... ; "walls" and "particles.list" are arrays of tables
  bool tables;            // an array of tables ([[walls]], [[particles.list]])
  KindUse kinds;
  std::string_view meaning;
  std::vector<KeySpec> keys;
  // An optional section: whether the scene has it (null: always there).
  std::function<bool(const Scene&)> present = nullptr;
};

// Sections in the order the scene as run writes them.
const std::vector<SectionSpec>& scene_schema();
const SectionSpec* find_section_spec(std::string_view name);
bool kind_uses(KindUse use, SceneKind kind);
const char* kind_name(SceneKind kind);
// Whether the scene has the section (an optional one may be absent).
bool section_present(const SectionSpec& sec, const Scene& s);
// The entries of the section in the scene: 1 for a table, the entries of an array of tables
// (none for particles.list when the particles come from particles.file).
std::size_t section_entries(const SectionSpec& sec, const Scene& s);

// docs/scene-keys.md: every section and key with type, kinds, unit, default and meaning.
std::string scene_keys_markdown();

// The scene as run, fully resolved: every key its kind uses with its value (defaults
// expanded, --set overrides applied, unset optional keys as comments), in schema order, as
// TOML text that parse_scene (io/scene_file.hpp) reads back to the same Scene (a scene whose
// particles come from particles.file names the file instead of listing them). Written into
// checkpoints, prepared packings, run.json and particles.h5.
std::string scene_as_run_toml(const Scene& scene);

}  // namespace sbdem
