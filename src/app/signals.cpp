// Async-signal-safe stop handlers: a sig_atomic_t flag, and _exit on the second signal.
#include "sbdem/app/signals.hpp"

#include <unistd.h>

#include <csignal>

namespace sbdem {

namespace {
volatile std::sig_atomic_t g_first_signal = 0;

extern "C" void on_stop_signal(int sig) {
  if (g_first_signal != 0) _exit(128 + sig);  // second request: leave at once
  g_first_signal = sig;
}
}  // namespace

void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGUSR1, &sa, nullptr);
}

int stop_signal() { return g_first_signal; }

const char* signal_name(int sig) {
  switch (sig) {
    case SIGTERM:
      return "SIGTERM";
    case SIGINT:
      return "SIGINT";
    case SIGUSR1:
      return "SIGUSR1";
    default:
      return "a signal";
  }
}

}  // namespace sbdem
