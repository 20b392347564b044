// Async-signal-safe stop handlers: a sig_atomic_t flag and a note on stderr, and _exit with a
// note on a second signal that comes at least kSecondSignalAfter_s after the first. Signals
// arriving together are one request: at a batch system's time limit every process of the job
// gets SIGTERM at once, and a launcher that forwards it (tools/mpirun, srun) delivers it to the
// ranks a second time a moment later. clock_gettime and write are async-signal-safe (POSIX).
#include "sbdem/app/signals.hpp"

#include <time.h>
#include <unistd.h>

#include <csignal>
#include <cstddef>

#include "sbdem/core/log.hpp"

namespace sbdem {

namespace {
constexpr double kSecondSignalAfter_s = 1.0;

volatile std::sig_atomic_t g_first_signal = 0;
bool g_announce = true;   // this process prints the stop notes (rank 0: one line per job)
timespec g_first_time{};  // written by the handler only, before g_first_signal is set

double seconds_since_first() {
  timespec now{};
  clock_gettime(CLOCK_MONOTONIC, &now);
  return static_cast<double>(now.tv_sec - g_first_time.tv_sec) +
         1e-9 * static_cast<double>(now.tv_nsec - g_first_time.tv_nsec);
}

// write(2) is async-signal-safe; the message says what the second signal does.
void say(const char* text) {
  if (!g_announce) return;
  std::size_t n = 0;
  while (text[n] != '\0') ++n;
  if (write(STDERR_FILENO, text, n) < 0) return;
  const int log = log_fd();  // the run's log.txt, when open
  if (log >= 0 && write(log, text, n) < 0) return;
}

extern "C" void on_stop_signal(int sig) {
  if (g_first_signal != 0) {
    if (seconds_since_first() < kSecondSignalAfter_s) return;  // the same request delivered twice
    say("sbdem: second stop signal: exiting at once without a checkpoint of this step; the last "
        "checkpoint.h5 written is intact\n");
    _exit(128 + sig);  // leave at once
  }
  clock_gettime(CLOCK_MONOTONIC, &g_first_time);
  g_first_signal = sig;
  say("sbdem: stop requested: stopping at the next check (a checkpoint is written first; a "
      "second signal exits at once)\n");
}
}  // namespace

void install_stop_handlers(bool announce) {
  g_announce = announce;
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGUSR1, &sa, nullptr);
}

int stop_signal() {
  return g_first_signal;
}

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
