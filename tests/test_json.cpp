// The run.json builder: exact text for small documents (order, indentation, escaping),
// doubles that read back to the same bits (strtod of the written text; tolerance zero),
// NaN and infinities as null, typed access, and the atomic file write (no .tmp left behind,
// an existing file replaced whole, a failure that names the file).
#include <gtest/gtest.h>
#include <unistd.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "sbdem/io/json.hpp"

namespace {

using sbdem::JsonValue;

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::filesystem::path fresh_dir() {
  const char* base = std::getenv("SBDEM_TEST_TMPDIR");
  std::string tmpl =
      std::string(base != nullptr && *base != '\0' ? base : "/tmp") + "/sbdem_json_XXXXXX";
  if (mkdtemp(tmpl.data()) == nullptr) return {};
  return tmpl;
}

TEST(Json, ScalarsAndKinds) {
  EXPECT_EQ(JsonValue().dump(), "null");
  EXPECT_EQ(JsonValue(nullptr).dump(), "null");
  EXPECT_EQ(JsonValue(true).dump(), "true");
  EXPECT_EQ(JsonValue(false).dump(), "false");
  EXPECT_EQ(JsonValue(-42).dump(), "-42");
  EXPECT_EQ(JsonValue(std::numeric_limits<std::int64_t>::min()).dump(), "-9223372036854775808");
  EXPECT_EQ(JsonValue(std::size_t{7}).kind(), JsonValue::Kind::integer);
  EXPECT_EQ(JsonValue(2.0).dump(), "2.0");
  EXPECT_EQ(JsonValue(-0.0).dump(), "-0.0");
  EXPECT_EQ(JsonValue(1e300).dump(), "1.0000000000000001e+300");
  EXPECT_EQ(JsonValue(0.5f).kind(), JsonValue::Kind::number);
  EXPECT_EQ(JsonValue("text").kind(), JsonValue::Kind::string);
  EXPECT_THROW((void)JsonValue(std::numeric_limits<std::uint64_t>::max()), std::out_of_range);
}

TEST(Json, NanAndInfinityAreNull) {
  EXPECT_EQ(JsonValue(std::nan("")).dump(), "null");
  EXPECT_EQ(JsonValue(std::numeric_limits<double>::infinity()).dump(), "null");
  EXPECT_EQ(JsonValue(-std::numeric_limits<double>::infinity()).dump(), "null");
  JsonValue a = JsonValue::array_of(std::vector<double>{1.5, NAN});
  EXPECT_EQ(a.dump(0), "[1.5,null]");
}

TEST(Json, StringsAreEscaped) {
  EXPECT_EQ(JsonValue("a\"b\\c/d").dump(), R"("a\"b\\c/d")");
  EXPECT_EQ(JsonValue("\n\r\t\b\f").dump(), R"("\n\r\t\b\f")");
  EXPECT_EQ(JsonValue(std::string("\x01\x1f\x7f", 3)).dump(), "\"\\u0001\\u001f\x7f\"");
  EXPECT_EQ(JsonValue(std::string("nul\0byte", 8)).dump(), R"("nul\u0000byte")");
  EXPECT_EQ(JsonValue("caf\xc3\xa9").dump(), "\"caf\xc3\xa9\"");  // UTF-8 passes through
  JsonValue o = JsonValue::object();
  o.set("key \"q\"", 1);
  EXPECT_EQ(o.dump(0), R"({"key \"q\"":1})");
}

// Every double, written and parsed back by strtod, has its original bits.
TEST(Json, DoublesRoundTripExactly) {
  std::vector<double> values = {0.1,
                                1.0 / 3.0,
                                2.0 / 3.0,
                                1e-310,
                                5e-324,
                                std::numeric_limits<double>::max(),
                                std::numeric_limits<double>::min(),
                                std::numeric_limits<double>::epsilon(),
                                -123456.789e-20,
                                9007199254740993.0,
                                0.0,
                                -0.0};
  std::mt19937_64 rng(20240601);
  for (int i = 0; i < 20000; ++i) {
    const double d = std::bit_cast<double>(rng());
    if (std::isfinite(d)) values.push_back(d);
  }
  for (const double d : values) {
    const std::string text = JsonValue(d).dump();
    const double back = std::strtod(text.c_str(), nullptr);
    ASSERT_EQ(std::bit_cast<std::uint64_t>(back), std::bit_cast<std::uint64_t>(d)) << text;
  }
}

TEST(Json, ObjectsKeepInsertionOrderAndPrettyPrint) {
  JsonValue run = JsonValue::object();
  run.set("version", "0.1.0").set("ranks", 4);
  run["scene"]["material"]["density"] = 2000.0;
  run["scene"]["kind"] = "split_bottom";
  run.set("ranks", 8);  // replaced in place, keeps its position
  run["empty_object"] = JsonValue::object();
  run["empty_array"] = JsonValue::array();
  run["steps"] = JsonValue::array_of(std::vector<int>{1, 2, 3});
  run["nested"].push_back(JsonValue::object()).set("a", nullptr);
  const std::string expected = R"({
  "version": "0.1.0",
  "ranks": 8,
  "scene": {
    "material": {
      "density": 2000.0
    },
    "kind": "split_bottom"
  },
  "empty_object": {},
  "empty_array": [],
  "steps": [1, 2, 3],
  "nested": [
    {
      "a": null
    }
  ]
})";
  EXPECT_EQ(run.dump(), expected);
  EXPECT_EQ(run.dump(0),
            R"({"version":"0.1.0","ranks":8,"scene":{"material":{"density":2000.0},)"
            R"("kind":"split_bottom"},"empty_object":{},"empty_array":[],"steps":[1,2,3],)"
            R"("nested":[{"a":null}]})");
}

TEST(Json, TypedAccess) {
  JsonValue o = JsonValue::object();
  o.set("n", 3).set("x", 0.25).set("s", "str").set("b", true);
  EXPECT_EQ(o.size(), 4u);
  EXPECT_EQ(o.key(1), "x");
  EXPECT_EQ(o.find("n")->as_int(), 3);
  EXPECT_EQ(o.find("n")->as_double(), 3.0);
  EXPECT_EQ(o.find("x")->as_double(), 0.25);
  EXPECT_EQ(o.find("s")->as_string(), "str");
  EXPECT_TRUE(o.find("b")->as_bool());
  EXPECT_EQ(o.find("missing"), nullptr);
  EXPECT_THROW(o.find("s")->as_int(), std::logic_error);
  EXPECT_THROW(o.push_back(1), std::logic_error);  // an object is not an array
  EXPECT_THROW(o.at(9), std::out_of_range);
}

TEST(Json, AtomicFileWrite) {
  const std::filesystem::path dir = fresh_dir();
  ASSERT_FALSE(dir.empty());
  const std::string path = (dir / "run.json").string();
  JsonValue v = JsonValue::object();
  v.set("first", 1);
  sbdem::write_json_file(path, v);
  EXPECT_EQ(read_text(path), "{\n  \"first\": 1\n}\n");
  v.set("second", 2.5);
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
    sbdem::write_json_file(path, JsonValue(1));
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

}  // namespace
