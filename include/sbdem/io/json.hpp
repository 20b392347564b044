// JSON files (run.json): nlohmann::ordered_json, whose objects keep the order the program wrote
// their keys in (the file reads in that order; the key names are a contract, see
// tests/python/check_run_json.py). Doubles are written in shortest round-trip form, NaN and
// infinities as null. Files are written to PATH.tmp, synced and renamed onto PATH, so a reader
// never sees half a file.
#pragma once
#include <nlohmann/json.hpp>
#include <string>

namespace sbdem {

using Json = nlohmann::ordered_json;

// Writes text to path + ".tmp", flushes it to disk and renames it onto path (atomic on POSIX
// file systems). Throws std::runtime_error naming the file and the system error.
void write_text_file_atomic(const std::string& path, const std::string& text);
// write_text_file_atomic(path, value.dump(indent) + "\n").
void write_json_file(const std::string& path, const Json& value, int indent = 2);

}  // namespace sbdem
