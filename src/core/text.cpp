// Shortest round-trip text of a double: std::to_chars without a precision (locale
// independent; it picks the shorter of fixed and scientific notation).
#include "sbdem/core/text.hpp"

#include <array>
#include <charconv>

namespace sbdem {

std::string shortest(double v) {
  std::array<char, 32> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return std::string(buf.data(), r.ptr);
}

std::string toml_float(double v) {
  std::string t = shortest(v);
  if (t.find_first_of(".en") == std::string::npos) t += ".0";  // keep it a float
  return t;
}

std::string shortest(Vec3 v) {
  return "[" + shortest(v.x) + ", " + shortest(v.y) + ", " + shortest(v.z) + "]";
}

std::string printable(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '\n' || c == '\t' || (c >= 0x20 && c != 0x7f))
      out += ch;
    else
      out += fmt::format("\\x{:02x}", c);
  }
  return out;
}

}  // namespace sbdem
