// run.json's file writing: atomic (a reader never sees half a file), in the order the keys
// were written, doubles that read back to the same bits, NaN as null; a failed write names the
// file. (The JSON itself is nlohmann's.)
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <string>

#include "sbdem/io/json.hpp"

namespace {

using sbdem::Json;

std::filesystem::path fresh_dir() {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("sbdem_json_" + std::to_string(std::random_device{}()));
  std::filesystem::create_directories(dir);
  return dir;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(Json, KeysInWrittenOrderDoublesExactNanNull) {
  Json j = Json::object();
  j["zeta"] = 1;
  j["alpha"] = 0.1;
  j["nan"] = std::numeric_limits<double>::quiet_NaN();
  j["tiny"] = 5e-324;
  const std::string text = j.dump();
  EXPECT_EQ(text, "{\"zeta\":1,\"alpha\":0.1,\"nan\":null,\"tiny\":5e-324}");
  std::mt19937_64 rng(3);
  for (int i = 0; i < 1000; ++i) {
    const double v = std::ldexp(std::uniform_real_distribution<double>(-1, 1)(rng), i % 200 - 100);
    EXPECT_EQ(Json::parse(Json(v).dump()).get<double>(), v);
  }
}

TEST(Json, AtomicFileWrite) {
  const std::filesystem::path dir = fresh_dir();
  const std::string path = (dir / "run.json").string();
  Json v = Json::object();
  v["first"] = 1;
  sbdem::write_json_file(path, v);
  EXPECT_EQ(read_text(path), "{\n  \"first\": 1\n}\n");
  v["second"] = 2.5;
  sbdem::write_json_file(path, v);  // replaces the whole file
  EXPECT_EQ(read_text(path), "{\n  \"first\": 1,\n  \"second\": 2.5\n}\n");
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir),
                          std::filesystem::directory_iterator()),
            1);
  std::filesystem::remove_all(dir);
}

TEST(Json, FailedWriteNamesTheFile) {
  const std::string path = "/nonexistent_sbdem_dir/run.json";
  try {
    sbdem::write_json_file(path, Json(1));
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

}  // namespace
