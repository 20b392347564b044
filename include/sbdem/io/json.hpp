// A small ordered JSON builder for run.json (no external library). A JsonValue is a tagged
// value: null, bool, int64, double, string, array or object; objects keep insertion order so
// the file reads in the order the program wrote it. dump() writes doubles with 17 significant
// digits (an exact round trip; integral doubles keep a ".0" so they stay floats) and writes
// NaN and infinities as null, since JSON has no spelling for them. write_json_file() writes
// to PATH.tmp, syncs it and renames it onto PATH, so a reader never sees half a file.
#pragma once
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace sbdem {

// Integers other than bool (which has its own constructor).
template <class T>
concept JsonInteger = std::integral<T> && !std::same_as<T, bool>;

class JsonValue {
 public:
  enum class Kind { null, boolean, integer, number, string, array, object };

  JsonValue() = default;
  JsonValue(std::nullptr_t) {}
  JsonValue(bool b) : kind_(Kind::boolean), bool_(b) {}
  template <JsonInteger T>
  JsonValue(T v) : kind_(Kind::integer), int_(checked_int64(v)) {}
  template <std::floating_point T>
  JsonValue(T v) : kind_(Kind::number), number_(static_cast<double>(v)) {}
  JsonValue(const char* s) : kind_(Kind::string), string_(s) {}
  JsonValue(const void*) = delete;  // not a bool: a pointer other than a string is a mistake
  JsonValue(std::string s) : kind_(Kind::string), string_(std::move(s)) {}
  JsonValue(std::string_view s) : kind_(Kind::string), string_(s) {}

  static JsonValue array();
  static JsonValue object();
  // An array holding one JsonValue per element of a container (vector, array, ...).
  template <class Container>
  static JsonValue array_of(const Container& c) {
    JsonValue a = array();
    for (const auto& x : c) a.push_back(JsonValue(x));
    return a;
  }

  Kind kind() const { return kind_; }
  bool is_null() const { return kind_ == Kind::null; }

  // Arrays (a null value becomes an empty array first). Returns the appended element.
  JsonValue& push_back(JsonValue v);
  // Objects (a null value becomes an empty object first). set() replaces an existing key in
  // place, else appends; it returns *this for chaining. operator[] inserts null if missing.
  JsonValue& set(std::string key, JsonValue v);
  JsonValue& operator[](const std::string& key);
  const JsonValue* find(std::string_view key) const;  // nullptr if absent or not an object

  // Elements of an array or object, in order; key(i) only for objects.
  std::size_t size() const { return elements_.size(); }
  const JsonValue& at(std::size_t i) const;
  const std::string& key(std::size_t i) const;

  // Typed reads; each throws std::logic_error naming the kind it found when the kind differs.
  bool as_bool() const;
  std::int64_t as_int() const;
  double as_double() const;  // also accepts an integer
  const std::string& as_string() const;

  // indent > 0: pretty, nested levels indented by that many spaces, arrays of scalars kept on
  // one line; indent <= 0: compact, no whitespace.
  std::string dump(int indent = 2) const;

 private:
  template <std::integral T>
  static std::int64_t checked_int64(T v) {
    if constexpr (std::unsigned_integral<T> && sizeof(T) >= sizeof(std::int64_t)) {
      if (v > static_cast<T>(std::numeric_limits<std::int64_t>::max()))
        throw std::out_of_range("JsonValue: unsigned integer does not fit in int64");
    }
    return static_cast<std::int64_t>(v);
  }
  void become(Kind k, const char* what);
  void dump_to(std::string& out, int indent, int depth) const;
  void dump_container(std::string& out, int indent, int depth) const;

  Kind kind_ = Kind::null;
  bool bool_ = false;
  std::int64_t int_ = 0;
  double number_ = 0.0;
  std::string string_;
  std::vector<JsonValue> elements_;  // array elements, or object values
  std::vector<std::string> keys_;    // object keys, keys_[i] names elements_[i]
};

// The JSON text of a string, quotes included: ", \ and control characters escaped; other
// bytes (UTF-8) pass through unchanged.
std::string json_quote(std::string_view s);
// The JSON text of a double: 17 significant digits, "null" for NaN and infinities.
std::string json_number(double d);

// Writes text to path + ".tmp", flushes it to disk and renames it onto path (atomic on POSIX
// file systems). Throws std::runtime_error naming the file and the system error.
void write_text_file_atomic(const std::string& path, const std::string& text);
// write_text_file_atomic(path, value.dump(indent) + "\n").
void write_json_file(const std::string& path, const JsonValue& value, int indent = 2);

}  // namespace sbdem
