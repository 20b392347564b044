// The schema as text (see the header): a key's allowed values in words and the refusal of a
// value outside them; the markdown page (sbdem keys), which walks the table with a default
// Scene of each kind for the defaults; the scene as run, which walks it with the scene
// itself. Numbers are written in shortest round-trip form, so the scene as run reads back to
// the same bits.
#include <sstream>
#include <toml.hpp>

#include "binding.hpp"
#include "sbdem/core/text.hpp"
#include "sbdem/scene/schema.hpp"

namespace sbdem {

namespace binding {

std::string number_text(double v) {
  return toml_float(v);
}
std::string vector_text(Vec3 v) {
  return "[" + toml_float(v.x) + ", " + toml_float(v.y) + ", " + toml_float(v.z) + "]";
}
std::string string_text(const std::string& s) {
  return toml::format(toml::value(s));
}

}  // namespace binding

// ---------------------------------------------------------------- allowed values

namespace {

using K = KeyType;
using Sign = Range::Sign;

bool has_interval(const Range& r) {
  return r.lo > -std::numeric_limits<double>::infinity() ||
         r.hi < std::numeric_limits<double>::infinity();
}

// "in (0, 1]", ">= 1", "<= 5".
std::string interval_text(const Range& r) {
  const bool lo = r.lo > -std::numeric_limits<double>::infinity();
  const bool hi = r.hi < std::numeric_limits<double>::infinity();
  if (lo && hi)
    return std::string("in ") + (r.lo_open ? "(" : "[") + shortest(r.lo) + ", " + shortest(r.hi) +
           (r.hi_open ? ")" : "]");
  if (lo) return (r.lo_open ? "> " : ">= ") + shortest(r.lo);
  return (r.hi_open ? "< " : "<= ") + shortest(r.hi);
}

bool inside(const Range& r, double x) {
  if (r.sign == Sign::positive && !(x > 0.0)) return false;
  if (r.sign == Sign::non_negative && !(x >= 0.0)) return false;
  return (r.lo_open ? x > r.lo : x >= r.lo) && (r.hi_open ? x < r.hi : x <= r.hi);
}

std::string quoted_list(const std::vector<const char*>& names, const char* last_joint) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i > 0) out += i + 1 == names.size() ? last_joint : ", ";
    out += std::string("\"") + names[i] + "\"";
  }
  return out;
}

std::string range_problem(const Range& r, double x, const std::string& got) {
  std::string why;
  if (r.sign == Sign::positive && !(x > 0.0))
    why = "must be positive";
  else if (r.sign == Sign::non_negative && !(x >= 0.0))
    why = "must be >= 0";
  else if (!inside(r, x))
    why = "must be " + interval_text(r);
  else
    return "";
  why += " (got " + got + ")";
  return r.hint.empty() ? why : why + " " + std::string(r.hint);
}

}  // namespace

std::string value_problem(const SectionSpec& sec, const KeySpec& k, const KeyValue& v) {
  if (const auto* x = std::get_if<double>(&v)) return range_problem(k.range, *x, shortest(*x));
  if (const auto* n = std::get_if<std::int64_t>(&v))
    return range_problem(k.range, static_cast<double>(*n), std::to_string(*n));
  const auto* s = std::get_if<std::string>(&v);
  if (k.type != K::choice || s == nullptr) return "";
  for (const char* c : k.bind.choices)
    if (*s == c) return "";
  const std::string noun = sec.entry_noun.empty() ? "" : std::string(sec.entry_noun) + " ";
  return "unknown " + noun + std::string(k.name) + " \"" + *s + "\": must be " +
         quoted_list(k.bind.choices, " or ");
}

std::string allowed_text(const KeySpec& k) {
  if (k.type == K::choice) return quoted_list(k.bind.choices, ", ");
  if (has_interval(k.range)) {
    const std::string t = interval_text(k.range);
    return t.rfind("in ", 0) == 0 ? t.substr(3) : t;
  }
  if (k.range.sign == Sign::positive) return "> 0";
  if (k.range.sign == Sign::non_negative) return ">= 0";
  return "";
}

std::string expected_text(const KeySpec& k) {
  const bool positive = k.range.sign == Sign::positive;
  switch (k.type) {
    case K::boolean:
      return "a boolean";
    case K::integer:
      return positive ? "a positive integer" : "an integer";
    case K::number:
      return positive ? "a positive number" : "a number";
    case K::string:
      return "a string";
    case K::choice:
      return quoted_list(k.bind.choices, " or ");
    case K::vector3:
      return "an array of 3 numbers";
    case K::number_or_vector3:
      return "a number or an array of 3 numbers";
    case K::tables:
      return "an array of tables";
  }
  return "";
}

// ---------------------------------------------------------------- the markdown page

using U = KindUse;

const char* type_text(KeyType t) {
  switch (t) {
    case K::boolean:
      return "boolean";
    case K::integer:
      return "integer";
    case K::number:
      return "number";
    case K::string:
    case K::choice:
      return "string";
    case K::vector3:
      return "3 numbers";
    case K::number_or_vector3:
      return "number or 3 numbers";
    case K::tables:
      return "array of tables";
  }
  return "";
}

const char* kinds_text(KindUse k) {
  return k == U::both ? "both" : (k == U::split_bottom ? "split_bottom" : "particles");
}

const char* on_restart_text(OnRestart r) {
  switch (r) {
    case OnRestart::same_run:
      return "same_run";
    case OnRestart::same_cell:
      return "same_cell";
    case OnRestart::grid:
      return "grid";
    case OnRestart::may_change:
      return "may_change";
    case OnRestart::free:
      return "free";
  }
  return "";
}

namespace {

// A default Scene of the kind that uses the key (split_bottom for keys of both kinds), with
// one default entry in each array of tables, of the key's variant, so entry keys have
// something to read.
Scene default_scene(const SectionSpec& sec, const KeySpec& k) {
  Scene s;
  s.kind = k.kinds == U::particles ? SceneKind::particles : SceneKind::split_bottom;
  s.walls.resize(1);
  s.particles.list.resize(1);
  if (k.bind.when.empty()) return s;
  for (const KeySpec& selector : sec.keys)  // the choice whose spellings name the variants
    for (const char* c : selector.bind.choices)
      if (k.bind.when == c) selector.bind.set(s, 0, KeyValue(std::string(c)));
  return s;
}

}  // namespace

std::optional<std::string> default_value(const SectionSpec& sec, const KeySpec& k) {
  return k.value(default_scene(sec, k), 0);
}

std::string default_text(const SectionSpec& sec, const KeySpec& k) {
  if (!k.default_note.empty()) return std::string(k.default_note);
  if (k.required) return "required";
  const std::optional<std::string> v = default_value(sec, k);
  return v ? *v : "not set";
}

namespace {

std::string cell(std::string_view text) {
  std::string out(text);
  for (char& ch : out)
    if (ch == '|') ch = '/';
  return out;
}

void markdown_section(std::ostringstream& md, const SectionSpec& sec) {
  md << "\n## " << (sec.tables ? "[[" : "[") << sec.name << (sec.tables ? "]]" : "]") << "\n\n"
     << sec.meaning << " Used by: " << kinds_text(sec.kinds) << ".\n\n"
     << "| key | type | kinds | unit | default | meaning | allowed |\n"
     << "| --- | --- | --- | --- | --- | --- | --- |\n";
  for (const KeySpec& k : sec.keys)
    md << "| `" << k.name << "` | " << type_text(k.type) << " | " << kinds_text(k.kinds) << " | "
       << k.unit << " | " << cell(default_text(sec, k)) << " | " << cell(k.meaning) << " | "
       << cell(allowed_text(k)) << " |\n";
}

}  // namespace

std::string scene_keys_markdown() {
  std::ostringstream md;
  md << "# Scene keys\n\n"
     << "Generated by `sbdem keys` from the schema in `src/scene/schema.cpp` (do not edit "
        "by hand; `tests/scripts/first_day.sh` checks that this page is current).\n\n"
     << "A scene file is TOML. Units are SI. A section or key not listed here is an error "
        "(the message suggests the closest name), and so is a key of the other scene kind, "
        "and a value outside the key's allowed values. "
        "`sbdem run|check|info SCENE --set section.key=value` overrides any key below except "
        "the arrays of tables. `sbdem check SCENE` validates a scene, `sbdem info SCENE` "
        "prints what it derives (time step, time scales, particle count, cost); the scene as "
        "run, every key with its value, is kept in checkpoint.h5 and prepared.h5 "
        "(/run/scene). `sbdem keys --json` prints the same table as JSON for tools (key, "
        "type, kinds, unit, default, allowed values, description, restart rule).\n";
  for (const SectionSpec& sec : scene_schema()) markdown_section(md, sec);
  return md.str();
}

// ---------------------------------------------------------------- the scene as run

namespace {

void toml_keys(std::ostringstream& os, const SectionSpec& sec, const Scene& s, std::size_t entry) {
  for (const KeySpec& k : sec.keys) {
    if (k.type == K::tables || !kind_uses(k.kinds, s.kind)) continue;
    const std::optional<std::string> v = k.value(s, entry);
    if (v)
      os << k.name << " = " << *v << '\n';
    else if (!sec.tables)
      os << "# " << k.name << ": "
         << (k.default_note.rfind("not set", 0) == 0
                 ? std::string(k.default_note)
                 : "not set" + (k.default_note.empty() ? std::string()
                                                       : " (" + std::string(k.default_note) + ")"))
         << '\n';
  }
}

void toml_section(std::ostringstream& os, const SectionSpec& sec, const Scene& s) {
  if (!section_present(sec, s)) {
    os << "\n# [" << sec.name << "] not given: no fields are averaged\n";
    return;
  }
  if (!sec.tables) {
    os << "\n[" << sec.name << "]\n";
    toml_keys(os, sec, s, 0);
    return;
  }
  for (std::size_t i = 0; i < section_entries(sec, s); ++i) {
    os << "\n[[" << sec.name << "]]\n";
    toml_keys(os, sec, s, i);
  }
}

}  // namespace

std::string scene_as_run_toml(const Scene& s) {
  std::ostringstream os;
  os << "# The scene as run (sbdem " << SBDEM_VERSION << "): every key with its value, "
     << "defaults expanded.\n# Read from " << s.source_path
     << (s.overrides.empty() ? " without overrides" : " with:") << '\n';
  for (std::string o : s.overrides) {
    for (char& ch : o)
      if (ch == '\n') ch = ' ';
    os << "#   --set " << o << '\n';
  }
  for (const SectionSpec& sec : scene_schema())
    if (kind_uses(sec.kinds, s.kind)) toml_section(os, sec, s);
  return os.str();
}

}  // namespace sbdem
