// The terminal and the run's log (see the header). A text told while no log is open is kept,
// up to kPendingMax bytes (the lines of a run's start: a few kilobytes), for the log to come.
#include "sbdem/core/log.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdarg>
#include <cstring>
#include <vector>

namespace sbdem {

namespace {

constexpr std::size_t kPendingMax = 1 << 20;  // bytes kept for a log not yet open

volatile std::sig_atomic_t g_log_fd = -1;
std::string g_pending;  // told before the log opened (cleared when it opens)

// The whole text to fd, retried on short writes and interruptions; false when it failed.
bool write_all(int fd, const std::string& text) {
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<std::size_t>(n);
  }
  return true;
}

}  // namespace

void tell(std::FILE* stream, const std::string& text) {
  std::fputs(text.c_str(), stream);
  std::fflush(stream);
  const int fd = g_log_fd;
  if (fd >= 0) {
    write_all(fd, text);  // a log that cannot be written does not stop the run
  } else if (g_pending.size() + text.size() <= kPendingMax) {
    g_pending += text;
  }
}

void tellf(std::FILE* stream, const char* format, ...) {
  std::va_list args, again;
  va_start(args, format);
  va_copy(again, args);
  const int n = std::vsnprintf(nullptr, 0, format, args);
  va_end(args);
  std::vector<char> buf(static_cast<std::size_t>(n > 0 ? n : 0) + 1);
  std::vsnprintf(buf.data(), buf.size(), format, again);
  va_end(again);
  tell(stream, std::string(buf.data()));
}

std::string open_log(const std::string& path, bool append, const std::string& header) {
  close_log();
  const int flags = O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC | (append ? 0 : O_TRUNC);
  const int fd = open(path.c_str(), flags, 0644);
  if (fd < 0) return path + ": cannot open it for writing (" + std::strerror(errno) + ")";
  if (!write_all(fd, header + g_pending)) {
    const std::string why = path + ": cannot write it (" + std::strerror(errno) + ")";
    close(fd);
    return why;
  }
  g_pending.clear();
  g_log_fd = fd;
  return "";
}

void close_log() {
  const int fd = g_log_fd;
  g_log_fd = -1;
  if (fd >= 0) close(fd);
}

int log_fd() {
  return g_log_fd;
}

}  // namespace sbdem
