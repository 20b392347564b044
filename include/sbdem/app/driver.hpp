// The run driver: prolog, loop, epilog of one run. The prolog builds the
// engine from where the run starts (a fill, a LAMMPS packing, a prepared packing, a checkpoint)
// and opens the outputs; the loop walks the protocol table (protocol/sequence.hpp) from the
// phase the run starts in, stepping each phase and asking the output schedule after every step
// what is due; the epilog writes the final checkpoint, snapshot, fields and run.json.
// driver.cpp holds the run's course, driver_output.cpp what it writes, driver_observables.cpp
// the observables series.
#pragma once
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "sbdem/app/error_scaling.hpp"
#include "sbdem/app/guards.hpp"
#include "sbdem/app/output_schedule.hpp"
#include "sbdem/app/run.hpp"
#include "sbdem/app/run_json.hpp"
#include "sbdem/averaging/toroidal.hpp"
#include "sbdem/engine/simulation.hpp"
#include "sbdem/io/h5md.hpp"
#include "sbdem/io/json.hpp"
#include "sbdem/io/observables.hpp"
#include "sbdem/protocol/record.hpp"
#include "sbdem/protocol/sequence.hpp"

namespace sbdem {

using Clock = std::chrono::steady_clock;
inline double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

class Driver {
 public:
  explicit Driver(const RunContext& ctx);

  void prolog();
  void loop();
  void epilog();
  // Collective, after a RunFailure: snapshots closed, run.json saying why; the last good
  // checkpoint is left as it is.
  void fail(const std::string& why);

 private:
  // The starts (driver.cpp): the engine and the record of the phase the run begins in.
  void start_from_checkpoint(const Checkpoint& c);
  void start_from_packing(const Checkpoint& p);
  void start_from_import();
  void start_fresh();
  // The phases (driver.cpp).
  void enter(const PhaseStep& step);
  void settle(const PhaseStep& step);
  void end_settling(const SettleReport& r);
  void shear();
  void finish(Then then);
  void step_until(std::int64_t end_step, bool until_settled, double ke_threshold_J);
  void after_step();
  bool sample_due(std::int64_t step) const;  // a field sample after that step?
  void poll_stop_request();
  bool target_check_due(std::int64_t step) const;
  bool target_reached();
  double window_degrees() const;
  void track_overlap_peak(double overlap_m, std::int64_t step);
  void warn_no_valid_bins() const;
  void warn_all_glued() const;
  void set_averaging_walls();
  void print_progress(std::int64_t done, std::int64_t end_step, Clock::time_point t0);
  void start_averaging();
  void apply_stiffness_ramp();
  bool in_stiffness_ramp() const;
  void begin_energy_balance();
  void restore_energy_balance();
  void guard_state(bool warn, double known_overlap_m = 0.0);
  [[noreturn]] void stop_cleanly(const std::string& why);

  // The outputs (driver_output.cpp).
  void open_snapshots();
  void snapshot();
  void begin_phase();
  void write_state(const std::string& file, Phase phase);
  void checkpoint();
  void write_fields();
  void write_run_json();
  Json errors_json(const EnergyBalance& b, const ContactStats& cs) const;
  Json restarted_from_json() const;
  PartSeconds part_seconds() const;
  std::string progress_errors() const;
  BandCentre current_band_centre() const;
  ErrorTarget current_target() const;
  std::string target_continuation() const;
  std::string restart_command(const std::string& extra_set = "") const;
  void report_decomposition() const;
  std::string out(const std::string& name) const;
  // The observables series (driver_observables.cpp).
  void open_observables();
  void observe();
  void flush_observables();

  const RunContext& ctx_;
  int rank_ = 0;
  Clock::time_point t0_ = Clock::now();
  Clock::time_point last_print_ = Clock::now();
  Clock::time_point stepping_since_ = Clock::now();  // the wall limit counts from here
  std::unique_ptr<Simulation> sim_;
  std::unique_ptr<ParticleSnapshotWriter> writer_;
  std::unique_ptr<ObservablesWriter> observables_;  // rank 0, when the scene asks for them
  std::unique_ptr<ToroidalAverager> avg_;           // only when the scene asks for fields
  std::unique_ptr<StateGuard> guard_;
  OutputSchedule schedule_;
  ProtocolRecord rec_;
  std::int64_t sample_every_ = 0;  // steps between field samples
  std::int64_t last_snapshot_step_ = -1;
  std::int64_t last_checkpoint_step_ = -1;
  Phase last_checkpoint_phase_ = Phase::done;
  bool wrote_prepared_ = false;
  std::int64_t valid_bins_ = -1;  // of the fields written last (-1: none written)
  double particle_steps_ = 0.0;
  double averaging_s_ = 0.0;  // s, this rank: samples and state guards after each step
  double output_s_ = 0.0;     // s, this rank: snapshots and checkpoints while stepping
  std::string stopped_;       // why the run stopped early on request ("" when it did not)
  std::string failed_;        // why the run failed (a guard, an unsettled bed; "" if not)
  std::string ended_early_;   // why a completed run ended before its length (words: rank 0)
};

}  // namespace sbdem
