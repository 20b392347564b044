// Phase names (see the header).
#include "sbdem/protocol/phase.hpp"

#include <array>
#include <utility>

namespace sbdem {

namespace {
constexpr std::array<std::pair<Phase, const char*>, 6> kNames{{{Phase::run, "run"},
                                                               {Phase::settle, "settle"},
                                                               {Phase::resettle, "resettle"},
                                                               {Phase::prepared, "prepared"},
                                                               {Phase::shear, "shear"},
                                                               {Phase::done, "done"}}};
}  // namespace

const char* phase_name(Phase phase) {
  for (const auto& [p, name] : kNames)
    if (p == phase) return name;
  return "?";
}

std::optional<Phase> phase_from_name(std::string_view name) {
  for (const auto& [p, n] : kNames)
    if (name == n && p != Phase::done) return p;
  return std::nullopt;
}

}  // namespace sbdem
