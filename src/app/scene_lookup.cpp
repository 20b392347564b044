// Scene arguments looked up in the installed scenes (see the header). The executable's
// location is /proc/self/exe (Linux), with symbolic links resolved, so a link to PREFIX/bin/sbdem
// elsewhere on PATH still finds PREFIX/share/sbdem/inputs. SBDEM_INPUTS_FROM_BIN is the
// relative path from the bin folder to the inputs, set by CMakeLists.txt from the install
// directories (GNUInstallDirs).
#include "sbdem/app/scene_lookup.hpp"

#include <filesystem>
#include <system_error>

#include "sbdem/core/error.hpp"

#ifndef SBDEM_INPUTS_FROM_BIN
#define SBDEM_INPUTS_FROM_BIN "../share/sbdem/inputs"
#endif

namespace sbdem {

namespace fs = std::filesystem;

std::string installed_inputs_dir() {
  std::error_code ec;
  const fs::path exe = fs::canonical("/proc/self/exe", ec);
  if (ec) return {};
  return (exe.parent_path() / SBDEM_INPUTS_FROM_BIN).lexically_normal().string();
}

std::vector<std::string> scene_candidates(const std::string& argument,
                                          const std::string& inputs_dir) {
  std::vector<std::string> out{argument};
  const fs::path arg(argument);
  if (arg.is_absolute() || inputs_dir.empty() || argument.empty()) return out;
  out.push_back((fs::path(inputs_dir) / arg).string());
  if (arg.extension() != ".toml") out.push_back((fs::path(inputs_dir) / arg).string() + ".toml");
  return out;
}

std::string resolve_scene_argument(const std::string& argument) {
  const std::vector<std::string> places = scene_candidates(argument, installed_inputs_dir());
  std::error_code ec;
  if (fs::exists(argument, ec) || places.size() == 1) return argument;  // the reader says why
  for (std::size_t i = 1; i < places.size(); ++i)
    if (fs::is_regular_file(places[i], ec)) return places[i];
  std::string looked;
  for (std::size_t i = 0; i < places.size(); ++i)
    looked += (i == 0 ? "" : (i + 1 == places.size() ? " and " : ", ")) + places[i];
  throw InputError(argument + ": no such scene file (looked for " + looked +
                   "; the installed scenes are in " + installed_inputs_dir() + ")");
}

}  // namespace sbdem
