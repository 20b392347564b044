// The one typed schema of scene files: every section and key, each key bound to its member of
// Scene, with its type, the scene kinds that use it, its unit, its allowed values (a range, or
// the spellings of an enum), whether it is required, its meaning and its restart rule. Its
// default is the member's initializer in scene/scene.hpp (the value in a default Scene), unless
// the key gives a default in words (one that depends on other keys, or "not set"). Every
// consumer walks this one table:
//   - the reader (io/scene_file.cpp) takes the sections and keys from it (unknown ones are
//     errors that suggest the closest known name; --set accepts exactly these keys), checks
//     each value's type and range as the key says and stores it through the key's binding,
//     then runs the section's check (the rules that tie its keys together) and the scene's
//     (scene/checks.hpp);
//   - `sbdem keys` prints the table as markdown: docs/scene-keys.md is that output (a test
//     compares them);
//   - scene_as_run_toml() (below) renders a Scene key by key through the bindings, so the
//     scene as run has every key with its value;
//   - protocol/compatibility.cpp compares two scenes key by key (KeySpec::value) under each
//     key's OnRestart rule.
// Adding a key: its member in scene/scene.hpp (the initializer is the default), its entry in
// the section of src/scene/schema.cpp; then the code that uses the value.
#pragma once
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "sbdem/scene/scene.hpp"

namespace sbdem {

// choice: a string naming one value of an enum (the spellings of scene.hpp).
enum class KeyType { boolean, integer, number, string, choice, vector3, number_or_vector3, tables };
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

// A key's value as read from a file, of the key's type (the reader checks the TOML types):
// boolean, integer, number, string (and choice), 3-vector.
using KeyValue = std::variant<bool, std::int64_t, double, std::string, Vec3>;

// The allowed values of a number or an integer: first the sign ("must be positive", "must be
// >= 0"), then the interval ("must be in (0, 1]", "must be >= 1"); hint follows a refusal.
struct Range {
  enum class Sign { any, positive, non_negative };
  Sign sign = Sign::any;
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false, hi_open = false;
  std::string_view hint = {};
};

// How a key reaches its member (src/scene/binding.hpp makes these from member pointers).
struct Binding {
  KeyType type = KeyType::tables;
  std::vector<const char*> choices = {};  // choice: the enum's spellings, in its order
  // Stores a value of the key's type, already checked, into the scene (entry: the index in an
  // array of tables).
  std::function<void(Scene&, std::size_t entry, const KeyValue&)> set = nullptr;
  // The value as TOML text, nullopt when not set (or not a key of this entry's variant).
  std::function<std::optional<std::string>(const Scene&, std::size_t entry)> get = nullptr;
  std::string_view when = {};  // a key of one variant of the entries only ("cylinder")
};

struct KeySpec {
  std::string_view name = {};
  Binding bind = {};
  std::string_view unit = {};          // SI unit ("" for dimensionless, strings and booleans)
  Range range = {};                    // numbers and integers
  std::string_view meaning = {};       // what it does
  KindUse kinds = KindUse::both;       // both: the kinds of its section
  std::string_view default_note = {};  // the default in words ("": the value in a default Scene)
  OnRestart on_restart = OnRestart::same_run;
  bool required = false;  // (of its variant, for a key of one variant)
  KeyType type = bind.type;

  // The key's value in the scene (entry: the index in an array of tables) as TOML text, or
  // nullopt when the key is not set (or does not apply to this entry).
  std::optional<std::string> value(const Scene& s, std::size_t entry) const {
    return bind.get ? bind.get(s, entry) : std::nullopt;
  }
};

// What a section's check sees besides the scene: where the section is, which keys the file
// gave, and how to refuse ("FILE: PATH.KEY: REASON").
struct SectionCheck {
  std::string file;                // the name every message starts with
  std::string path;                // "time", "walls[2]"
  std::size_t entry = 0;           // an array of tables: the entry
  bool present = false;            // the file has the section (or this entry)
  std::vector<std::string> given;  // the keys the file gave in it
  bool has(std::string_view key) const;
  [[noreturn]] void fail(std::string_view key, const std::string& reason) const;
  [[noreturn]] void fail_keys(const std::string& keys, const std::string& reason) const;
};

struct SectionSpec {
  std::string_view name = {};  // "scene" ... ; "walls" and "particles.list": arrays of tables
  bool tables = false;         // an array of tables ([[walls]], [[particles.list]])
  KindUse kinds = KindUse::both;
  std::string_view meaning = {};
  std::vector<KeySpec> keys = {};
  // An optional section: whether the scene has it (null: always there).
  std::function<bool(const Scene&)> present = nullptr;
  // The rules between its keys, once they are read (each entry of an array of tables).
  std::function<void(Scene&, const SectionCheck&)> check = nullptr;
  // An array of tables: its entries in the scene, and making room for n of them.
  std::function<std::size_t(const Scene&)> count = nullptr;
  std::function<void(Scene&, std::size_t n)> resize = nullptr;
  // Entries of several variants: the variant of an entry (its spelling), and what an entry is
  // called in messages ("not a key of a cylinder wall").
  std::function<const char*(const Scene&, std::size_t)> variant = nullptr;
  std::string_view entry_noun = {};
};

// Sections in the order the scene as run writes them (and the reader reads them).
const std::vector<SectionSpec>& scene_schema();
const SectionSpec* find_section_spec(std::string_view name);
bool kind_uses(KindUse use, SceneKind kind);
const char* kind_name(SceneKind kind);
// Whether the scene has the section (an optional one may be absent).
bool section_present(const SectionSpec& sec, const Scene& s);
// The entries of the section in the scene: 1 for a table, the entries of an array of tables
// (none for particles.list when the particles come from particles.file).
std::size_t section_entries(const SectionSpec& sec, const Scene& s);

// Why a value is outside the key's range or choices ("must be positive (got -3)", "unknown
// wall kind \"sphere\": must be ..."), or "".
std::string value_problem(const SectionSpec& sec, const KeySpec& key, const KeyValue& value);
// The allowed values in words for the docs ("> 0", "(0, 1]", "\"auto\", \"sectors\"..."),
// and what a value of the key is ("a positive number") for messages.
std::string allowed_text(const KeySpec& key);
std::string expected_text(const KeySpec& key);

// The words of the docs for a key's type ("number", "3 numbers"), the kinds that use it
// ("both", "split_bottom", "particles") and its restart rule ("same_cell"); its default as
// TOML text in a default Scene of its kind (nullopt: not set), and in words for the docs
// (the default_note, "required", the TOML text or "not set").
const char* type_text(KeyType type);
const char* kinds_text(KindUse kinds);
const char* on_restart_text(OnRestart rule);
std::optional<std::string> default_value(const SectionSpec& sec, const KeySpec& key);
std::string default_text(const SectionSpec& sec, const KeySpec& key);

// docs/scene-keys.md: every section and key with type, kinds, unit, default, meaning and
// allowed values.
std::string scene_keys_markdown();

// The scene as run, fully resolved: every key its kind uses with its value (defaults
// expanded, --set overrides applied, unset optional keys as comments), in schema order, as
// TOML text that parse_scene (io/scene_file.hpp) reads back to the same Scene (a scene whose
// particles come from particles.file names the file instead of listing them). Written into
// checkpoints, prepared packings, run.json and particles.h5.
std::string scene_as_run_toml(const Scene& scene);

}  // namespace sbdem
