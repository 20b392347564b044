// Numbers as text, written once: every message, file and scene echo goes through these.
//   shortest(v)  the shortest decimal text that reads back to the same double (std::to_chars),
//                e.g. 0.1, 1e-05, 2000: equal text is equal bits (the scene as run, restart
//                comparisons, XDMF times);
//   toml_float   the same, always a TOML float (a '.' or an exponent: 2000.0);
//   g6(v)        6 significant digits, as %g prints them (messages);
//   count_of     "1 rank", "3 ranks": a count with its noun in the right number;
//   printable    text from a file made fit for a terminal: control bytes as \xNN;
// other message formatting is fmt::format (libfmt), included here.
#pragma once
#include <fmt/format.h>

#include <string>

#include "sbdem/core/vec3.hpp"

namespace sbdem {

std::string shortest(double v);
std::string toml_float(double v);
// "[x, y, z]" of shortest().
std::string shortest(Vec3 v);
inline std::string g6(double v) {
  return fmt::format("{:g}", v);
}
inline std::string count_of(long long n, const std::string& noun) {
  return std::to_string(n) + " " + noun + (n == 1 ? "" : "s");
}
std::string printable(const std::string& text);

}  // namespace sbdem
