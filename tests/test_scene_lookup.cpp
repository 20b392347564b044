// Scene arguments looked up in the installed scenes (issue 29, app/scene_lookup.hpp) and the
// schema as JSON (io/scene_keys.hpp): an existing path is read as given; a relative name is
// tried in the inputs folder as given and with ".toml"; an absolute path is never looked up;
// a name found nowhere is bad input naming every place looked in. The JSON has one entry per
// key of the schema with the facts of docs/scene-keys.md as JSON values.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "sbdem/app/scene_lookup.hpp"
#include "sbdem/core/error.hpp"
#include "sbdem/io/scene_keys.hpp"
#include "sbdem/scene/schema.hpp"

namespace {

namespace fs = std::filesystem;

TEST(SceneLookup, CandidatesInTheInputsFolder) {
  using sbdem::scene_candidates;
  EXPECT_EQ(scene_candidates("demo", "/p/share/sbdem/inputs"),
            (std::vector<std::string>{"demo", "/p/share/sbdem/inputs/demo",
                                      "/p/share/sbdem/inputs/demo.toml"}));
  EXPECT_EQ(scene_candidates("sweeps/a.toml", "/in"),
            (std::vector<std::string>{"sweeps/a.toml", "/in/sweeps/a.toml"}));
  EXPECT_EQ(scene_candidates("/abs/demo", "/in"), (std::vector<std::string>{"/abs/demo"}));
  EXPECT_EQ(scene_candidates("demo", ""), (std::vector<std::string>{"demo"}));
}

TEST(SceneLookup, ExistingPathAsGivenAndMissingNamesThePlaces) {
  const fs::path dir =
      fs::temp_directory_path() / ("sbdem_lookup_" + std::to_string(std::random_device{}()));
  fs::create_directories(dir);
  const std::string here = (dir / "mine.toml").string();
  std::ofstream(here) << "[scene]\n";
  EXPECT_EQ(sbdem::resolve_scene_argument(here), here);
  try {
    sbdem::resolve_scene_argument("no_such_scene_anywhere");
    FAIL() << "a missing scene was accepted";
  } catch (const sbdem::InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("no_such_scene_anywhere: no such scene file (looked for "
                       "no_such_scene_anywhere, "),
              std::string::npos)
        << msg;
    EXPECT_NE(msg.find(sbdem::installed_inputs_dir() + "/no_such_scene_anywhere.toml"),
              std::string::npos)
        << msg;
  }
  fs::remove_all(dir);
}

TEST(SceneKeysJson, EveryKeyWithItsFacts) {
  const sbdem::Json doc = sbdem::scene_keys_json();
  EXPECT_EQ(doc["format"], "sbdem-keys");
  std::size_t n = 0;
  for (const sbdem::SectionSpec& sec : sbdem::scene_schema()) n += sec.keys.size();
  ASSERT_EQ(doc["keys"].size(), n);
  bool seen_stiffness = false, seen_decomposition = false, seen_g = false;
  for (const auto& k : doc["keys"]) {
    EXPECT_FALSE(k["description"].get<std::string>().empty()) << k["key"];
    if (k["key"] == "material.stiffness") {
      seen_stiffness = true;
      EXPECT_EQ(k["unit"], "N/m");
      EXPECT_EQ(k["default"], 100.0);
      EXPECT_EQ(k["range"]["sign"], "positive");
      EXPECT_TRUE(k["range"]["hi"].is_null());  // no upper bound: null, not infinity
    }
    if (k["key"] == "parallel.decomposition") {
      seen_decomposition = true;
      EXPECT_EQ(k["type"], "choice");
      EXPECT_EQ(k["default"], "auto");
      EXPECT_EQ(k["choices"][0], "auto");
    }
    if (k["key"] == "gravity.g") {
      seen_g = true;
      EXPECT_EQ(k["default"], 9.81);
      EXPECT_EQ(k["on_restart"], "same_run");
    }
  }
  EXPECT_TRUE(seen_stiffness && seen_decomposition && seen_g);
}

}  // namespace
