// Atomic text files: write, fsync, rename (POSIX).
#include "sbdem/io/json.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace sbdem {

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

void write_json_file(const std::string& path, const Json& value, int indent) {
  write_text_file_atomic(path, value.dump(indent) + "\n");
}

}  // namespace sbdem
