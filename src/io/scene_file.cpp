// Scene files (SPEC section 7): TOML read with toml11 3.7 into one document tree, then
//   1. the --set overrides are written into the tree (each value parsed as a TOML value,
//      a bare string when it does not parse);
//   2. the tree is checked against the schema (scene/schema.hpp): an unknown section or key
//      is an error that suggests the closest known name;
//   3. the schema is walked section by section, [scene] first (its kind decides which
//      sections and keys the file may have): each key's value checked for its type and
//      range and stored through the key's binding, then the section's check; then the
//      scene's checks (scene/checks.hpp). The physics of the numbers (an overdamped pair, the
//      time step) is checked with the derived parameters (model/derived.hpp).
// Every error is an InputError "FILE: KEY: REASON". The scene as run (source_text) is the
// file's own text when there are no overrides; otherwise scene_as_run_toml() of the scene
// read, which re-parses to the same Scene.
// Over 400 lines: the TOML side of the whole schema (structure and suggestions, typed values,
// the walk, overrides), one concern.
#include "sbdem/io/scene_file.hpp"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string_view>
#include <toml.hpp>

#include "sbdem/core/text.hpp"
#include "sbdem/scene/checks.hpp"
#include "sbdem/scene/schema.hpp"

namespace sbdem {
namespace {

using Value = toml::basic_value<toml::discard_comments, std::map, std::vector>;
using Table = Value::table_type;
using Array = Value::array_type;

// ---------------------------------------------------------------- messages

struct SceneSource {
  std::string file;  // the name every message starts with
};

[[noreturn]] void throw_input(const SceneSource& c, const std::string& key,
                              const std::string& reason) {
  throw InputError(c.file + ": " + key + ": " + reason);
}

std::string type_name(const Value& v) {
  switch (v.type()) {
    case toml::value_t::boolean:
      return "boolean";
    case toml::value_t::integer:
      return "integer";
    case toml::value_t::floating:
      return "float";
    case toml::value_t::string:
      return "string";
    case toml::value_t::array:
      return "array";
    case toml::value_t::table:
      return "table";
    default:
      return "date/time";
  }
}

// What was found, for type errors: `float 1.5`, `string "abc"`, `array of 2 elements`.
std::string describe(const Value& v) {
  if (v.is_array()) return "array of " + std::to_string(v.as_array().size()) + " elements";
  if (v.is_table()) return "table";
  if (v.is_floating()) return "float " + shortest(v.as_floating());
  std::string text = toml::format(v);
  if (text.size() > 40) text = text.substr(0, 37) + "...";
  return type_name(v) + " " + text;
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0u : 1u)});
      diag = up;
    }
  }
  return row[b.size()];
}

// The option closest to name, or "" when none is within a few edits.
template <class Options>
std::string closest(std::string_view name, const Options& options) {
  std::string best;
  std::size_t best_d = std::numeric_limits<std::size_t>::max();
  for (const auto& o : options) {
    const std::size_t d = edit_distance(name, o);
    if (d < best_d) {
      best_d = d;
      best = std::string(o);
    }
  }
  return best_d <= std::max<std::size_t>(2, name.size() / 3) ? best : std::string();
}

std::string did_you_mean(const std::string& hint) {
  return hint.empty() ? std::string() : " (did you mean " + hint + "?)";
}

// ---------------------------------------------------------------- schema

// The key names of a section of the schema (scene/schema.cpp).
std::vector<std::string_view> key_names(const SectionSpec& s) {
  std::vector<std::string_view> out;
  for (const KeySpec& k : s.keys) out.push_back(k.name);
  return out;
}

const std::vector<std::string_view>& list_keys() {
  static const std::vector<std::string_view> keys = key_names(*find_section_spec("particles.list"));
  return keys;
}

// Top-level sections (particles.list lives inside [particles]).
bool top_level(const SectionSpec& s) {
  return s.name != "particles.list";
}

const SectionSpec* find_section(std::string_view name) {
  const SectionSpec* s = find_section_spec(name);
  return s != nullptr && top_level(*s) ? s : nullptr;
}

bool contains(const std::vector<std::string_view>& v, std::string_view k) {
  return std::find(v.begin(), v.end(), k) != v.end();
}

// "section.key" for every key an override may set.
std::vector<std::string> settable_keys() {
  std::vector<std::string> out;
  for (const SectionSpec& s : scene_schema())
    for (const KeySpec& k : s.keys)
      if (!s.tables && k.type != KeyType::tables)
        out.push_back(std::string(s.name) + "." + std::string(k.name));
  return out;
}

// Another section that has this exact key, as "section.key", or "".
std::string same_key_elsewhere(std::string_view key) {
  for (const SectionSpec& s : scene_schema())
    if (!s.tables && contains(key_names(s), key))
      return std::string(s.name) + "." + std::string(key);
  return {};
}

[[noreturn]] void unknown_key(const SceneSource& c, const std::string& path, const std::string& key,
                              const std::vector<std::string_view>& keys, bool top_section) {
  std::string hint = closest(key, keys);
  if (!hint.empty()) hint = path + "." + hint;
  if (hint.empty() && top_section) hint = same_key_elsewhere(key);
  throw_input(c, path + "." + key, "unknown key" + did_you_mean(hint));
}

void check_entries(const SceneSource& c, const Value& v, const std::string& path,
                   const std::vector<std::string_view>& keys) {
  if (!v.is_array())
    throw_input(c, path, "expected an array of tables ([[" + path + "]]), found " + describe(v));
  const Array& a = v.as_array();
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::string item = path + "[" + std::to_string(i) + "]";
    if (!a[i].is_table()) throw_input(c, item, "expected a table, found " + describe(a[i]));
    for (const auto& [k, unused] : a[i].as_table())
      if (!contains(keys, k)) unknown_key(c, item, k, keys, false);
  }
}

void check_section(const SceneSource& c, const std::string& name, const Value& v,
                   const SectionSpec& s) {
  const std::vector<std::string_view> keys = key_names(s);
  if (s.tables) return check_entries(c, v, name, keys);
  if (!v.is_table())
    throw_input(c, name, "expected a table ([" + name + "]), found " + describe(v));
  for (const auto& [k, item] : v.as_table()) {
    if (!contains(keys, k)) unknown_key(c, name, k, keys, true);
    if (name == "particles" && k == "list") check_entries(c, item, "particles.list", list_keys());
  }
}

// A sweep file (tools/sweep) is not a scene: say so instead of "unknown section".
void check_not_a_sweep(const SceneSource& c, const Table& root) {
  if (root.count("sweep") == 0) return;
  throw InputError(c.file +
                   ": this is a sweep file ([sweep] section), not a scene: run its points with "
                   "tools/sweep " +
                   c.file +
                   " --run (--status lists them, --slurm FILE writes a "
                   "Slurm array); each point is the scene of its [sweep] base with the [set] and "
                   "point overrides");
}

void check_schema(const SceneSource& c, const Table& root) {
  check_not_a_sweep(c, root);
  std::vector<std::string_view> names;
  for (const SectionSpec& s : scene_schema())
    if (top_level(s)) names.push_back(s.name);
  for (const auto& [name, v] : root) {
    if (const SectionSpec* s = find_section(name)) {
      check_section(c, name, v, *s);
      continue;
    }
    if (v.is_table() || v.is_array())
      throw_input(c, name, "unknown section" + did_you_mean(closest(name, names)));
    throw_input(c, name, "unknown top-level key" + did_you_mean(same_key_elsewhere(name)));
  }
}

// ---------------------------------------------------------------- typed values

// One table of the tree (a section or an entry) and its name in messages.
struct TableReader {
  const SceneSource& c;
  const Table* t;    // nullptr when the section is absent
  std::string path;  // "material", "walls[2]", "particles.list[7]"

  const Value* find(std::string_view key) const {
    if (t == nullptr) return nullptr;
    const auto it = t->find(std::string(key));
    return it == t->end() ? nullptr : &it->second;
  }
  [[noreturn]] void fail(std::string_view key, const std::string& reason) const {
    throw_input(c, path + "." + std::string(key), reason);
  }
  [[noreturn]] void wrong_type(std::string_view key, const std::string& expected,
                               const Value& v) const {
    fail(key, "expected " + expected + ", found " + describe(v));
  }
};

double as_number(const TableReader& r, std::string_view key, const Value& v) {
  double x = 0.0;
  if (v.is_integer())
    x = static_cast<double>(v.as_integer());
  else if (v.is_floating())
    x = v.as_floating();
  else
    r.wrong_type(key, "a number", v);
  if (!std::isfinite(x)) r.fail(key, "must be finite (got " + shortest(x) + ")");
  return x;
}

Vec3 as_vec3(const TableReader& r, std::string_view key, const Value& v) {
  const std::string expected = "an array of 3 numbers";
  if (!v.is_array() || v.as_array().size() != 3) r.wrong_type(key, expected, v);
  std::array<double, 3> xyz{};
  for (std::size_t i = 0; i < 3; ++i) {
    const Value& e = v.as_array()[i];
    if (!e.is_integer() && !e.is_floating())
      r.fail(key, "expected " + expected + ", element " + std::to_string(i) + " is " + describe(e));
    xyz[i] = as_number(r, key, e);
  }
  return {xyz[0], xyz[1], xyz[2]};
}

// The TOML reader clamps integers beyond 64 bits to the int64 limits: those are refused.
std::int64_t as_integer(const TableReader& r, std::string_view key, const Value& v) {
  if (!v.is_integer()) r.wrong_type(key, "an integer", v);
  const std::int64_t n = v.as_integer();
  if (n == std::numeric_limits<std::int64_t>::max() ||
      n == std::numeric_limits<std::int64_t>::min())
    r.fail(key,
           "out of range: integers must lie strictly between -2^63 and 2^63 - 1 (a larger "
           "value is clamped by the TOML reader, so it cannot be used)");
  return n;
}

// The value of the key's type, or a refusal naming the type expected and the one found.
KeyValue typed_value(const TableReader& r, const KeySpec& k, const Value& v) {
  switch (k.type) {
    case KeyType::boolean:
      if (!v.is_boolean()) r.wrong_type(k.name, expected_text(k), v);
      return v.as_boolean();
    case KeyType::integer:
      return as_integer(r, k.name, v);
    case KeyType::number:
      return as_number(r, k.name, v);
    case KeyType::string:
    case KeyType::choice:
      if (!v.is_string()) r.wrong_type(k.name, "a string", v);
      return v.as_string().str;
    case KeyType::vector3:
      return as_vec3(r, k.name, v);
    case KeyType::number_or_vector3:
      if (v.is_array()) return as_vec3(r, k.name, v);
      if (!v.is_integer() && !v.is_floating()) r.wrong_type(k.name, expected_text(k), v);
      return as_number(r, k.name, v);
    case KeyType::tables:
      break;
  }
  r.fail(k.name, "cannot be read as a value");
}

// ---------------------------------------------------------------- reading through the schema

void read_key(const TableReader& r, const SectionSpec& sec, const KeySpec& k, Scene& s,
              std::size_t entry) {
  const Value* v = r.find(k.name);
  if (v == nullptr) {
    if (k.required)
      r.fail(k.name, std::string("missing (required") + (k.type == KeyType::choice ? ": " : ", ") +
                         expected_text(k) + ")");
    return;
  }
  const KeyValue x = typed_value(r, k, *v);
  if (const std::string problem = value_problem(sec, k, x); !problem.empty())
    r.fail(k.name, problem);
  k.bind.set(s, entry, x);
}

// "plane walls: point, normal, velocity; cylinder walls: radius, side".
std::string variant_keys(const SectionSpec& sec) {
  std::vector<std::string_view> variants;
  for (const KeySpec& k : sec.keys)
    if (!k.bind.when.empty() && !contains(variants, k.bind.when)) variants.push_back(k.bind.when);
  std::string out;
  for (const std::string_view v : variants) {
    out += (out.empty() ? "" : "; ") + std::string(v) + " " + std::string(sec.entry_noun) + "s:";
    std::string sep = " ";
    for (const KeySpec& k : sec.keys)
      if (k.bind.when == v) out += sep + std::string(k.name), sep = ", ";
  }
  return out;
}

// The keys of one table in schema order. For entries of several variants (walls): first the
// keys common to all of them (among them the one that picks the variant), then, after
// refusing the keys of another variant, those of the entry's own.
void read_keys(const TableReader& r, const SectionSpec& sec, Scene& s, std::size_t entry) {
  for (const KeySpec& k : sec.keys)
    if (k.type != KeyType::tables && k.bind.when.empty()) read_key(r, sec, k, s, entry);
  if (!sec.variant) return;
  const std::string_view variant = sec.variant(s, entry);
  for (const KeySpec& k : sec.keys)
    if (!k.bind.when.empty() && k.bind.when != variant && r.find(k.name) != nullptr)
      r.fail(k.name, "not a key of a " + std::string(variant) + " " + std::string(sec.entry_noun) +
                         " (" + variant_keys(sec) + ")");
  for (const KeySpec& k : sec.keys)
    if (k.bind.when == variant) read_key(r, sec, k, s, entry);
}

void check_read(const TableReader& r, const SectionSpec& sec, Scene& s, std::size_t entry) {
  if (!sec.check) return;
  SectionCheck c{r.c.file, r.path, entry, r.t != nullptr, {}};
  if (r.t != nullptr)
    for (const auto& [key, unused] : *r.t) c.given.push_back(key);
  sec.check(s, c);
}

// The tree's value of a section: [name], or for a dotted name a key of its section
// (particles.list in [particles]); nullptr when absent.
const Value* section_value(const Table& root, std::string_view name) {
  const std::size_t dot = name.find('.');
  const auto it = root.find(std::string(name.substr(0, dot)));
  if (it == root.end()) return nullptr;
  if (dot == std::string_view::npos) return &it->second;
  const Table& t = it->second.as_table();
  const auto in = t.find(std::string(name.substr(dot + 1)));
  return in == t.end() ? nullptr : &in->second;
}

void read_section(const SceneSource& c, const Table& root, const SectionSpec& sec, Scene& s) {
  const Value* v = section_value(root, sec.name);
  const std::string name(sec.name);
  if (!sec.tables) {
    const TableReader r{c, v != nullptr ? &v->as_table() : nullptr, name};
    read_keys(r, sec, s, 0);
    check_read(r, sec, s, 0);
    return;
  }
  const std::size_t n = v != nullptr ? v->as_array().size() : 0;
  sec.resize(s, n);
  for (std::size_t i = 0; i < n; ++i) {
    const TableReader r{c, &v->as_array()[i].as_table(), name + "[" + std::to_string(i) + "]"};
    read_keys(r, sec, s, i);
    check_read(r, sec, s, i);
  }
}

// Sections and keys that only one kind uses (the schema says which) are errors in the other
// (they would be ignored). An empty particles.list is no particle list.
void check_kind_usage(const SceneSource& c, const Table& root, SceneKind kind) {
  const auto only = [&](const std::string& key, KindUse use) {
    throw_input(c, key,
                std::string("only used by kind \"") +
                    (use == KindUse::split_bottom ? "split_bottom" : "particles") +
                    "\" (this scene has kind \"" + kind_name(kind) + "\")");
  };
  for (const auto& [name, v] : root) {
    const SectionSpec* sec = find_section(name);
    if (sec == nullptr) continue;
    if (!kind_uses(sec->kinds, kind)) only(name, sec->kinds);
    if (sec->tables) continue;
    for (const KeySpec& k : sec->keys) {
      const auto it = v.as_table().find(std::string(k.name));
      if (it == v.as_table().end() || kind_uses(k.kinds, kind)) continue;
      if (k.type == KeyType::tables && it->second.is_array() && it->second.as_array().empty())
        continue;
      only(name + "." + std::string(k.name), k.kinds);
    }
  }
}

// [scene] first: its kind decides which sections and keys the file may have.
void read_all(const SceneSource& c, const Table& root, Scene& s) {
  const std::vector<SectionSpec>& schema = scene_schema();
  read_section(c, root, schema.front(), s);
  check_kind_usage(c, root, s.kind);
  for (std::size_t i = 1; i < schema.size(); ++i) read_section(c, root, schema[i], s);
}

// ---------------------------------------------------------------- overrides

std::string trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string_view::npos) return {};
  return std::string(s.substr(b, s.find_last_not_of(" \t") - b + 1));
}

// The text as a TOML value; a bare string when it is not one.
Value parse_override_value(const std::string& text) {
  try {
    std::istringstream is("v = " + text + "\n");
    const Value doc = toml::parse<toml::discard_comments, std::map, std::vector>(is, "--set");
    if (doc.as_table().size() == 1 && doc.contains("v")) return doc.at("v");
  } catch (const std::exception&) {
  }
  return Value(text);
}

void apply_override(const SceneSource& c, Table& root, const std::string& ov) {
  const std::string shown = "--set " + ov;
  const auto eq = ov.find('=');
  const std::string path = trim(std::string_view(ov).substr(0, eq));
  const auto dot = path.find('.');
  if (eq == std::string::npos || dot == std::string::npos)
    throw_input(c, shown, "expected section.key=value");
  const std::string sec = trim(std::string_view(path).substr(0, dot));
  const std::string key = trim(std::string_view(path).substr(dot + 1));
  const std::vector<std::string> known = settable_keys();
  if (std::find(known.begin(), known.end(), sec + "." + key) == known.end())
    throw_input(c, shown, "unknown key " + path + did_you_mean(closest(path, known)));
  auto it = root.find(sec);
  if (it == root.end()) it = root.emplace(sec, Value(Table{})).first;
  if (!it->second.is_table())
    throw_input(c, shown, sec + " is not a table in the file (found " + describe(it->second) + ")");
  it->second.as_table()[key] = parse_override_value(trim(std::string_view(ov).substr(eq + 1)));
}

// ---------------------------------------------------------------- input

Value parse_toml(const SceneSource& c, const std::string& text) {
  std::istringstream is(text);
  try {
    return toml::parse<toml::discard_comments, std::map, std::vector>(is, c.file);
  } catch (const toml::exception& e) {
    throw InputError(c.file + ": TOML syntax error near line " +
                     std::to_string(e.location().line()) + "\n" + e.what());
  } catch (const std::exception& e) {
    throw InputError(c.file + ": TOML syntax error\n" + e.what());
  }
}

std::string read_text(const std::string& path) {
  const std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"),
                                                          &std::fclose);
  if (!f) throw InputError(path + ": cannot read the scene file: " + std::strerror(errno));
  std::string text;
  std::array<char, 65536> buf{};
  std::size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), f.get())) > 0) text.append(buf.data(), n);
  if (std::ferror(f.get()) != 0)
    throw InputError(path + ": cannot read the scene file: " + std::strerror(errno));
  return text;
}

}  // namespace

Scene parse_scene(const std::string& toml_text, const std::string& source_name,
                  const std::vector<std::string>& overrides) {
  const SceneSource c{source_name};
  Value doc = parse_toml(c, toml_text);
  Table& root = doc.as_table();
  for (const auto& o : overrides) apply_override(c, root, o);
  check_schema(c, root);
  Scene s;
  s.source_path = source_name;
  s.overrides = overrides;
  read_all(c, root, s);
  check_scene(s, c.file);
  s.source_text = overrides.empty() ? toml_text : scene_as_run_toml(s);
  return s;
}

Scene read_scene_file(const std::string& path, const std::vector<std::string>& overrides) {
  return parse_scene(read_text(path), path, overrides);
}

}  // namespace sbdem
