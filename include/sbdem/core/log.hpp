// What a process tells its user, on the terminal and in the run's log (RUN_DIR/log.txt): every
// line goes through tell(), which writes it to stdout or stderr (flushed) and, once a log is
// open, appends it there too. Lines told before the log opened (the scene's warnings, a
// restart's notes) wait in a buffer and go into the log right after its header, so the log
// holds what the terminal showed. The log is a file descriptor opened with O_APPEND and
// written with write(2), one call per text, so the stop-signal handler can add its notes
// (log_fd()) and a crash leaves every line told before it. Only rank 0 opens a log.
#pragma once
#include <cstdio>
#include <string>

namespace sbdem {

// Writes text to stream (flushed) and to the log when one is open (else keeps it for it).
void tell(std::FILE* stream, const std::string& text);
// The same, printf-style.
void tellf(std::FILE* stream, const char* format, ...) __attribute__((format(printf, 2, 3)));
// Opens the log at path (append: after what it holds; else replacing it), writes header and
// then the lines told so far. Returns "" or why it could not (the run goes on without a log).
std::string open_log(const std::string& path, bool append, const std::string& header);
// Closes the log (idempotent); lines told after it go to the terminal only.
void close_log();
// The open log's file descriptor, -1 when none (read by the signal handler).
int log_fd();

}  // namespace sbdem
