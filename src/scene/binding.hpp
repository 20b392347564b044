// Bindings of schema keys to members of Scene (private to src/scene/): from a member pointer
// (or an accessor of an entry of an array of tables) one Binding knows the key's type, how a
// read value is stored and how the member is written as TOML text. The member's type decides:
//   double, optional<double>            number   (unset optional: not set)
//   int64_t, optional<int64_t>, uint64_t integer
//   bool                                boolean
//   std::string                         string   ("": not set)
//   Vec3                                vector3
//   an enum with spellings()            choice   (its spellings are the allowed values)
// Numbers are written in shortest round-trip form, so the scene as run reads back to the same
// bits.
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>

#include "sbdem/scene/schema.hpp"

namespace sbdem::binding {

// TOML text of values (src/scene/schema_text.cpp).
std::string number_text(double v);
std::string vector_text(Vec3 v);
std::string string_text(const std::string& s);

template <class T>
struct Optional : std::false_type {};
template <class T>
struct Optional<std::optional<T>> : std::true_type {};

template <class T>
constexpr KeyType key_type() {
  if constexpr (Optional<T>::value) {
    return key_type<typename T::value_type>();
  } else if constexpr (std::is_same_v<T, bool>) {
    return KeyType::boolean;
  } else if constexpr (std::is_enum_v<T>) {
    return KeyType::choice;
  } else if constexpr (std::is_integral_v<T>) {
    return KeyType::integer;
  } else if constexpr (std::is_same_v<T, double>) {
    return KeyType::number;
  } else if constexpr (std::is_same_v<T, std::string>) {
    return KeyType::string;
  } else {
    static_assert(std::is_same_v<T, Vec3>,
                  "a scene key is a number, integer, boolean, string, "
                  "enum or 3-vector");
    return KeyType::vector3;
  }
}

// Stores a read value (of the key's type, checked) into the member.
template <class T>
void assign(T& out, const KeyValue& v) {
  if constexpr (Optional<T>::value) {
    typename T::value_type x{};
    assign(x, v);
    out = x;
  } else if constexpr (std::is_same_v<T, bool>) {
    out = std::get<bool>(v);
  } else if constexpr (std::is_enum_v<T>) {
    out = *enum_from<T>(std::get<std::string>(v));
  } else if constexpr (std::is_integral_v<T>) {
    out = static_cast<T>(std::get<std::int64_t>(v));
  } else if constexpr (std::is_same_v<T, double>) {
    out = std::get<double>(v);
  } else {
    out = std::get<T>(v);
  }
}

// The member as TOML text; nullopt when it is not set.
template <class T>
std::optional<std::string> text_of(const T& v) {
  if constexpr (Optional<T>::value) {
    return v ? text_of(*v) : std::nullopt;
  } else if constexpr (std::is_same_v<T, bool>) {
    return v ? "true" : "false";
  } else if constexpr (std::is_enum_v<T>) {
    return string_text(enum_name(v));
  } else if constexpr (std::is_integral_v<T>) {
    return std::to_string(static_cast<std::int64_t>(v));
  } else if constexpr (std::is_same_v<T, double>) {
    return number_text(v);
  } else if constexpr (std::is_same_v<T, std::string>) {
    return v.empty() ? std::nullopt : std::optional<std::string>(string_text(v));
  } else {
    return vector_text(v);
  }
}

template <class E>
std::vector<const char*> choices_of() {
  std::vector<const char*> out;
  for (const auto& [value, name] : spellings(E{})) out.push_back(name);
  return out;
}

// A binding from an accessor ref(scene, entry) -> the member (called with a Scene& and a
// const Scene&).
template <class Ref>
Binding bind(Ref ref) {
  using T = std::remove_cvref_t<decltype(ref(std::declval<Scene&>(), std::size_t{0}))>;
  Binding b;
  b.type = key_type<T>();
  if constexpr (std::is_enum_v<T>) b.choices = choices_of<T>();
  b.set = [ref](Scene& s, std::size_t i, const KeyValue& v) { assign(ref(s, i), v); };
  b.get = [ref](const Scene& s, std::size_t i) { return text_of(ref(s, i)); };
  return b;
}

// Scene::m (scene.kind, scene.seed).
template <class T>
Binding at(T Scene::*m) {
  return bind([m](auto& s, std::size_t) -> auto& { return s.*m; });
}

// (Scene::sec).m: a key of a section (material.density).
template <class Sec, class T>
Binding at(Sec Scene::*sec, T Sec::*m) {
  return bind([ sec, m ](auto& s, std::size_t) -> auto& { return (s.*sec).*m; });
}

// A key of every particles.list entry.
template <class T>
Binding listed(T ParticleEntry::*m) {
  return bind([m](auto& s, std::size_t i) -> auto& { return s.particles.list[i].*m; });
}

// A key of every [[walls]] entry, or of the walls of one kind only.
template <class T>
Binding wall(T WallEntry::*m) {
  return bind([m](auto& s, std::size_t i) -> auto& { return s.walls[i].*m; });
}
template <class T>
Binding wall(WallEntry::Kind only, T WallEntry::*m) {
  Binding b = wall(m);
  b.when = enum_name(only);
  b.get = [only, get = b.get](const Scene& s, std::size_t i) -> std::optional<std::string> {
    return s.walls[i].kind == only ? get(s, i) : std::nullopt;
  };
  return b;
}

}  // namespace sbdem::binding
