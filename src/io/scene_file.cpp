// Scene files (SPEC section 7): TOML read with toml11 3.7 into one document tree, then
// Over 400 lines: the typed reader of every section, with suggestions for unknown keys.
//   1. the --set overrides are written into the tree (each value parsed as a TOML value,
//      a bare string when it does not parse);
//   2. the tree is checked against a fixed schema: an unknown section or key is an error
//      that suggests the closest known name;
//   3. every section is read into Scene, each value checked for type and range as it is
//      read; then come the checks that need several values (geometry order, kind-specific
//      sections, initial overlaps on a cell grid, the contact time of a mean pair).
// Every error is an InputError "FILE: KEY: REASON". The scene as run (source_text) is the
// file's own text when there are no overrides; otherwise the merged tree written back in
// schema order, floats in shortest round-trip form, so it re-parses to the same Scene.
#include "sbdem/io/scene_file.hpp"

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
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
#include <unordered_map>

#include "sbdem/contact/contact_params.hpp"
#include "sbdem/core/text.hpp"
#include "sbdem/particles/sphere.hpp"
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

// ---------------------------------------------------------------- typed access

// One table of the tree (a section or a list entry) and its name in messages.
struct SectionReader {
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

SectionReader section(const SceneSource& c, const Table& root, std::string_view name) {
  const auto it = root.find(std::string(name));
  return SectionReader{c, it == root.end() ? nullptr : &it->second.as_table(), std::string(name)};
}

double as_number(const SectionReader& s, std::string_view key, const Value& v) {
  double x = 0.0;
  if (v.is_integer())
    x = static_cast<double>(v.as_integer());
  else if (v.is_floating())
    x = v.as_floating();
  else
    s.wrong_type(key, "a number", v);
  if (!std::isfinite(x)) s.fail(key, "must be finite (got " + shortest(x) + ")");
  return x;
}

Vec3 as_vec3(const SectionReader& s, std::string_view key, const Value& v) {
  const std::string expected = "an array of 3 numbers";
  if (!v.is_array() || v.as_array().size() != 3) s.wrong_type(key, expected, v);
  std::array<double, 3> xyz{};
  for (std::size_t i = 0; i < 3; ++i) {
    const Value& e = v.as_array()[i];
    if (!e.is_integer() && !e.is_floating())
      s.fail(key, "expected " + expected + ", element " + std::to_string(i) + " is " + describe(e));
    xyz[i] = as_number(s, key, e);
  }
  return {xyz[0], xyz[1], xyz[2]};
}

std::optional<Vec3> get_vec3(const SectionReader& s, std::string_view key) {
  const Value* v = s.find(key);
  if (v == nullptr) return std::nullopt;
  return as_vec3(s, key, *v);
}

Vec3 required_vec3(const SectionReader& s, std::string_view key) {
  const auto v = get_vec3(s, key);
  if (!v) s.fail(key, "missing (required, an array of 3 numbers)");
  return *v;
}

// The TOML reader clamps integers beyond 64 bits to the int64 limits: those are refused.
std::optional<std::int64_t> get_integer(const SectionReader& s, std::string_view key) {
  const Value* v = s.find(key);
  if (v == nullptr) return std::nullopt;
  if (!v->is_integer()) s.wrong_type(key, "an integer", *v);
  const std::int64_t n = v->as_integer();
  if (n == std::numeric_limits<std::int64_t>::max() ||
      n == std::numeric_limits<std::int64_t>::min())
    s.fail(key,
           "out of range: integers must lie strictly between -2^63 and 2^63 - 1 (a larger "
           "value is clamped by the TOML reader, so it cannot be used)");
  return n;
}

std::optional<bool> get_bool(const SectionReader& s, std::string_view key) {
  const Value* v = s.find(key);
  if (v == nullptr) return std::nullopt;
  if (!v->is_boolean()) s.wrong_type(key, "a boolean", *v);
  return v->as_boolean();
}

std::optional<std::string> get_string(const SectionReader& s, std::string_view key) {
  const Value* v = s.find(key);
  if (v == nullptr) return std::nullopt;
  if (!v->is_string()) s.wrong_type(key, "a string", *v);
  return v->as_string().str;
}

enum class Range { any, positive, non_negative };

// A number, checked against range when present.
std::optional<double> checked(const SectionReader& s, std::string_view key, Range range) {
  const Value* v = s.find(key);
  if (v == nullptr) return std::nullopt;
  const double x = as_number(s, key, *v);
  if (range == Range::positive && !(x > 0.0))
    s.fail(key, "must be positive (got " + shortest(x) + ")");
  if (range == Range::non_negative && !(x >= 0.0))
    s.fail(key, "must be >= 0 (got " + shortest(x) + ")");
  return x;
}

std::optional<std::int64_t> positive_integer(const SectionReader& s, std::string_view key) {
  const auto n = get_integer(s, key);
  if (n && *n <= 0) s.fail(key, "must be positive (got " + std::to_string(*n) + ")");
  return n;
}

// ---------------------------------------------------------------- sections

SceneKind read_kind(const SectionReader& s) {
  const auto kind = get_string(s, "kind");
  if (!kind) s.fail("kind", "missing (required: \"split_bottom\" or \"particles\")");
  if (*kind == "split_bottom") return SceneKind::split_bottom;
  if (*kind == "particles") return SceneKind::particles;
  s.fail("kind", "must be \"split_bottom\" or \"particles\" (got \"" + *kind + "\")");
}

void read_scene_section(const SectionReader& s, Scene& out) {
  out.kind = read_kind(s);
  if (const auto seed = get_integer(s, "seed")) {
    if (*seed < 0)
      s.fail("seed", "must be >= 0 (got " + std::to_string(*seed) + ") and at most 2^63 - 2");
    out.seed = static_cast<std::uint64_t>(*seed);
  }
}

void read_material(const SectionReader& s, MaterialSpec& m) {
  m.density_kg_m3 = checked(s, "density", Range::positive).value_or(m.density_kg_m3);
  m.stiffness_N_m = checked(s, "stiffness", Range::positive).value_or(m.stiffness_N_m);
  m.restitution = checked(s, "restitution", Range::any).value_or(m.restitution);
  if (!(m.restitution > 0.0 && m.restitution <= 1.0))
    s.fail("restitution", "must be in (0, 1] (got " + shortest(m.restitution) + ")");
  m.friction = checked(s, "friction", Range::non_negative).value_or(m.friction);
  m.tangential_stiffness_ratio = checked(s, "tangential_stiffness_ratio", Range::non_negative)
                                     .value_or(m.tangential_stiffness_ratio);
  m.tangential_damping_ratio = checked(s, "tangential_damping_ratio", Range::non_negative)
                                   .value_or(m.tangential_damping_ratio);
  if (m.friction > 0.0 && !(m.tangential_stiffness_ratio > 0.0))
    s.fail("tangential_stiffness_ratio", "must be positive when material.friction > 0 (got " +
                                             shortest(m.tangential_stiffness_ratio) +
                                             ", friction " + shortest(m.friction) + ")");
}

// g = magnitude along -z, or the full 3-vector.
Vec3 read_gravity(const SectionReader& s, Vec3 fallback) {
  const Value* v = s.find("g");
  if (v == nullptr) return fallback;
  if (v->is_array()) return as_vec3(s, "g", *v);
  if (!v->is_integer() && !v->is_floating())
    s.wrong_type("g", "a number (magnitude along -z) or an array of 3 numbers", *v);
  const double g = as_number(s, "g", *v);
  if (g < 0.0)
    s.fail("g", "a magnitude must be >= 0 (got " + shortest(g) +
                    "); give a 3-vector for another direction");
  return {0.0, 0.0, 0.0 - g};
}

void read_time(const SectionReader& s, TimeSpec& t) {
  t.dt_fraction = checked(s, "dt_fraction", Range::positive).value_or(t.dt_fraction);
  t.duration_s = checked(s, "duration", Range::positive);
  t.rotation_degrees = checked(s, "rotation_degrees", Range::positive);
  t.spinup_degrees = checked(s, "spinup_degrees", Range::non_negative).value_or(t.spinup_degrees);
  if (t.rotation_degrees && t.spinup_degrees > *t.rotation_degrees)
    s.fail("spinup_degrees", "the spin-up (" + shortest(t.spinup_degrees) +
                                 " degrees) must not be longer than time.rotation_degrees (" +
                                 shortest(*t.rotation_degrees) + ")");
  t.steps = positive_integer(s, "steps");
  t.allow_unstable_dt = get_bool(s, "allow_unstable_dt").value_or(t.allow_unstable_dt);
}

void read_geometry(const SectionReader& s, GeometrySpec& g) {
  g.r_inner_m = checked(s, "r_inner", Range::positive).value_or(g.r_inner_m);
  g.r_split_m = checked(s, "r_split", Range::positive).value_or(g.r_split_m);
  g.r_outer_m = checked(s, "r_outer", Range::positive).value_or(g.r_outer_m);
  g.sector_degrees = checked(s, "sector_degrees", Range::positive).value_or(g.sector_degrees);
  if (g.sector_degrees > 360.0)
    s.fail("sector_degrees", "must be in (0, 360] (got " + shortest(g.sector_degrees) + ")");
  g.rotation_hz = checked(s, "rotation_hz", Range::non_negative).value_or(g.rotation_hz);
  g.fill_height_m = checked(s, "fill_height", Range::positive).value_or(g.fill_height_m);
  const auto order = [&](const std::string& a, double va, const std::string& b, double vb) {
    if (!(va < vb))
      throw_input(s.c, "geometry." + a + ", geometry." + b,
                  "must satisfy 0 < r_inner < r_split < r_outer (got " + a + " = " + shortest(va) +
                      ", " + b + " = " + shortest(vb) + ")");
  };
  order("r_inner", g.r_inner_m, "r_split", g.r_split_m);
  order("r_split", g.r_split_m, "r_outer", g.r_outer_m);
}

ParticleEntry read_list_entry(const SectionReader& e) {
  ParticleEntry p;
  p.position_m = required_vec3(e, "position");
  p.velocity_m_s = get_vec3(e, "velocity").value_or(Vec3{});
  p.angular_velocity_rad_s = get_vec3(e, "angular_velocity").value_or(Vec3{});
  const auto radius = checked(e, "radius", Range::positive);
  if (!radius) e.fail("radius", "missing (required, a positive number)");
  p.radius_m = *radius;
  p.fixed = get_bool(e, "fixed").value_or(false);
  return p;
}

void read_particles(const SectionReader& s, ParticlesSpec& p) {
  p.radius_mean_given = s.find("radius_mean") != nullptr;
  p.radius_mean_m = checked(s, "radius_mean", Range::positive).value_or(p.radius_mean_m);
  p.radius_ratio = checked(s, "radius_ratio", Range::any).value_or(p.radius_ratio);
  if (!(p.radius_ratio >= 1.0))
    s.fail("radius_ratio",
           "must be >= 1 (it is a_max / a_min; got " + shortest(p.radius_ratio) + ")");
  p.count = positive_integer(s, "count");
  p.file = get_string(s, "file").value_or(p.file);
  const Value* list = s.find("list");
  if (list == nullptr) return;
  const Array& a = list->as_array();
  for (std::size_t i = 0; i < a.size(); ++i)
    p.list.push_back(read_list_entry(
        SectionReader{s.c, &a[i].as_table(), "particles.list[" + std::to_string(i) + "]"}));
}

// Unit vector along n; scaled first so that tiny or huge components do not under/overflow.
Vec3 unit_normal(const SectionReader& w, Vec3 n) {
  const double scale = std::max({std::abs(n.x), std::abs(n.y), std::abs(n.z)});
  if (!(scale > 0.0)) w.fail("normal", "must be non-zero (got [0, 0, 0])");
  n = Vec3{n.x / scale, n.y / scale, n.z / scale};
  const double len = norm(n);
  return Vec3{n.x / len, n.y / len, n.z / len};
}

// Keys of one wall kind are errors on a wall of the other kind (they would be ignored).
void refuse_keys(const SectionReader& w, const std::string& kind,
                 std::initializer_list<const char*> keys) {
  for (const char* k : keys)
    if (w.find(k) != nullptr)
      w.fail(k, "not a key of a " + kind +
                    " wall (plane walls: point, normal, velocity; "
                    "cylinder walls: radius, side)");
}

void read_cylinder(const SectionReader& w, WallEntry& out) {
  refuse_keys(w, "cylinder", {"point", "normal", "velocity"});
  const auto radius = checked(w, "radius", Range::positive);
  if (!radius) w.fail("radius", "missing (required for a cylinder, a positive number)");
  out.radius_m = *radius;
  const std::string side = get_string(w, "side").value_or(enum_name(out.side));
  const auto s = enum_from<WallEntry::Side>(side);
  if (!s)
    w.fail("side",
           "must be \"inside\" (particles at r < radius) or \"outside\" (got \"" + side + "\")");
  out.side = *s;
}

WallEntry read_wall(const SectionReader& w) {
  WallEntry out;
  const std::string kind = get_string(w, "kind").value_or(enum_name(out.kind));
  const auto k = enum_from<WallEntry::Kind>(kind);
  if (!k) w.fail("kind", "unknown wall kind \"" + kind + "\" (known: \"plane\", \"cylinder\")");
  out.kind = *k;
  if (out.kind == WallEntry::Kind::cylinder) {
    read_cylinder(w, out);
    return out;
  }
  refuse_keys(w, "plane", {"radius", "side"});
  out.point_m = required_vec3(w, "point");
  out.normal_given = required_vec3(w, "normal");
  out.normal = unit_normal(w, out.normal_given);
  out.velocity_m_s = get_vec3(w, "velocity").value_or(Vec3{});
  return out;
}

std::vector<WallEntry> read_walls(const SceneSource& c, const Table& root) {
  std::vector<WallEntry> walls;
  const auto it = root.find("walls");
  if (it == root.end()) return walls;
  const Array& a = it->second.as_array();
  for (std::size_t i = 0; i < a.size(); ++i)
    walls.push_back(
        read_wall(SectionReader{c, &a[i].as_table(), "walls[" + std::to_string(i) + "]"}));
  return walls;
}

void read_averaging(const SectionReader& s, AveragingSpec& a) {
  a.enabled = s.t != nullptr;
  a.dr_m = checked(s, "dr", Range::positive).value_or(a.dr_m);
  a.dz_m = checked(s, "dz", Range::positive).value_or(a.dz_m);
  a.start_degrees = checked(s, "start_degrees", Range::non_negative).value_or(a.start_degrees);
  a.interval_s = checked(s, "interval", Range::non_negative).value_or(a.interval_s);
  const std::string binning = get_string(s, "binning").value_or(enum_name(a.binning));
  const auto b = enum_from<AveragingSpec::Binning>(binning);
  if (!b)
    s.fail("binning",
           "must be \"volume\" (each particle and its stress shared among the bins "
           "by its volume in each, the default), \"branch\" (contact stress shared "
           "along the branch vectors) or \"centre\" (got \"" +
               binning + "\")");
  a.binning = *b;
  a.min_bulk_fraction =
      checked(s, "min_bulk_fraction", Range::positive).value_or(a.min_bulk_fraction);
  if (a.min_bulk_fraction > 1.0)
    s.fail("min_bulk_fraction", "must be in (0, 1] (got " + shortest(a.min_bulk_fraction) + ")");
  a.wall_margin_m = checked(s, "wall_margin", Range::positive);
}

void read_output(const SectionReader& s, OutputSpec& o) {
  o.snapshot_interval_s =
      checked(s, "snapshot_interval", Range::non_negative).value_or(o.snapshot_interval_s);
  o.checkpoint_interval_s =
      checked(s, "checkpoint_interval", Range::non_negative).value_or(o.checkpoint_interval_s);
  o.wall_limit_s = checked(s, "wall_limit", Range::non_negative).value_or(o.wall_limit_s);
  o.author = get_string(s, "author").value_or(o.author);
}

void read_preparation(const SectionReader& s, PreparationSpec& p) {
  p.settle_ke_fraction =
      checked(s, "settle_ke_fraction", Range::positive).value_or(p.settle_ke_fraction);
  p.settle_max_s = checked(s, "settle_max", Range::positive).value_or(p.settle_max_s);
  p.allow_unsettled = get_bool(s, "allow_unsettled").value_or(p.allow_unsettled);
  p.shell_radii = checked(s, "shell_radii", Range::non_negative).value_or(p.shell_radii);
  p.fill_fraction = checked(s, "fill_fraction", Range::positive).value_or(p.fill_fraction);
  if (!(p.fill_fraction < 1.0))
    s.fail("fill_fraction", "must be in (0, 1) (got " + shortest(p.fill_fraction) + ")");
  p.packing = get_string(s, "packing").value_or(p.packing);
}

void read_parallel(const SectionReader& s, ParallelSpec& p) {
  const std::string d = get_string(s, "decomposition").value_or(enum_name(p.decomposition));
  const auto e = enum_from<ParallelSpec::Decomposition>(d);
  if (!e) s.fail("decomposition", "must be \"auto\", \"sectors\" or \"metis\" (got \"" + d + "\")");
  p.decomposition = *e;
}

bool has_key(const Table& root, const std::string& sec, const std::string& key) {
  const auto it = root.find(sec);
  return it != root.end() && it->second.as_table().count(key) != 0;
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

void read_all(const SceneSource& c, const Table& root, Scene& s) {
  read_scene_section(section(c, root, "scene"), s);
  check_kind_usage(c, root, s.kind);
  read_material(section(c, root, "material"), s.material);
  s.gravity_m_s2 = read_gravity(section(c, root, "gravity"), s.gravity_m_s2);
  read_time(section(c, root, "time"), s.time);
  read_geometry(section(c, root, "geometry"), s.geometry);
  read_particles(section(c, root, "particles"), s.particles);
  s.walls = read_walls(c, root);
  s.neighbors.skin_fraction =
      checked(section(c, root, "neighbors"), "skin_fraction", Range::positive)
          .value_or(s.neighbors.skin_fraction);
  read_averaging(section(c, root, "averaging"), s.averaging);
  read_output(section(c, root, "output"), s.output);
  read_parallel(section(c, root, "parallel"), s.parallel);
  read_preparation(section(c, root, "preparation"), s.preparation);
}

// ---------------------------------------------------------------- cross checks

std::string entry(std::size_t i) {
  return "particles.list[" + std::to_string(i) + "]";
}

// Cells of edge >= the largest diameter (and at most 2^20 per axis), so an overlapping pair
// lies in the same or in adjacent cells.
struct CellGrid {
  Vec3 lo;
  double h = 1.0;
  std::array<std::int64_t, 3> cell(Vec3 p) const {
    const auto idx = [&](double x, double l) {
      const double q = (x - l) / h;
      return std::isfinite(q) ? static_cast<std::int64_t>(q) : std::int64_t{0};
    };
    return {idx(p.x, lo.x), idx(p.y, lo.y), idx(p.z, lo.z)};
  }
  static std::uint64_t key(std::int64_t i, std::int64_t j, std::int64_t k) {  // i, j, k >= -1
    return static_cast<std::uint64_t>(i + 1) | (static_cast<std::uint64_t>(j + 1) << 21) |
           (static_cast<std::uint64_t>(k + 1) << 42);
  }
};

CellGrid make_grid(const std::vector<ParticleEntry>& list) {
  Vec3 lo = list[0].position_m, hi = lo;
  double a_max = 0.0;
  for (const auto& p : list) {
    lo = {std::min(lo.x, p.position_m.x), std::min(lo.y, p.position_m.y),
          std::min(lo.z, p.position_m.z)};
    hi = {std::max(hi.x, p.position_m.x), std::max(hi.y, p.position_m.y),
          std::max(hi.z, p.position_m.z)};
    a_max = std::max(a_max, p.radius_m);
  }
  const double extent = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});
  return CellGrid{lo, std::max(2.0 * a_max, extent / 1048576.0)};
}

[[noreturn]] void report_overlap(const SceneSource& c, const std::vector<ParticleEntry>& list,
                                 std::size_t i, std::size_t j) {
  const double dist = norm(list[j].position_m - list[i].position_m);
  const double sum = list[i].radius_m + list[j].radius_m;
  throw_input(c, entry(j),
              "overlaps " + entry(i) + " by " + shortest(sum - dist) + " m (centre distance " +
                  shortest(dist) + " m, radii " + shortest(list[i].radius_m) + " m + " +
                  shortest(list[j].radius_m) + " m)");
}

// Reports the pair (i, j), i < j, with the lowest j and then the lowest i.
void check_overlaps(const SceneSource& c, const std::vector<ParticleEntry>& list) {
  const CellGrid grid = make_grid(list);
  std::unordered_map<std::uint64_t, std::vector<std::size_t>> cells;
  for (std::size_t j = 0; j < list.size(); ++j) {
    const auto cj = grid.cell(list[j].position_m);
    std::size_t first = list.size();
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells.find(CellGrid::key(cj[0] + dx, cj[1] + dy, cj[2] + dz));
          if (it == cells.end()) continue;
          for (const std::size_t i : it->second) {
            const double sum = list[i].radius_m + list[j].radius_m;
            if (norm2(list[j].position_m - list[i].position_m) < sum * sum)
              first = std::min(first, i);
          }
        }
    if (first < list.size()) report_overlap(c, list, first, j);
    cells[CellGrid::key(cj[0], cj[1], cj[2])].push_back(j);
  }
}

}  // namespace

// Signed distance from x to the wall surface, positive on the particle side.

namespace {

void check_wall_clearance(const SceneSource& c, const std::vector<ParticleEntry>& list,
                          const std::vector<WallEntry>& walls) {
  for (std::size_t i = 0; i < list.size(); ++i)
    for (std::size_t w = 0; w < walls.size(); ++w) {
      const double d = wall_gap(walls[w], list[i].position_m);
      const double a = list[i].radius_m;
      const std::string wall = "walls[" + std::to_string(w) + "]";
      if (d < 0.0)
        throw_input(c, entry(i),
                    "lies behind " + wall + " (signed distance " + shortest(d) +
                        " m from the wall, radius " + shortest(a) + " m)");
      if (d < a)
        throw_input(c, entry(i),
                    "overlaps " + wall + " by " + shortest(a - d) + " m (distance " + shortest(d) +
                        " m from the wall, radius " + shortest(a) + " m)");
    }
}

void check_particles_kind(const SceneSource& c, const Table& root, Scene& s) {
  const auto& list = s.particles.list;
  if (!s.particles.file.empty()) {
    if (!list.empty())
      throw_input(c, "particles.file, particles.list",
                  "give the particles either as a list or as a file, not both");
    return;  // read and checked with the file (app/packing_import.cpp)
  }
  if (list.empty())
    throw_input(c, "particles.list",
                "kind \"particles\" needs at least one particle ([[particles.list]] or "
                "particles.file)");
  if (!has_key(root, "particles", "radius_mean")) {
    double excess = 0.0;  // about the first radius, so equal radii give that radius exactly
    for (const auto& p : list) excess += p.radius_m - list[0].radius_m;
    s.particles.radius_mean_m = list[0].radius_m + excess / static_cast<double>(list.size());
  }
  check_overlaps(c, list);
  check_wall_clearance(c, list, s.walls);
}

void check_split_bottom(const SceneSource& c, Scene& s) {
  const Vec3 g = s.gravity_m_s2;
  if ((g.x != 0.0 || g.y != 0.0) && s.geometry.sector_degrees < 360.0)
    throw_input(c, "gravity.g",
                shortest(g) + " has a horizontal part, which a periodic wedge of " +
                    shortest(s.geometry.sector_degrees) +
                    " degrees cannot hold: its images are rotations about z, under which "
                    "sideways gravity is not the same (a particle through the seam would fall "
                    "another way); give the magnitude along -z, or geometry.sector_degrees = "
                    "360 (the whole ring, whose toroidal averages then mix directions)");
  const double ratio = s.geometry.fill_height_m / s.geometry.r_split_m;
  if (ratio >= 0.5)
    s.warnings.push_back(
        c.file + ": geometry.fill_height: fill_height / r_split = " + shortest(ratio) +
        " >= 0.5; the shear band may reach the inner cylinder (keep it below 0.5)");
}

// The contact law needs a real (underdamped) contact time for a pair of mean particles.
void check_mean_pair(const SceneSource& c, const Scene& s) {
  const double a = s.particles.radius_mean_m;
  const double m_r = 0.5 * sphere_mass(a, s.material.density_kg_m3);
  const double k = s.material.stiffness_N_m;
  const double eta = damping_from_restitution(k, s.material.restitution, m_r);
  const double t_c = contact_time(k, eta, m_r);
  if (!(t_c > 0.0) || !std::isfinite(t_c))
    throw_input(c, "material.restitution, material.stiffness",
                "a pair of mean particles (radius " + shortest(a) + " m, reduced mass " +
                    shortest(m_r) + " kg) has no real contact time (overdamped: k_n = " +
                    shortest(k) + " N/m, eta_n = " + shortest(eta) + " kg/s)");
}

void validate(const SceneSource& c, const Table& root, Scene& s) {
  if (s.kind == SceneKind::particles)
    check_particles_kind(c, root, s);
  else
    check_split_bottom(c, s);
  check_mean_pair(c, s);
  const double bin = 4.0 * s.particles.radius_mean_m;  // about two mean diameters (SPEC 4)
  if (s.averaging.enabled && s.averaging.dr_m == 0.0) s.averaging.dr_m = bin;
  if (s.averaging.enabled && s.averaging.dz_m == 0.0) s.averaging.dz_m = bin;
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

// ---------------------------------------------------------------- the scene as run

std::string emit_value(const Value& v) {
  if (v.is_floating()) {
    std::string t = shortest(v.as_floating());
    if (t.find_first_of(".en") == std::string::npos) t += ".0";  // keep it a float
    return t;
  }
  if (v.is_array()) {
    std::string out = "[";
    for (const auto& e : v.as_array()) out += (out.size() > 1 ? ", " : "") + emit_value(e);
    return out + "]";
  }
  return toml::format(v);  // integer, boolean, string (escaped), date/time
}

void emit_keys(std::ostringstream& os, const Table& t, const std::vector<std::string_view>& keys) {
  for (const auto k : keys) {
    const auto it = t.find(std::string(k));
    if (it == t.end() || (k == "list" && !it->second.as_array().empty())) continue;
    os << k << " = " << emit_value(it->second) << '\n';
  }
}

void emit_entries(std::ostringstream& os, const Value& v, std::string_view header,
                  const std::vector<std::string_view>& keys) {
  for (const auto& e : v.as_array()) {
    os << "\n[[" << header << "]]\n";
    emit_keys(os, e.as_table(), keys);
  }
}

std::string emit_scene(const SceneSource& c, const Table& root,
                       const std::vector<std::string>& overrides) {
  std::ostringstream os;
  os << "# Scene as run: " << c.file << " with overrides:\n";
  for (std::string o : overrides) {
    std::replace(o.begin(), o.end(), '\n', ' ');
    os << "#   --set " << o << '\n';
  }
  for (const SectionSpec& s : scene_schema()) {
    const auto it = root.find(std::string(s.name));
    if (!top_level(s) || it == root.end()) continue;
    if (s.tables) {
      emit_entries(os, it->second, s.name, key_names(s));
      continue;
    }
    os << "\n[" << s.name << "]\n";
    emit_keys(os, it->second.as_table(), key_names(s));
    if (const auto l = it->second.as_table().find("list"); l != it->second.as_table().end())
      emit_entries(os, l->second, "particles.list", list_keys());
  }
  return os.str();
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
  validate(c, root, s);
  s.source_text = overrides.empty() ? toml_text : emit_scene(c, root, overrides);
  return s;
}

Scene read_scene_file(const std::string& path, const std::vector<std::string>& overrides) {
  return parse_scene(read_text(path), path, overrides);
}

}  // namespace sbdem
