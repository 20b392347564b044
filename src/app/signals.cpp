// Async-signal-safe stop handlers: a sig_atomic_t flag and a note on stderr, and _exit with
// a note on the second signal.
#include "sbdem/app/signals.hpp"

#include <unistd.h>

#include <csignal>
#include <cstddef>

namespace sbdem {

namespace {
volatile std::sig_atomic_t g_first_signal = 0;

// write(2) is async-signal-safe; the message says what the second signal does.
void say(const char* text) {
  std::size_t n = 0;
  while (text[n] != '\0') ++n;
  if (write(STDERR_FILENO, text, n) < 0) return;
}

extern "C" void on_stop_signal(int sig) {
  if (g_first_signal != 0) {  // second request: leave at once
    say("sbdem: second stop signal: exiting at once without a checkpoint of this step; the last "
        "checkpoint.h5 written is intact\n");
    _exit(128 + sig);
  }
  g_first_signal = sig;
  say("sbdem: stop requested: stopping at the next check (a checkpoint is written first; a "
      "second signal exits at once)\n");
}
}  // namespace

void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
}

int stop_signal() { return g_first_signal; }

const char* signal_name(int sig) {
  switch (sig) {
    case SIGTERM:
      return "SIGTERM";
    case SIGINT:
      return "SIGINT";
    default:
      return "a signal";
  }
}

}  // namespace sbdem
