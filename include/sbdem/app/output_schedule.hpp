// When a run writes, stops and tells: the cadences of the step loop, as global step counts
// (a restarted run writes at the same steps as the uninterrupted one). The driver asks after
// every step; nothing here calls back.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "sbdem/scene/scene.hpp"

namespace sbdem {

// Steps of a simulated-time interval (0: never).
inline std::int64_t interval_steps(double interval_s, double dt_s) {
  return interval_s > 0.0 ? std::max<std::int64_t>(1, std::llround(interval_s / dt_s)) : 0;
}

class OutputSchedule {
 public:
  static constexpr std::int64_t kStopPollEvery = 20;  // steps between polls of stop requests
  static constexpr std::int64_t kProgressEvery =
      50;  // steps between asks whether the progress interval passed
  static constexpr std::int64_t kGuardEvery = 200;  // steps between full state guards

  OutputSchedule(const OutputSpec& o, double dt_s, std::int64_t interrupt_at_step)
      : snapshot_every_(interval_steps(o.snapshot_interval_s, dt_s)),
        checkpoint_every_(interval_steps(o.checkpoint_interval_s, dt_s)),
        observables_every_(interval_steps(o.observables_interval_s, dt_s)),
        interrupt_at_(interrupt_at_step) {}

  bool snapshot_due(std::int64_t step) const {
    return snapshot_every_ > 0 && step % snapshot_every_ == 0;
  }
  bool checkpoint_due(std::int64_t step) const {
    return checkpoint_every_ > 0 && step % checkpoint_every_ == 0;
  }
  bool observables_due(std::int64_t step) const {
    return observables_every_ > 0 && step % observables_every_ == 0;
  }
  bool interrupt_due(std::int64_t step) const {
    return interrupt_at_ >= 0 && step >= interrupt_at_;
  }
  bool stop_poll_due(std::int64_t step) const { return step % kStopPollEvery == 0; }
  // steps_in_phase: steps since the loop began (the progress line counts from there).
  bool progress_check_due(std::int64_t steps_in_phase) const {
    return steps_in_phase % kProgressEvery == 0;
  }
  bool full_guard_due(std::int64_t step) const { return step % kGuardEvery == 0; }

 private:
  std::int64_t snapshot_every_ = 0;     // steps (0: first and final state only)
  std::int64_t checkpoint_every_ = 0;   // steps (0: at phase starts and the end only)
  std::int64_t observables_every_ = 0;  // steps (0: no observables series)
  std::int64_t interrupt_at_ = -1;      // tests: stop as if killed after this step
};

}  // namespace sbdem
