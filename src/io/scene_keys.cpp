// The scene schema as JSON (see the header): walks the table of scene/schema.hpp as the
// markdown page does; a default given as TOML text is read back with toml11 so that numbers,
// booleans, strings and 3-vectors arrive as JSON values.
#include "sbdem/io/scene_keys.hpp"

#include <cmath>
#include <limits>
#include <sstream>
#include <toml.hpp>

#include "sbdem/scene/schema.hpp"

namespace sbdem {

namespace {

Json json_of_toml(const toml::value& v) {
  if (v.is_boolean()) return v.as_boolean();
  if (v.is_integer()) return v.as_integer();
  if (v.is_floating()) return v.as_floating();
  if (v.is_string()) return v.as_string().str;
  if (v.is_array()) {
    Json a = Json::array();
    for (const toml::value& e : v.as_array()) a.push_back(json_of_toml(e));
    return a;
  }
  return nullptr;
}

// The default as a JSON value: null when the key is required, not set in a default scene, or
// its default is given in words.
Json default_json(const SectionSpec& sec, const KeySpec& k) {
  if (!k.default_note.empty() || k.required) return nullptr;
  const std::optional<std::string> text = default_value(sec, k);
  if (!text) return nullptr;
  std::istringstream is("v = " + *text);
  try {
    const toml::value doc = toml::parse(is, "default");
    return json_of_toml(toml::find(doc, "v"));
  } catch (const std::exception&) {
    return *text;  // not TOML on its own (an array of tables): the text
  }
}

Json bound(double x) {
  return std::isfinite(x) ? Json(x) : Json(nullptr);
}

const char* sign_text(Range::Sign s) {
  return s == Range::Sign::positive ? "positive"
                                    : (s == Range::Sign::non_negative ? "non_negative" : "any");
}

Json key_json(const SectionSpec& sec, const KeySpec& k) {
  Json j;
  j["key"] = std::string(sec.name) + "." + std::string(k.name);
  j["section"] = std::string(sec.name);
  j["name"] = std::string(k.name);
  j["type"] = k.type == KeyType::choice ? "choice" : type_text(k.type);
  j["kinds"] = kinds_text(k.kinds == KindUse::both ? sec.kinds : k.kinds);
  j["unit"] = std::string(k.unit);
  j["default"] = default_json(sec, k);
  j["default_text"] = default_text(sec, k);
  j["required"] = k.required;
  j["allowed"] = allowed_text(k);
  if (k.type == KeyType::number || k.type == KeyType::integer ||
      k.type == KeyType::number_or_vector3)
    j["range"] = {{"sign", sign_text(k.range.sign)},
                  {"lo", bound(k.range.lo)},
                  {"hi", bound(k.range.hi)},
                  {"lo_open", k.range.lo_open},
                  {"hi_open", k.range.hi_open}};
  if (k.type == KeyType::choice) {
    Json c = Json::array();
    for (const char* name : k.bind.choices) c.push_back(name);
    j["choices"] = c;
  }
  if (!k.bind.when.empty()) j["variant"] = std::string(k.bind.when);
  j["description"] = std::string(k.meaning);
  j["on_restart"] = on_restart_text(k.on_restart);
  j["settable"] = k.type != KeyType::tables && !sec.tables;
  return j;
}

}  // namespace

Json scene_keys_json() {
  Json doc;
  doc["format"] = "sbdem-keys";
  doc["version"] = 1;
  doc["sbdem"] = SBDEM_VERSION;
  Json sections = Json::array(), keys = Json::array();
  for (const SectionSpec& sec : scene_schema()) {
    sections.push_back({{"name", std::string(sec.name)},
                        {"tables", sec.tables},
                        {"kinds", kinds_text(sec.kinds)},
                        {"optional", static_cast<bool>(sec.present)},
                        {"description", std::string(sec.meaning)}});
    for (const KeySpec& k : sec.keys) keys.push_back(key_json(sec, k));
  }
  doc["sections"] = sections;
  doc["keys"] = keys;
  return doc;
}

}  // namespace sbdem
