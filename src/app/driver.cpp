// The course of a run (see driver.hpp): where it starts, the protocol table walked phase by
// Over 400 lines: the run's whole course (starts, table walk, step loop) reads in one place.
// phase, and the step loop. A settling phase (settle, resettle) runs frictionless until the
// mean kinetic energy per particle is below preparation.settle_ke_fraction x E (E = m g d, or
// m (d / t_c)^2 at g = 0), checked every kSettleCheckEvery steps after the phase's minimum
// time, or preparation.settle_max of simulated time; a bed that did not settle ends the run
// (RunFailure) unless preparation.allow_unsettled. The shear phase (and a particles scene's
// run) steps the run length with friction on and the drive turning, sampling the fields.
// Every cadence counts global steps from fixed origins (the phase's start step, step 0), so a
// restarted run takes the same decisions at the same steps as the uninterrupted one.
// State guards: the engine's per-step figures after every step, the full check when one is
// over its limit, every OutputSchedule::kGuardEvery steps, at the end of every phase and
// before every checkpoint.
#include "sbdem/app/driver.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <numbers>

#include "sbdem/app/signals.hpp"
#include "sbdem/averaging/subsectors.hpp"
#include "sbdem/core/log.hpp"
#include "sbdem/core/text.hpp"
#include "sbdem/domain/collective.hpp"
#include "sbdem/geometry/split_bottom.hpp"
#include "sbdem/protocol/compatibility.hpp"
#include "sbdem/protocol/setup.hpp"

namespace sbdem {

namespace {

// Test hook: SBDEM_FAULT_INJECT="RANK:STEP" makes that rank throw after that step, as a
// failing node or a bug would (tests/scripts/robustness.sh checks the job ends at once).
void inject_fault(int rank, std::int64_t step) {
  static const char* spec = std::getenv("SBDEM_FAULT_INJECT");
  if (spec == nullptr) return;
  int fault_rank = -1;
  long long fault_step = -1;
  if (std::sscanf(spec, "%d:%lld", &fault_rank, &fault_step) == 2 && rank == fault_rank &&
      step == fault_step)
    throw std::runtime_error("injected fault (SBDEM_FAULT_INJECT) at step " + std::to_string(step));
}

double drive_angle_deg(const Simulation& sim) {
  return sim.drive().angle_rad(sim.time()) * 180.0 / std::numbers::pi;
}

}  // namespace

Driver::Driver(const RunContext& ctx)
    : ctx_(ctx),
      rank_(rank_of(ctx.comm)),
      schedule_(ctx.scene.output, ctx.derived.dt_s, ctx.interrupt_at_step) {}

// ---------------------------------------------------------------- prolog

void Driver::prolog() {
  if (rank_ == 0) std::filesystem::create_directories(ctx_.out_dir);
  MPI_Barrier(ctx_.comm);
  if (ctx_.restart != nullptr)
    start_from_checkpoint(*ctx_.restart);
  else if (ctx_.packing != nullptr)
    start_from_packing(*ctx_.packing);
  else if (ctx_.imported != nullptr)
    start_from_import();
  else
    start_fresh();
  report_decomposition();
  open_snapshots();
  open_observables();
  const GuardLimits limits = guard_limits(ctx_.scene, ctx_.derived);
  guard_ = std::make_unique<StateGuard>(limits, 2.0 * ctx_.derived.radius_mean_m);
  sim_->set_particle_bounds(particle_bounds(limits));
  stepping_since_ = Clock::now();
  if (protocol_step(rec_.phase).averaging) start_averaging();  // a restart into it
  snapshot();
  if (ctx_.restart == nullptr && schedule_.observables_due(sim_->step_count())) observe();
  if (ctx_.restart == nullptr && rec_.phase != Phase::prepared) begin_phase();
}

// --restart: the engine, the phase and the protocol record of the checkpoint. While
// settling (and at the prepared packing) the walls stand still.
void Driver::start_from_checkpoint(const Checkpoint& c) {
  rec_ = ProtocolRecord::from_checkpoint(c);
  const bool turning = protocol_step(rec_.phase).walls_turn;
  sim_ = continued_simulation(ctx_.comm, ctx_.scene, ctx_.derived, c, c.info.friction,
                              turning ? c.info.drive_omega_rad_s : 0.0);
  restore_energy_balance();
}

// [preparation] packing: the packing's particles, clock and reports; a re-settling phase
// first when it was settled under another g or k_n, with a stiffness ramp into stiffer
// contacts (model/stiffness_ramp.hpp).
void Driver::start_from_packing(const Checkpoint& p) {
  rec_ = ProtocolRecord::from_checkpoint(p);
  rec_.resettle.reset();
  rec_.stiffness_ramp.reset();
  sim_ = continued_simulation(ctx_.comm, ctx_.scene, ctx_.derived, p, false, 0.0);
  const Scene own = checkpoint_scene(p);
  if (!packing_needs_resettle(ctx_.scene, own)) return;  // Phase::prepared: shear at once
  rec_.phase = Phase::resettle;
  rec_.phase_start_step = sim_->step_count();
  begin_energy_balance();
  rec_.phase_min_time_s = sim_->time() + kResettleMinContactTimes * ctx_.derived.contact_time_s;
  const double k_old = linear_stiffness_N_m(own);
  if (k_old < ctx_.derived.contact.k_n) {
    rec_.stiffness_ramp =
        StiffnessRamp::into(ctx_.derived.contact, ctx_.derived.contact_time_s, k_old, sim_->time());
    rec_.phase_min_time_s = std::max(
        rec_.phase_min_time_s, rec_.stiffness_ramp->start_s + rec_.stiffness_ramp->duration_s);
  }
}

// [preparation] packing as a LAMMPS data file: its particles settle as a fill would, the KE
// criterion counting from the start (the packing has no height to fall from).
void Driver::start_from_import() {
  sim_ = imported_simulation(ctx_.comm, ctx_.scene, ctx_.derived, ctx_.imported->particles);
  begin_energy_balance();
  rec_.phase = Phase::settle;
  rec_.phase_min_time_s = 0.0;
  rec_.imported = ImportReport{ctx_.imported->atoms};
}

// A new run: the scene's particles, or the filled cell about to settle. The settling KE
// criterion counts once the top of the fill could have fallen to the bottom.
void Driver::start_fresh() {
  sim_ = fresh_simulation(ctx_.comm, ctx_.scene, ctx_.derived, [] { return stop_signal() != 0; });
  if (!sim_)
    throw RunStopped(std::string("stopped by ") + signal_name(stop_signal()) +
                         " while filling the cell, before the first step: there is nothing "
                         "to continue from (no checkpoint was written; exit 4, not "
                         "resumable); run the command again",
                     false);
  begin_energy_balance();
  if (ctx_.scene.kind != SceneKind::split_bottom) {
    rec_.phase = Phase::run;
    return;
  }
  rec_.phase = Phase::settle;
  double top = 0.0;
  const ParticleStore& ps = sim_->particles();
  for (std::size_t k = 0; k < ps.n_owned; ++k) top = std::max(top, ps.position[k].z);
  const double g = ctx_.derived.gravity_m_s2;
  rec_.phase_min_time_s = g > 0 ? std::sqrt(2.0 * sim_->domain().max(top) / g) : 0.0;
}

// ---------------------------------------------------------------- loop

// The protocol table from the phase the run is in: each phase stepped until it ends, what
// follows it done, the next phase entered.
void Driver::loop() {
  for (Phase phase = rec_.phase; phase != Phase::done;) {
    const PhaseStep& step = protocol_step(phase);
    if (step.ends == Ending::settled) settle(step);
    if (step.ends == Ending::run_length) shear();
    finish(step.then);
    if (step.next != Phase::done) enter(protocol_step(step.next));
    phase = step.next;
  }
}

// A phase begins: its walls, friction and drive as the table says, its energy balance
// started, its state guarded and checkpointed.
void Driver::enter(const PhaseStep& step) {
  const double omega = step.walls_turn ? ctx_.derived.omega_rad_s : 0.0;
  sim_->set_walls(phase_walls(ctx_.scene, omega));
  sim_->set_friction(step.friction && ctx_.scene.material.friction > 0.0);
  if (step.walls_turn) sim_->start_drive(omega, ctx_.derived.spinup_s);
  rec_.phase = step.phase;
  rec_.phase_start_step = sim_->step_count();
  begin_energy_balance();
  begin_phase();
}

void Driver::finish(Then then) {
  if (then == Then::glue_and_prepare) {
    const double shell = ctx_.scene.preparation.shell_radii * ctx_.derived.radius_mean_m;
    const GlueCounts glued = glue_wall_shells(sim_->particles(), ctx_.scene.geometry, shell);
    rec_.packing = packing_report(ctx_.scene, ctx_.derived, *sim_, glued);
    warn_all_glued();
  }
  if (then == Then::nothing) return;
  write_state(out("prepared.h5"), Phase::prepared);
  wrote_prepared_ = true;
}

// A cell whose particles were all glued to the walls has nothing left to flow.
void Driver::warn_all_glued() const {
  const PackingReport& p = *rec_.packing;
  const std::int64_t glued =
      p.glued_inner + p.glued_outer + p.glued_bottom_static + p.glued_bottom_rotating;
  if (rank_ != 0 || glued < sim_->total_particles()) return;
  tellf(stderr,
        "sbdem: warning: all %lld particles were glued to the walls (within "
        "preparation.shell_radii = %g mean radii of them): no free particle is left to "
        "flow, and no field bin can be valid; give more particles (particles.count, "
        "geometry.fill_height) or thinner shells\n",
        static_cast<long long>(sim_->total_particles()), ctx_.scene.preparation.shell_radii);
}

void Driver::settle(const PhaseStep& step) {
  const DerivedParameters& d = ctx_.derived;
  const PreparationSpec& prep = ctx_.scene.preparation;
  const double threshold = prep.settle_ke_fraction * settle_energy_scale_J(d);
  const auto max_steps = static_cast<std::int64_t>(std::ceil(prep.settle_max_s / d.dt_s));
  apply_stiffness_ramp();
  step_until(rec_.phase_start_step + max_steps, true, threshold);
  sim_->set_contact_params(d.contact);  // the ramp's end, exactly
  const double ke =
      sim_->energies().kinetic_translational / static_cast<double>(sim_->total_particles());
  const SettleReport r{sim_->step_count() - rec_.phase_start_step, sim_->time(), ke, threshold,
                       ke < threshold};
  (step.phase == Phase::settle ? rec_.settle : rec_.resettle) = r;
  end_settling(r);
}

// The end of a settling phase: its state guarded; a bed that did not meet the criterion ends
// the run (checkpoint of this state kept; run.json says why) unless allow_unsettled.
void Driver::end_settling(const SettleReport& r) {
  guard_state(false);
  if (r.settled) return;
  const PreparationSpec& prep = ctx_.scene.preparation;
  const std::string why = fmt::format(
      "{}: the bed did not settle within preparation.settle_max = {:g} s of simulated time: the "
      "mean kinetic energy per particle is {:.3g} J, the criterion {:.3g} J "
      "(preparation.settle_ke_fraction {:g} x {})",
      phase_name(rec_.phase), prep.settle_max_s, r.ke_per_particle_J, r.threshold_J,
      prep.settle_ke_fraction, ctx_.derived.gravity_m_s2 > 0.0 ? "m g d" : "m (d/t_c)^2 at g = 0");
  if (prep.allow_unsettled) {
    if (rank_ == 0)
      tellf(stderr, "sbdem: warning: %s; shearing it anyway (preparation.allow_unsettled)\n",
            why.c_str());
    return;
  }
  checkpoint();
  throw RunFailure(why +
                   ". Raise preparation.settle_max and run again, or shear the bed as it is: " +
                   restart_command() + " --set preparation.allow_unsettled=true");
}

// The main phase (shear, or a particles scene's run): the run length from its start.
void Driver::shear() {
  start_averaging();
  if (!rec_.energy_initial) rec_.energy_initial = sim_->energies();
  step_until(rec_.phase_start_step + ctx_.derived.steps, false, 0.0);
}

// Steps until end_step or, until_settled, until the settling criterion holds at a check.
// A checkpoint is not written at the step where the criterion ends the phase (that state
// continues in the next phase, which a restart must not skip).
void Driver::step_until(std::int64_t end_step, bool until_settled, double ke_threshold_J) {
  const auto t0 = Clock::now();
  const std::int64_t start = sim_->step_count();
  const auto n_total = static_cast<double>(sim_->total_particles());
  auto settled = [&] {
    return sim_->time() > rec_.phase_min_time_s &&
           sim_->energies().kinetic_translational / n_total < ke_threshold_J;
  };
  while (sim_->step_count() < end_step) {
    sim_->store_pair_forces(sample_due(sim_->step_count() + 1));
    sim_->step();
    particle_steps_ += n_total;  // per step: a stop writes run.json from inside this loop
    const std::int64_t step = sim_->step_count();
    auto lap = Clock::now();
    after_step();
    averaging_s_ += seconds_since(lap);
    if (schedule_.snapshot_due(step)) snapshot();
    if (schedule_.observables_due(step)) observe();
    if (until_settled && (step - rec_.phase_start_step) % kSettleCheckEvery == 0 && settled())
      break;
    if (schedule_.checkpoint_due(step)) {
      lap = Clock::now();
      checkpoint();
      output_s_ += seconds_since(lap);
    }
    if (schedule_.interrupt_due(step)) {
      checkpoint();
      writer_->close();
      throw RunInterrupted("run interrupted after step " + std::to_string(step));
    }
    if (schedule_.stop_poll_due(step)) poll_stop_request();
    if (schedule_.progress_check_due(step - start)) print_progress(step - start, end_step, t0);
    if (target_check_due(step) && target_reached()) break;
  }
}

// averaging.target_rel_error is checked every kTargetCheckDegrees of rotation: at whole
// steps from the phase's start, the same on every rank and across restarts.
constexpr double kTargetCheckDegrees = 5.0;

bool Driver::target_check_due(std::int64_t step) const {
  const double target = ctx_.scene.averaging.target_rel_error, omega = ctx_.derived.omega_rad_s;
  if (!avg_ || !(target > 0.0) || avg_->samples() == 0 || !(omega > 0.0)) return false;
  const double degrees_per_step = omega * ctx_.derived.dt_s * 180.0 / std::numbers::pi;
  const auto every =
      std::max<std::int64_t>(1, std::llround(kTargetCheckDegrees / degrees_per_step));
  return (step - rec_.phase_start_step) % every == 0;
}

// Collective: band mu's stated relative error against the target, decided on rank 0 (which
// holds the band centre) for every rank. Once reached, the run ends completed.
bool Driver::target_reached() {
  const ErrorTarget t = current_target();
  int reached = rank_ == 0 && t.reached ? 1 : 0;
  MPI_Bcast(&reached, 1, MPI_INT, 0, ctx_.comm);
  // ended_early_ is set on every rank (the epilog's collective calls depend on it); its words
  // are rank 0's, which holds the band centre.
  if (reached != 0) ended_early_ = "averaging.target_rel_error reached";
  if (reached != 0 && rank_ == 0)
    ended_early_ = fmt::format(
        "averaging.target_rel_error {} reached: band mu's relative error {:.3g} after {:.4g} "
        "degrees of averaging, at {:.4g} degrees of rotation",
        shortest(t.target), t.rel_error, t.window_degrees, drive_angle_deg(*sim_));
  if (reached != 0 && rank_ == 0 && !ctx_.quiet) tellf(stdout, "sbdem: %s\n", ended_early_.c_str());
  return reached != 0;
}

// Degrees of rotation averaged so far.
double Driver::window_degrees() const {
  return std::max(0.0, drive_angle_deg(*sim_) - ctx_.scene.averaging.start_degrees);
}

// Field samples are taken after every sample_every_-th step of the averaged phase (and from
// the start angle on, which after_step checks); only those steps' force passes keep the pair
// forces that the sample reads.
bool Driver::sample_due(std::int64_t step) const {
  return avg_ && (step - rec_.phase_start_step) % sample_every_ == 0;
}

// Every step: a sample for the fields when due; the state guards' figures of the step (agreed
// in the step's own all-reduce) compared with their limits, and the full guard when one is
// over (it names the particle and throws) or when due (warnings, velocities).
void Driver::after_step() {
  const std::int64_t step = sim_->step_count();
  inject_fault(rank_, step);
  if (rec_.phase == Phase::resettle) apply_stiffness_ramp();
  if (sample_due(step)) {
    if (sim_->drive().omega_rad_s == 0.0 ||
        drive_angle_deg(*sim_) >= ctx_.scene.averaging.start_degrees)
      avg_->sample(*sim_, ctx_.comm);
  }
  const StepChecks& checks = sim_->step_checks();
  if (protocol_step(rec_.phase).averaging) track_overlap_peak(checks.max_overlap_m, step);
  const bool over = checks.outside || checks.max_overlap_m > guard_->stop_overlap_m();
  if (!over && !schedule_.full_guard_due(step)) return;
  guard_state(protocol_step(rec_.phase).averaging, checks.max_overlap_m);
}

// The main phase's largest overlap (the step checks' figure, the same on every rank).
void Driver::track_overlap_peak(double overlap_m, std::int64_t step) {
  if (!rec_.overlap_peak) rec_.overlap_peak = OverlapPeak{};
  if (overlap_m > rec_.overlap_peak->max_overlap_m)
    rec_.overlap_peak = OverlapPeak{overlap_m, step};
}

// Collective: a SIGTERM/SIGINT on any rank, or the wall limit on rank 0, stops every rank
// at the same step.
void Driver::poll_stop_request() {
  int why[2] = {stop_signal(), 0};
  const double limit = ctx_.scene.output.wall_limit_s;
  if (rank_ == 0 && limit > 0.0 && seconds_since(stepping_since_) > limit) why[1] = 1;
  MPI_Allreduce(MPI_IN_PLACE, why, 2, MPI_INT, MPI_MAX, ctx_.comm);
  if (why[0] != 0) stop_cleanly(std::string("stopped by ") + signal_name(why[0]));
  if (why[1] != 0)
    stop_cleanly("stopped at the wall limit of " + std::to_string(limit) +
                 " s ([output] wall_limit)");
}

// Collective: every [output] progress_interval of wall time (rank 0's clock), the progress line
// on rank 0: the absolute step (the one counter of the run, across phases and restarts) out of
// the phase's last step.
void Driver::print_progress(std::int64_t done, std::int64_t end_step, Clock::time_point t0) {
  const double every_s = ctx_.scene.output.progress_interval_s;
  int due = rank_ == 0 && !ctx_.quiet && seconds_since(last_print_) >= every_s ? 1 : 0;
  MPI_Bcast(&due, 1, MPI_INT, 0, ctx_.comm);
  if (due == 0) return;
  const double ke = sim_->energies().kinetic_translational;
  const std::string errors = progress_errors();  // collective
  flush_observables();
  last_print_ = Clock::now();
  if (rank_ != 0) return;
  const double wall = seconds_since(t0), rate = static_cast<double>(done) / wall;
  const std::int64_t step = sim_->step_count();
  const double eta = rate > 0 ? static_cast<double>(end_step - step) / rate : 0.0;
  tellf(stdout,
        "[%s] step %lld/%lld  phi %.2f deg  t %.5g s  %.0f steps/s  ETA %.0f s  KE %.4g J%s\n",
        phase_name(rec_.phase), static_cast<long long>(step), static_cast<long long>(end_step),
        drive_angle_deg(*sim_), sim_->time(), rate, eta, ke, errors.c_str());
  std::fflush(stdout);
}

// The averager of the main phase, when the scene has an [averaging] section: the grid spans
// the cell (or the particles' radii for kind "particles") up to the top of the free particles.
// The averager's glued shells, closed (a long loop for fine bins): a stop requested meanwhile
// stops the run cleanly without the averager (the checkpoint of this phase's start holds none,
// and a restart begins the averages again).
void Driver::set_averaging_walls() {
  try {
    avg_->set_walls(*sim_, ctx_.comm, [] { return stop_signal() != 0; });
  } catch (const WallsStopped&) {
    avg_.reset();
    stop_cleanly(std::string("stopped by ") + signal_name(stop_signal()) +
                 " while the averages' glued shells were closed");
  }
}

void Driver::start_averaging() {
  const AveragingSpec& a = ctx_.scene.averaging;
  if (!a.enabled || avg_) return;
  const ParticleStore& ps = sim_->particles();
  double top = 0.0, r_lo = 1e300, r_hi = 0.0;
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    if (ps.motion[k] != static_cast<std::uint8_t>(Motion::free)) continue;
    top = std::max(top, ps.position[k].z + ps.radius[k]);
    const double r = std::hypot(ps.position[k].x, ps.position[k].y);
    r_lo = std::min(r_lo, r - ps.radius[k]), r_hi = std::max(r_hi, r + ps.radius[k]);
  }
  AveragerConfig c;
  const bool cell = ctx_.scene.kind == SceneKind::split_bottom;
  c.r_inner_m = cell ? ctx_.scene.geometry.r_inner_m : std::max(0.0, -sim_->domain().max(-r_lo));
  c.r_outer_m = cell ? ctx_.scene.geometry.r_outer_m : sim_->domain().max(r_hi);
  c.sector_degrees = cell ? ctx_.scene.geometry.sector_degrees : 360.0;
  c.dr_m = a.dr_m, c.dz_m = a.dz_m;
  c.z_top_m = sim_->domain().max(top) + 2.0 * a.dz_m;
  c.diameter_mean_m = 2.0 * ctx_.derived.radius_mean_m;
  c.density_kg_m3 = ctx_.scene.material.density_kg_m3;
  c.stiffness_N_m = ctx_.derived.contact.k_n;  // the law's (equivalent) linear k_n
  c.binning = a.binning == AveragingSpec::Binning::centre   ? Binning::centre
              : a.binning == AveragingSpec::Binning::branch ? Binning::branch
                                                            : Binning::volume;
  c.min_bulk_fraction = a.min_bulk_fraction;
  c.gravity_z_m_s2 = std::max(0.0, -ctx_.scene.gravity_m_s2.z);
  c.wall_margin_m = a.wall_margin_m.value_or(0.0);  // 0: one mean diameter
  c.error_subsectors = a.error_subsectors
                           ? static_cast<int>(*a.error_subsectors)
                           : auto_error_subsectors(c.sector_degrees * std::numbers::pi / 180.0,
                                                   c.r_inner_m, c.r_outer_m, c.diameter_mean_m);
  avg_ = std::make_unique<ToroidalAverager>(c);
  sample_every_ = std::max<std::int64_t>(1, interval_steps(a.interval_s, ctx_.derived.dt_s));
  const bool continued = ctx_.restart != nullptr && !ctx_.restart->extra.empty() &&
                         !ctx_.new_window && avg_->restore(ctx_.restart->extra, ctx_.comm);
  if (!continued) set_averaging_walls();  // the glued shells as they are now
  if (ctx_.new_window && ctx_.restart != nullptr)
    avg_->set_window_note("a new window begun on the restart from " + ctx_.restart->path +
                          " at step " + std::to_string(sim_->step_count()) +
                          " (--new-window: its " +
                          std::to_string(samples_averaged(ctx_.restart->extra)) +
                          " earlier samples discarded), from averaging.start_degrees on");
}

// During a stiffness ramp: the contact law of the next step. The ramp changes the elastic
// energy outside the energy ledger, so the balance starts again when it ends.
void Driver::apply_stiffness_ramp() {
  if (!rec_.stiffness_ramp || rec_.phase != Phase::resettle) return;
  const StiffnessRamp& ramp = *rec_.stiffness_ramp;
  const double t_next = sim_->time() + ctx_.derived.dt_s;
  sim_->set_contact_params(ramp.contact_at(ctx_.derived.contact, t_next));
  if (ramp.fraction(sim_->time()) < 1.0 && ramp.fraction(t_next) >= 1.0) begin_energy_balance();
}

bool Driver::in_stiffness_ramp() const {
  return rec_.stiffness_ramp && rec_.phase == Phase::resettle &&
         rec_.stiffness_ramp->active(sim_->time());
}

// The energy balance of the phase that starts now (the engine's ledger cleared).
void Driver::begin_energy_balance() {
  sim_->reset_energy_ledger();
  rec_.energy_start = sim_->energy_start();
}

// A restart continues the checkpoint's balance: its ledger (a sum over the writing ranks)
// goes to rank 0, the other ranks start from zero.
void Driver::restore_energy_balance() {
  if (!rec_.energy_start || !rec_.energy_ledger) {
    begin_energy_balance();
    return;
  }
  sim_->restore_energy_ledger(rank_ == 0 ? *rec_.energy_ledger : EnergyLedger{},
                              *rec_.energy_start);
}

// Collective: the full state guard (throws RunFailure), its warnings printed on rank 0.
void Driver::guard_state(bool warn, double known_overlap_m) {
  for (const std::string& w : guard_->check(*sim_, warn, known_overlap_m))
    if (rank_ == 0) tellf(stderr, "sbdem: warning: %s\n", w.c_str());
}

// A requested stop: everything written as at the end of a run (checkpoint of this step,
// snapshot, fields so far, run.json saying so), then RunStopped with the restart command.
void Driver::stop_cleanly(const std::string& why) {
  stopped_ = why;
  epilog();
  throw RunStopped(why + " at step " + std::to_string(sim_->step_count()) +
                   " (t = " + std::to_string(sim_->time()) +
                   " s); outputs are consistent. Continue with: " + restart_command());
}

// ---------------------------------------------------------------- epilog

void Driver::epilog() {
  checkpoint();
  flush_observables();
  snapshot();
  writer_->close();
  write_fields();
  write_run_json();
  const std::string more = target_continuation();
  if (rank_ == 0 && !ctx_.quiet && !more.empty()) tellf(stdout, "sbdem: %s\n", more.c_str());
  if (rank_ == 0 && !ctx_.quiet && stopped_.empty())
    tellf(stdout, "sbdem: done: %lld particles, %lld steps, %.1f s wall; outputs in %s\n",
          static_cast<long long>(sim_->total_particles()),
          static_cast<long long>(sim_->step_count()), seconds_since(t0_), ctx_.out_dir.c_str());
}

// Collective: what can still be written of a failed run. Writing may fail too (the failure may
// be a full disk): then the reason goes to stderr and the run still ends with exit 1.
void Driver::fail(const std::string& why) {
  failed_ = why;
  try {
    if (writer_) writer_->close();
    flush_observables();
    if (sim_ && writer_) write_run_json();
  } catch (const RunFailure& again) {
    if (rank_ == 0)
      tellf(stderr, "sbdem: after the failure, run.json could not be written: %s\n", again.what());
  }
}

}  // namespace sbdem
