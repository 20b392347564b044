// Hostile scene files: every file in tests/data/fuzz_scene/ (hand-made edge cases and the
// inputs tools/fuzz found crashing, saved there when fixed) must either parse or be refused
// with an InputError that names the source; nothing else may escape, nothing may crash.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "sbdem/io/scene_file.hpp"
#include "sbdem/protocol/setup.hpp"

namespace {

std::filesystem::path corpus_dir() {
  const char* src = std::getenv("SBDEM_SOURCE_DIR");
  return std::filesystem::path(src ? src : ".") / "tests" / "data" / "fuzz_scene";
}

TEST(SceneRegressions, HostileFilesAreRefusedCleanly) {
  int files = 0, refused = 0;
  for (const auto& entry : std::filesystem::directory_iterator(corpus_dir())) {
    std::ifstream in(entry.path(), std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    ++files;
    try {
      const sbdem::Scene s = sbdem::parse_scene(text.str(), entry.path().filename().string());
      (void)sbdem::derive_parameters(s);
    } catch (const sbdem::InputError& e) {
      ++refused;
      EXPECT_NE(std::string(e.what()).find(entry.path().filename().string()), std::string::npos)
          << "the message does not name the file: " << e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << entry.path() << ": unexpected exception: " << e.what();
    }
  }
  EXPECT_GE(files, 9) << "the corpus in " << corpus_dir() << " is missing";
  EXPECT_GE(refused, 8) << "hostile inputs were accepted";
}

}  // namespace
