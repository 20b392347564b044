// JSON text generation: a recursive walk over the value tree. Numbers go through
// std::to_chars (locale independent); a double is printed with 17 significant digits, which
// always reads back to the same bits. The atomic file write uses POSIX fsync + rename.
#include "sbdem/io/json.hpp"

#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <system_error>

namespace sbdem {

namespace {

const char* kind_name(JsonValue::Kind k) {
  switch (k) {
    case JsonValue::Kind::null:
      return "null";
    case JsonValue::Kind::boolean:
      return "bool";
    case JsonValue::Kind::integer:
      return "integer";
    case JsonValue::Kind::number:
      return "number";
    case JsonValue::Kind::string:
      return "string";
    case JsonValue::Kind::array:
      return "array";
    case JsonValue::Kind::object:
      return "object";
  }
  return "unknown";
}

[[noreturn]] void wrong_kind(const char* wanted, JsonValue::Kind found) {
  throw std::logic_error(std::string("JsonValue: expected ") + wanted + ", found " +
                         kind_name(found));
}

bool is_scalar(const JsonValue& v) {
  return v.kind() != JsonValue::Kind::array && v.kind() != JsonValue::Kind::object;
}

void newline(std::string& out, int indent, int depth) {
  if (indent <= 0) return;
  out += '\n';
  out.append(static_cast<std::size_t>(indent) * static_cast<std::size_t>(depth), ' ');
}

}  // namespace

std::string json_quote(std::string_view s) {
  std::string out = "\"";
  for (const char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\b':
        out += "\\b";
        break;
      case '\f':
        out += "\\f";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
          out += buf;
        } else {
          out += c;
        }
    }
  }
  out += '"';
  return out;
}

std::string json_number(double d) {
  if (!std::isfinite(d)) return "null";
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, d, std::chars_format::general, 17);
  std::string s(buf, r.ptr);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";  // keep it a float
  return s;
}

JsonValue JsonValue::array() {
  JsonValue v;
  v.kind_ = Kind::array;
  return v;
}

JsonValue JsonValue::object() {
  JsonValue v;
  v.kind_ = Kind::object;
  return v;
}

void JsonValue::become(Kind k, const char* what) {
  if (kind_ == Kind::null) kind_ = k;
  if (kind_ != k) wrong_kind(what, kind_);
}

JsonValue& JsonValue::push_back(JsonValue v) {
  become(Kind::array, "array");
  elements_.push_back(std::move(v));
  return elements_.back();
}

JsonValue& JsonValue::set(std::string key, JsonValue v) {
  (*this)[key] = std::move(v);
  return *this;
}

JsonValue& JsonValue::operator[](const std::string& key) {
  become(Kind::object, "object");
  for (std::size_t i = 0; i < keys_.size(); ++i)
    if (keys_[i] == key) return elements_[i];
  keys_.push_back(key);
  elements_.emplace_back();
  return elements_.back();
}

const JsonValue* JsonValue::find(std::string_view key) const {
  if (kind_ != Kind::object) return nullptr;
  for (std::size_t i = 0; i < keys_.size(); ++i)
    if (keys_[i] == key) return &elements_[i];
  return nullptr;
}

const JsonValue& JsonValue::at(std::size_t i) const {
  if (kind_ != Kind::array && kind_ != Kind::object) wrong_kind("array or object", kind_);
  if (i >= elements_.size()) throw std::out_of_range("JsonValue::at: index past the end");
  return elements_[i];
}

const std::string& JsonValue::key(std::size_t i) const {
  if (kind_ != Kind::object) wrong_kind("object", kind_);
  if (i >= keys_.size()) throw std::out_of_range("JsonValue::key: index past the end");
  return keys_[i];
}

bool JsonValue::as_bool() const {
  if (kind_ != Kind::boolean) wrong_kind("bool", kind_);
  return bool_;
}

std::int64_t JsonValue::as_int() const {
  if (kind_ != Kind::integer) wrong_kind("integer", kind_);
  return int_;
}

double JsonValue::as_double() const {
  if (kind_ == Kind::integer) return static_cast<double>(int_);
  if (kind_ != Kind::number) wrong_kind("number", kind_);
  return number_;
}

const std::string& JsonValue::as_string() const {
  if (kind_ != Kind::string) wrong_kind("string", kind_);
  return string_;
}

std::string JsonValue::dump(int indent) const {
  std::string out;
  dump_to(out, indent, 0);
  return out;
}

void JsonValue::dump_to(std::string& out, int indent, int depth) const {
  switch (kind_) {
    case Kind::null:
      out += "null";
      break;
    case Kind::boolean:
      out += bool_ ? "true" : "false";
      break;
    case Kind::integer:
      out += std::to_string(int_);
      break;
    case Kind::number:
      out += json_number(number_);
      break;
    case Kind::string:
      out += json_quote(string_);
      break;
    case Kind::array:
    case Kind::object:
      dump_container(out, indent, depth);
      break;
  }
}

// Objects and arrays of containers: one element per line. Arrays of scalars: one line.
void JsonValue::dump_container(std::string& out, int indent, int depth) const {
  const bool is_object = kind_ == Kind::object;
  out += is_object ? '{' : '[';
  bool one_line = !is_object;
  for (const JsonValue& e : elements_) one_line = one_line && is_scalar(e);
  for (std::size_t i = 0; i < elements_.size(); ++i) {
    if (i > 0) out += (one_line && indent > 0) ? ", " : ",";
    if (!one_line) newline(out, indent, depth + 1);
    if (is_object) out += json_quote(keys_[i]) + (indent > 0 ? ": " : ":");
    elements_[i].dump_to(out, indent, depth + 1);
  }
  if (!one_line && !elements_.empty()) newline(out, indent, depth);
  out += is_object ? '}' : ']';
}

void write_text_file_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  auto fail = [&](const char* what) {
    const int err = errno;
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot write " + path + ": " + what + " " + tmp + ": " +
                             std::strerror(err));
  };
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) fail("cannot create");
  const bool written = std::fwrite(text.data(), 1, text.size(), f) == text.size() &&
                       std::fflush(f) == 0 && ::fsync(::fileno(f)) == 0;
  if (!written) {
    const int err = errno;
    std::fclose(f);
    errno = err;
    fail("cannot write to");
  }
  if (std::fclose(f) != 0) fail("cannot close");
  if (std::rename(tmp.c_str(), path.c_str()) != 0) fail("cannot rename");
}

void write_json_file(const std::string& path, const JsonValue& value, int indent) {
  write_text_file_atomic(path, value.dump(indent) + "\n");
}

}  // namespace sbdem
