// The run driver: prolog (initial state: fresh, from a prepared packing, or from a
// checkpoint; outputs opened), loop (phases of steps with the progress line, snapshots and
// checkpoints), epilog (final checkpoint and snapshot, run.json).
// Scenes of kind "particles" have one phase, "run". "split_bottom" has the protocol of
// SPEC 3: "settle" frictionless under gravity, glue the wall shells (then prepared.h5 is
// written), "shear" with friction on and the drive started. A run that starts from a
// prepared packing skips fill and settle; when the packing was settled with another g or
// k_n it first runs "resettle" (frictionless, glued particles kept, same KE criterion).
// Every phase is resumable: a checkpoint records the phase, the step it began at and the
// protocol numbers so far, and every cadence (KE checks, snapshots, checkpoints) counts
// global steps from fixed origins, so a restarted run takes the same decisions at the same
// steps as the uninterrupted one and ends at the same final step.
// A bed that did not meet the settling criterion ends the run (RunFailure) unless
// [preparation] allow_unsettled; a packing from a LAMMPS data file settles like a fill.
// State guards: the engine's per-step figures are compared after every step, the full check
// runs when one is over its limit, every kGuardEvery steps, at the end of every phase and
// before every checkpoint. A RunFailure (collective) writes run.json saying why ("failed",
// "last_good_checkpoint") and leaves checkpoint.h5 as it was.
// Outputs: checkpoint.h5 at the start of every phase, every [output] checkpoint_interval of
// simulated time and at the end; prepared.h5 after glue (or after resettle); particles.h5 (a
// restarted run appends to it, from the checkpoint's step on, so it holds one series; only
// when the file there cannot be continued does it write particles_restart_STEP.h5 instead);
// run.json at the end (rewritten by a restart, with "restarted_from"). Averaging
// accumulators go into checkpoints through extra_arrays().
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <memory>
#include <numbers>
#include <utility>

#include "sbdem/app/commands.hpp"
#include "sbdem/app/guards.hpp"
#include "sbdem/app/report.hpp"
#include "sbdem/app/signals.hpp"
#include "sbdem/averaging/toroidal.hpp"
#include "sbdem/geometry/split_bottom.hpp"
#include "sbdem/io/checkpoint.hpp"
#include "sbdem/io/h5md.hpp"
#include "sbdem/io/scene_schema.hpp"

namespace sbdem {

namespace {

namespace fs = std::filesystem;

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

constexpr std::int64_t kSettleCheckEvery = 200;    // steps between KE checks while settling
constexpr std::int64_t kGuardEvery = 200;          // steps between state guard checks
constexpr std::int64_t kStopCheckEvery = 20;       // steps between polls of stop requests
constexpr double kResettleMinContactTimes = 50.0;  // resettle runs at least this many t_c
constexpr double kRampContactTimes = 50.0;  // stiffness ramp: this many t_c of the old k_n

// Steps of a simulated-time interval (0: never).
std::int64_t interval_steps(double interval_s, double dt_s) {
  return interval_s > 0.0 ? std::max<std::int64_t>(1, std::llround(interval_s / dt_s)) : 0;
}

// ---------------------------------------------------------------- protocol record

// What the protocol has done so far, beyond the engine state: kept in every checkpoint
// (/protocol) so a continued run reports and decides exactly as the uninterrupted one.
struct ProtocolRecord {
  std::string phase = "run";          // settle | resettle | shear | run
  std::int64_t phase_start_step = 0;  // step at which phase began
  double phase_min_time_s = 0.0;      // settle/resettle: KE criterion counts after this time, s
  std::vector<double> settle;    // {steps, simulated_s, ke_per_particle_J, threshold_J, settled}
  std::vector<double> resettle;  // same layout (runs from a packing with other g or k_n)
  std::vector<double> packing;   // {fill_height_m, packing_fraction_bulk, glued: inner, outer,
                                 //  bottom_static, bottom_rotating}
  std::vector<double> energy_initial;  // J {kin. transl., kin. rot., gravity, elastic} at the
                                       // start of the main phase
  std::vector<double> stiffness_ramp;  // resettle into stiffer contacts: {old k_n N/m, start
                                       // time s, duration s}
  std::vector<double> energy_start;    // J, same layout, at the start of the current phase
  std::vector<double> energy_ledger;   // the engine's ledger summed over ranks: {damping,
                                       // sliding, walls} J, their rates at the step (W)
  std::vector<double> imported;        // {atoms}: the bed is a LAMMPS data file's packing

  NamedArrays arrays(double dt_s) const {
    NamedArrays a{{"dt_s", {dt_s}}, {"phase_min_time_s", {phase_min_time_s}}};
    for (const auto& [name, v] :
         {std::pair<const char*, const std::vector<double>&>{"settle", settle},
          {"resettle", resettle},
          {"packing", packing},
          {"energy_initial", energy_initial},
          {"stiffness_ramp", stiffness_ramp},
          {"energy_start", energy_start},
          {"energy_ledger", energy_ledger},
          {"imported", imported}})
      if (!v.empty()) a.emplace_back(name, v);
    return a;
  }
  void restore(const Checkpoint& c) {
    phase = c.info.phase;
    phase_start_step = c.info.phase_start_step;
    auto get = [&](const char* name) {
      const std::vector<double>* v = find_array(c.protocol, name);
      return v ? *v : std::vector<double>{};
    };
    const std::vector<double> t = get("phase_min_time_s");
    phase_min_time_s = t.empty() ? 0.0 : t[0];
    settle = get("settle");
    resettle = get("resettle");
    packing = get("packing");
    energy_initial = get("energy_initial");
    stiffness_ramp = get("stiffness_ramp");
    energy_start = get("energy_start");
    energy_ledger = get("energy_ledger");
    imported = get("imported");
  }
};

JsonValue settle_json(const std::vector<double>& s) {
  JsonValue j = JsonValue::object();
  j.set("steps", static_cast<std::int64_t>(s.at(0))).set("simulated_s", s.at(1));
  j.set("ke_per_particle_J", s.at(2)).set("threshold_J", s.at(3));
  j.set("criterion",
        "mean KE per particle < settle_ke_fraction * E, E = m g d (m (d/t_c)^2 at g = 0)");
  j.set("settled", s.at(4) != 0.0);
  return j;
}

JsonValue packing_json(const std::vector<double>& p) {
  JsonValue j = JsonValue::object();
  j.set("fill_height_m", p.at(0)).set("packing_fraction_bulk", p.at(1));
  j.set("glued_inner", static_cast<std::int64_t>(p.at(2)));
  j.set("glued_outer", static_cast<std::int64_t>(p.at(3)));
  j.set("glued_bottom_static", static_cast<std::int64_t>(p.at(4)));
  j.set("glued_bottom_rotating", static_cast<std::int64_t>(p.at(5)));
  return j;
}

Energies energies_of(const std::vector<double>& e) {
  if (e.size() != 4) return {};
  return {e[0], e[1], e[2], e[3]};
}

// ---------------------------------------------------------------- stepping a phase

// Steps a phase, printing progress on rank 0 about every 2 s, writing snapshots and
// checkpoints at their global-step cadence.
class PhaseRunner {
 public:
  PhaseRunner(const RunContext& ctx, Simulation& sim, ParticleSnapshotWriter& writer,
              std::function<void()> checkpoint, std::function<void()> after_step,
              std::function<void(const std::string&)> stop,
              std::function<std::string()> progress_errors)
      : ctx_(ctx),
        sim_(sim),
        writer_(writer),
        checkpoint_(std::move(checkpoint)),
        after_step_(std::move(after_step)),
        stop_(std::move(stop)),
        progress_errors_(std::move(progress_errors)) {
    snapshot_every_ = interval_steps(ctx.scene.output.snapshot_interval_s, sim.config().dt_s);
    checkpoint_every_ = interval_steps(ctx.scene.output.checkpoint_interval_s, sim.config().dt_s);
    MPI_Comm_rank(ctx.comm, &rank_);
  }
  // Steps until end_step, or until stop() says so; stop() is asked every check_every steps
  // counted from origin_step. A checkpoint is not written at the step where stop() ends the
  // phase (that state continues in the next phase, which a restart must not skip).
  template <class Stop>
  void run(const char* phase, std::int64_t end_step, std::int64_t origin_step,
           std::int64_t check_every, Stop stop) {
    const auto t0 = Clock::now();
    const std::int64_t start = sim_.step_count();
    while (sim_.step_count() < end_step) {
      sim_.step();
      const std::int64_t step = sim_.step_count();
      auto lap = Clock::now();
      after_step_();
      averaging_s_ += seconds_since(lap);
      if (snapshot_every_ > 0 && step % snapshot_every_ == 0) snapshot();
      if (check_every > 0 && (step - origin_step) % check_every == 0 && stop()) break;
      if (checkpoint_every_ > 0 && step % checkpoint_every_ == 0) {
        lap = Clock::now();
        checkpoint_();
        output_s_ += seconds_since(lap);
      }
      if (ctx_.interrupt_at_step >= 0 && step >= ctx_.interrupt_at_step) interrupt();
      if (step % kStopCheckEvery == 0) poll_stop_request();
      if ((step - start) % 50 == 0 && progress_due())
        print_progress(phase, step - start, end_step - start, t0);
    }
    particle_steps_ += static_cast<double>(sim_.step_count() - start) *
                       static_cast<double>(sim_.total_particles());
  }
  void snapshot() {
    if (writer_.snapshots_written() > 0 && last_snapshot_step_ == sim_.step_count()) return;
    const auto t0 = Clock::now();
    writer_.write(sim_.particles(), sim_.step_count(), sim_.time());
    last_snapshot_step_ = sim_.step_count();
    output_s_ += seconds_since(t0);
  }
  double particle_steps() const { return particle_steps_; }
  // s, this rank: averaging samples and state guards after each step; snapshots and
  // checkpoints written while stepping.
  double averaging_seconds() const { return averaging_s_; }
  double output_seconds() const { return output_s_; }

 private:
  // Collective: a SIGTERM/SIGINT on any rank, or the wall limit on rank 0, stops every rank
  // at the same step.
  void poll_stop_request() {
    int why[2] = {stop_signal(), 0};
    const double limit = ctx_.scene.output.wall_limit_s;
    if (rank_ == 0 && limit > 0.0 && seconds_since(started_) > limit) why[1] = 1;
    MPI_Allreduce(MPI_IN_PLACE, why, 2, MPI_INT, MPI_MAX, ctx_.comm);
    if (why[0] != 0) stop_(std::string("stopped by ") + signal_name(why[0]));
    if (why[1] != 0) stop_("stopped at the wall limit of " + std::to_string(limit) + " s ([output] wall_limit)");
  }
  [[noreturn]] void interrupt() {
    checkpoint_();
    writer_.close();
    throw RunInterrupted("run interrupted after step " + std::to_string(sim_.step_count()));
  }
  bool progress_due() {
    int due = 0;
    if (rank_ == 0 && !ctx_.quiet && seconds_since(last_print_) > 2.0) due = 1;
    MPI_Bcast(&due, 1, MPI_INT, 0, ctx_.comm);
    return due != 0;
  }
  void print_progress(const char* phase, std::int64_t done, std::int64_t n, Clock::time_point t0) {
    const double ke = sim_.energies().kinetic_translational;
    const std::string errors = progress_errors_();  // collective
    last_print_ = Clock::now();
    if (rank_ != 0) return;
    const double wall = seconds_since(t0), rate = static_cast<double>(done) / wall;
    const double eta = rate > 0 ? static_cast<double>(n - done) / rate : 0.0;
    const double phi = sim_.drive().angle_rad(sim_.time()) * 180.0 / std::numbers::pi;
    std::printf(
        "[%s] step %lld/%lld  phi %.2f deg  t %.5g s  %.0f steps/s  ETA %.0f s  KE %.4g J%s\n",
        phase, static_cast<long long>(done), static_cast<long long>(n), phi, sim_.time(), rate, eta,
        ke, errors.c_str());
    std::fflush(stdout);
  }

  const RunContext& ctx_;
  Simulation& sim_;
  ParticleSnapshotWriter& writer_;
  std::function<void()> checkpoint_;
  std::function<void()> after_step_;  // averaging samples and state guards
  std::function<void(const std::string&)> stop_;  // checkpoint, close, throw RunStopped
  std::function<std::string()> progress_errors_;  // collective; the text for rank 0
  Clock::time_point started_ = Clock::now();
  std::int64_t snapshot_every_ = 0;
  std::int64_t checkpoint_every_ = 0;
  std::int64_t last_snapshot_step_ = -1;
  double particle_steps_ = 0.0;
  double averaging_s_ = 0.0, output_s_ = 0.0;
  int rank_ = 0;
  Clock::time_point last_print_ = Clock::now();
};

// ---------------------------------------------------------------- initial states

// Engine setup of a phase: friction, walls (the rotating ones move at omega).
EngineConfig phase_config(const RunContext& ctx, bool friction) {
  EngineConfig cfg = engine_config(ctx.scene, ctx.derived);
  cfg.friction = friction;
  return cfg;
}

std::vector<Wall> phase_walls(const RunContext& ctx, double omega_rad_s) {
  if (ctx.scene.kind == SceneKind::particles) return particles_scene_state(ctx.scene).walls;
  return split_bottom_walls(ctx.scene.geometry, omega_rad_s);
}

std::unique_ptr<Simulation> fresh_simulation(const RunContext& ctx) {
  if (ctx.scene.kind == SceneKind::particles) {
    InitialState st = particles_scene_state(ctx.scene);
    return std::make_unique<Simulation>(ctx.comm,
                                        phase_config(ctx, ctx.scene.material.friction > 0.0),
                                        std::move(st.particles), std::move(st.walls));
  }
  const DerivedParameters& d = ctx.derived;
  const std::int64_t count = split_bottom_count(ctx.scene, d.radius_min_m, d.radius_max_m);
  ParticleStore ps = fill_split_bottom(ctx.scene, d.radius_min_m, d.radius_max_m, count,
                                       [] { return stop_signal() != 0; });
  int cut = static_cast<std::int64_t>(ps.size()) < count ? 1 : 0;  // a stop came during the fill
  MPI_Allreduce(MPI_IN_PLACE, &cut, 1, MPI_INT, MPI_MAX, ctx.comm);
  if (cut != 0)
    throw RunStopped(std::string("stopped by ") + signal_name(stop_signal()) +
                     " while filling the cell, before the first step: there is nothing to continue "
                     "from (no checkpoint was written); run the command again");
  return std::make_unique<Simulation>(ctx.comm, phase_config(ctx, false), std::move(ps),
                                      phase_walls(ctx, 0.0));
}

// [preparation] packing as a LAMMPS data file: its particles instead of the fill, at rest
// unless the file gives velocities, all free, ids in the file's id order.
std::unique_ptr<Simulation> imported_simulation(const RunContext& ctx) {
  return std::make_unique<Simulation>(ctx.comm, phase_config(ctx, false), ctx.imported->particles,
                                      phase_walls(ctx, 0.0));
}

// The engine continuing a checkpoint (or a packing) with the given friction and walls. No
// force is recomputed: the stored accelerations and springs are the state.
std::unique_ptr<Simulation> continued_simulation(const RunContext& ctx, const Checkpoint& c,
                                                 bool friction, double walls_omega_rad_s) {
  RestartState rs = restart_state(c);
  if (rs.drive.omega_rad_s != 0.0) rs.drive.spinup_s = ctx.derived.spinup_s;
  return std::make_unique<Simulation>(ctx.comm, phase_config(ctx, friction), c.particles,
                                      phase_walls(ctx, walls_omega_rad_s), rs);
}

// Did the packing's own scene settle under other gravity or stiffness than this scene?
bool packing_needs_resettle(const RunContext& ctx, const Scene& own) {
  const Vec3 g0 = own.gravity_m_s2, g1 = ctx.scene.gravity_m_s2;
  return !(g0 == g1) || own.material.stiffness_N_m != ctx.scene.material.stiffness_N_m;
}

// The contact law a fraction f in [0, 1] through a stiffness ramp from k_old to target.k_n:
// k_n grows geometrically, k_t with it, and the dashpots as sqrt(k) (same restitution). At
// f = 1 it is target exactly.
ContactParams ramped_contact(const ContactParams& target, double k_old_N_m, double f) {
  if (f >= 1.0) return target;
  const double s = k_old_N_m * std::pow(target.k_n / k_old_N_m, std::max(f, 0.0)) / target.k_n;
  ContactParams c = target;
  c.k_n *= s, c.k_t *= s;
  c.eta_n *= std::sqrt(s), c.eta_t *= std::sqrt(s);
  return c;
}

// Packing fraction of the free particles below the fill height (over the wedge annulus).
std::vector<double> packing_numbers(const RunContext& ctx, const Simulation& sim,
                                    const GlueCounts& glued) {
  const GeometrySpec& g = ctx.scene.geometry;
  const ParticleStore& ps = sim.particles();
  double zmax = 0.0, volume = 0.0;
  for (std::size_t k = 0; k < ps.n_owned; ++k)
    zmax = std::max(zmax, ps.position[k].z + ps.radius[k]);
  zmax = sim.domain().max(zmax);
  // Bulk region: away from the walls by twice the glued shell, from the surface by two diameters.
  const double shell = 2.0 * ctx.derived.radius_mean_m * ctx.scene.preparation.shell_radii;
  const double r0 = g.r_inner_m + shell, r1 = g.r_outer_m - shell, z0 = shell,
               z1 = zmax - 4.0 * ctx.derived.radius_mean_m;
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    const Vec3 x = ps.position[k];
    const double r = std::hypot(x.x, x.y);
    if (r > r0 && r < r1 && x.z > z0 && x.z < z1)
      volume += 4.0 / 3.0 * std::numbers::pi * std::pow(ps.radius[k], 3);
  }
  volume = sim.domain().sum(volume);
  const double wedge = g.sector_degrees * std::numbers::pi / 180.0;
  const double region = 0.5 * wedge * (r1 * r1 - r0 * r0) * std::max(0.0, z1 - z0);
  const Domain& dm = sim.domain();
  return {zmax,
          region > 0 ? volume / region : 0.0,
          static_cast<double>(dm.sum(glued.inner)),
          static_cast<double>(dm.sum(glued.outer)),
          static_cast<double>(dm.sum(glued.bottom_static)),
          static_cast<double>(dm.sum(glued.bottom_rotating))};
}

// ---------------------------------------------------------------- the driver

class Driver {
 public:
  explicit Driver(const RunContext& ctx) : ctx_(ctx) { MPI_Comm_rank(ctx.comm, &rank_); }

  void prolog();
  void loop();
  void epilog();
  // Collective, after a RunFailure: snapshots closed, run.json saying why; the last good
  // checkpoint is left as it is.
  void fail(const std::string& why);

 private:
  void start_from_checkpoint(const Checkpoint& c);
  void start_from_packing(const Checkpoint& p);
  void start_from_import();
  void start_fresh();
  void begin_phase();
  void guard_state(bool warn, double known_overlap_m = 0.0);
  void end_settling(const char* name, bool settled);
  std::string restart_command() const;
  JsonValue protocol_json() const;
  void settle_phase(const char* name, std::vector<double>& report);
  void glue_and_prepare();
  void enter_shear();
  void main_phase();
  void write_state(const std::string& file, const std::string& phase);
  void checkpoint();
  void write_run_json();
  JsonValue phase_seconds_json() const;
  JsonValue grid_json() const;
  JsonValue phase_seconds_over_ranks_json() const;
  std::array<double, 8> phase_seconds_here() const;
  JsonValue decomposition_json() const;
  void report_decomposition() const;
  std::string snapshot_file(SnapshotFileOptions& opt) const;
  std::string out(const std::string& name) const {
    return (fs::path(ctx_.out_dir) / name).string();
  }
  NamedArrays extra_arrays() const;
  void after_step();
  void begin_energy_balance();
  void apply_stiffness_ramp();
  bool in_stiffness_ramp() const;
  void restore_energy_balance();
  std::string progress_errors() const;
  BandCentre current_band_centre() const;
  JsonValue errors_json(const EnergyBalance& b, const ContactStats& cs) const;
  void start_averaging();
  void write_fields();
  [[noreturn]] void stop_cleanly(const std::string& why);

  const RunContext& ctx_;
  int rank_ = 0;
  Clock::time_point t0_ = Clock::now();
  std::unique_ptr<Simulation> sim_;
  std::unique_ptr<ParticleSnapshotWriter> writer_;
  std::unique_ptr<PhaseRunner> runner_;
  std::unique_ptr<ToroidalAverager> avg_;  // only when the scene asks for fields
  std::int64_t sample_every_ = 0;
  std::unique_ptr<StateGuard> guard_;
  std::string stopped_;  // why the run stopped early on request ("" when it did not)
  std::string failed_;   // why the run failed (a guard, an unsettled bed; "" when it did not)
  ProtocolRecord rec_;
  std::int64_t last_checkpoint_step_ = -1;
  std::string last_checkpoint_phase_;
  bool wrote_prepared_ = false;
};

// The particles file's /parameters: the scene as run and where the run comes from.
std::vector<std::pair<std::string, std::string>> snapshot_parameters(const RunContext& ctx) {
  std::vector<std::pair<std::string, std::string>> p = {
      {"scene", scene_as_run_text(ctx.scene)},
      {"scene_file", ctx.scene.source_path},
      {"sbdem_version", std::string(kBuildVersion) + " (git " + kBuildGitDescribe + ")"}};
  if (ctx.provenance != nullptr) {
    std::string line;
    for (const std::string& a : ctx.provenance->command_line) line += (line.empty() ? "" : " ") + a;
    p.emplace_back("command_line", line);
    p.emplace_back("started", ctx.provenance->started);
  }
  return p;
}

// Where a continued run's snapshots go: appended to particles.h5 (one series), a new
// particles.h5 when the output directory has none, or, when the one there cannot be continued
// (written by an earlier version, unreadable after a crash), particles_restart_STEP.h5.
std::string Driver::snapshot_file(SnapshotFileOptions& opt) const {
  const std::string name = "particles.h5";
  if (ctx_.restart == nullptr) return name;
  int exists = rank_ == 0 && fs::exists(out(name)) ? 1 : 0;
  std::string problem;
  if (exists != 0) problem = snapshot_append_problem(out(name), sim_->total_particles());
  MPI_Bcast(&exists, 1, MPI_INT, 0, ctx_.comm);
  int length = static_cast<int>(problem.size());
  MPI_Bcast(&length, 1, MPI_INT, 0, ctx_.comm);
  problem.resize(static_cast<std::size_t>(length));
  MPI_Bcast(problem.data(), length, MPI_CHAR, 0, ctx_.comm);
  if (exists == 0) return name;
  if (problem.empty()) {
    opt.append_from_step = ctx_.restart->info.step;
    return name;
  }
  const std::string other = "particles_restart_" + std::to_string(ctx_.restart->info.step) + ".h5";
  if (rank_ == 0)
    std::fprintf(stderr,
                 "sbdem: warning: cannot continue the snapshots of %s (%s); they go to %s\n",
                 out(name).c_str(), problem.c_str(), other.c_str());
  return other;
}

void Driver::prolog() {
  if (rank_ == 0) fs::create_directories(ctx_.out_dir);
  MPI_Barrier(ctx_.comm);
  if (ctx_.restart != nullptr) {
    start_from_checkpoint(*ctx_.restart);
  } else if (ctx_.packing != nullptr) {
    start_from_packing(*ctx_.packing);
  } else if (ctx_.imported != nullptr) {
    start_from_import();
  } else {
    start_fresh();
  }
  report_decomposition();
  SnapshotFileOptions snap;
  snap.author = run_author(ctx_.scene);
  snap.parameters = snapshot_parameters(ctx_);
  const std::string snapshots = snapshot_file(snap);
  writer_ = std::make_unique<ParticleSnapshotWriter>(out(snapshots), ctx_.comm,
                                                     sim_->total_particles(), snap);
  const GuardLimits limits = guard_limits(ctx_.scene, ctx_.derived);
  guard_ = std::make_unique<StateGuard>(limits, 2.0 * ctx_.derived.radius_mean_m);
  sim_->set_particle_bounds(particle_bounds(limits));
  runner_ = std::make_unique<PhaseRunner>(
      ctx_, *sim_, *writer_, [this] { checkpoint(); }, [this] { after_step(); },
      [this](const std::string& why) { stop_cleanly(why); }, [this] { return progress_errors(); });
  if (rec_.phase == "shear" || rec_.phase == "run") start_averaging();  // restart into it
  runner_->snapshot();
  if (ctx_.restart == nullptr && rec_.phase != "prepared") begin_phase();
}

// A phase begins: its state is guarded and checkpointed, so a run that fails later keeps a
// good checkpoint of this phase at least (a restart continues from it).
void Driver::begin_phase() {
  guard_state(false);
  checkpoint();
}

// Collective: the full state guard (throws RunFailure), its warnings printed on rank 0.
void Driver::guard_state(bool warn, double known_overlap_m) {
  for (const std::string& w : guard_->check(*sim_, warn, known_overlap_m))
    if (rank_ == 0) std::fprintf(stderr, "sbdem: warning: %s\n", w.c_str());
}

// Test hook: SBDEM_FAULT_INJECT="RANK:STEP" makes that rank throw after that step, as a
// failing node or a bug would (tests/scripts/robustness.sh checks the job ends at once).
void inject_fault(int rank, std::int64_t step) {
  static const char* spec = std::getenv("SBDEM_FAULT_INJECT");
  if (spec == nullptr) return;
  int fault_rank = -1;
  long long fault_step = -1;
  if (std::sscanf(spec, "%d:%lld", &fault_rank, &fault_step) == 2 && rank == fault_rank && step == fault_step)
    throw std::runtime_error("injected fault (SBDEM_FAULT_INJECT) at step " + std::to_string(step));
}

// Every step: a sample for the fields when due; the state guards' figures of the step (agreed
// in the step's own all-reduce) compared with their limits, and the full guard when one is
// over (it names the particle and throws) or every kGuardEvery steps (warnings, velocities).
void Driver::after_step() {
  const std::int64_t step = sim_->step_count();
  inject_fault(rank_, step);
  if (rec_.phase == "resettle") apply_stiffness_ramp();
  if (avg_ && (step - rec_.phase_start_step) % sample_every_ == 0) {
    const double phi_deg = sim_->drive().angle_rad(sim_->time()) * 180.0 / std::numbers::pi;
    if (sim_->drive().omega_rad_s == 0.0 || phi_deg >= ctx_.scene.averaging.start_degrees)
      avg_->sample(*sim_, ctx_.comm);
  }
  const StepChecks& checks = sim_->step_checks();
  const bool over = checks.outside || checks.max_overlap_m > guard_->stop_overlap_m();
  if (!over && step % kGuardEvery != 0) return;
  guard_state(rec_.phase == "shear" || rec_.phase == "run", checks.max_overlap_m);
}

// The averager of the main phase, when the scene has an [averaging] section: the grid spans
// the cell (or the particles' radii for kind "particles") up to the top of the free particles.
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
  c.stiffness_N_m = ctx_.scene.material.stiffness_N_m;
  c.binning = a.binning == "centre"   ? Binning::centre
              : a.binning == "branch" ? Binning::branch
                                      : Binning::volume;
  c.min_bulk_fraction = a.min_bulk_fraction;
  c.wall_margin_m = a.wall_margin_m.value_or(0.0);  // 0: one mean diameter
  avg_ = std::make_unique<ToroidalAverager>(c);
  sample_every_ = std::max<std::int64_t>(1, interval_steps(a.interval_s, ctx_.derived.dt_s));
  const bool continued = ctx_.restart != nullptr && !ctx_.restart->extra.empty() &&
                         avg_->restore(ctx_.restart->extra, ctx_.comm);
  if (!continued) avg_->set_walls(*sim_, ctx_.comm);  // the glued shells as they are now
}

// During a stiffness ramp: the contact law of the next step. The ramp changes the elastic
// energy outside the energy ledger, so the balance starts again when it ends.
void Driver::apply_stiffness_ramp() {
  if (rec_.stiffness_ramp.size() != 3 || rec_.phase != "resettle") return;
  const double t_next = sim_->time() + ctx_.derived.dt_s;
  const double f = (t_next - rec_.stiffness_ramp[1]) / rec_.stiffness_ramp[2];
  const double f_now = (sim_->time() - rec_.stiffness_ramp[1]) / rec_.stiffness_ramp[2];
  sim_->set_contact_params(ramped_contact(ctx_.derived.contact, rec_.stiffness_ramp[0], f));
  if (f_now < 1.0 && f >= 1.0) begin_energy_balance();
}

bool Driver::in_stiffness_ramp() const {
  return rec_.stiffness_ramp.size() == 3 && rec_.phase == "resettle" &&
         sim_->time() < rec_.stiffness_ramp[1] + rec_.stiffness_ramp[2];
}

// The energy balance of the phase that starts now (the engine's ledger cleared).
void Driver::begin_energy_balance() {
  sim_->reset_energy_ledger();
  const Energies& e = sim_->energy_start();
  rec_.energy_start = {e.kinetic_translational, e.kinetic_rotational, e.potential_gravity,
                       e.elastic};
}

// A restart continues the checkpoint's balance: its ledger (a sum over the writing ranks)
// goes to rank 0, the other ranks start from zero.
void Driver::restore_energy_balance() {
  if (rec_.energy_start.size() != 4 || rec_.energy_ledger.size() != 6) {
    begin_energy_balance();
    return;
  }
  EnergyLedger l;
  if (rank_ == 0) {
    const std::vector<double>& v = rec_.energy_ledger;
    l = {v[0], v[1], v[2], v[3], v[4], v[5]};
  }
  sim_->restore_energy_ledger(l, energies_of(rec_.energy_start));
}

// Collective: the progress line's error figures (text on rank 0).
std::string Driver::progress_errors() const {
  // (The ramp's state is the same on every rank: all skip the collective figures together.)
  if (in_stiffness_ramp()) return rank_ == 0 ? "  Ebal n/a (stiffness ramp)" : "";
  const EnergyBalance b = sim_->energy_balance();
  const BandCentre band = current_band_centre();
  return rank_ == 0 ? sbdem::progress_errors(b, avg_ ? &band : nullptr) : std::string();
}

// Collective: the band centre of the fields averaged so far (on rank 0; empty elsewhere).
BandCentre Driver::current_band_centre() const {
  if (!avg_ || avg_->samples() == 0) return {};
  return avg_->band_centre(ctx_.comm);
}

// Collective: run.json's "errors", the run's own accuracy figures beside its cost.
JsonValue Driver::errors_json(const EnergyBalance& b, const ContactStats& cs) const {
  JsonValue j = JsonValue::object();
  j.set("energy_balance_relative_error", b.relative_error());
  j.set("max_overlap_over_mean_diameter", cs.max_overlap_m / (2.0 * ctx_.derived.radius_mean_m));
  j.set("steps_per_contact_smallest_pair", ctx_.derived.steps_per_contact_min);
  if (avg_) j.set("band_centre", band_centre_json(current_band_centre()));
  return j;
}

NamedArrays Driver::extra_arrays() const {
  return avg_ ? avg_->checkpoint_arrays(ctx_.comm) : NamedArrays{};
}

// A requested stop: everything written as at the end of a run (checkpoint of this step,
// snapshot, fields so far, run.json saying so), then RunStopped with the restart command.
void Driver::stop_cleanly(const std::string& why) {
  stopped_ = why;
  epilog();
  std::string msg = why + " at step " + std::to_string(sim_->step_count()) +
                    " (t = " + std::to_string(sim_->time()) +
                    " s); outputs are consistent. Continue with: " + restart_command();
  throw RunStopped(msg);
}

// A word for a POSIX shell: as it is when it is plain, else in single quotes.
std::string shell_word(const std::string& w) {
  if (!w.empty() && w.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                        "0123456789_./=+-,:@%") == std::string::npos)
    return w;
  std::string q = "'";
  for (char ch : w) q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  return q + "'";
}

// The command that continues this run: the scene file with the same overrides (the scene
// as run, which the checkpoint also holds) and the checkpoint.
std::string Driver::restart_command() const {
  std::string cmd = "sbdem run " + shell_word(ctx_.scene.source_path);
  for (const std::string& o : ctx_.scene.overrides) cmd += " --set " + shell_word(o);
  return cmd + " --restart " + shell_word(out("checkpoint.h5"));
}

void Driver::fail(const std::string& why) {
  failed_ = why;
  if (writer_) writer_->close();
  if (sim_ && writer_ && runner_) write_run_json();
}

void Driver::write_fields() {
  if (!avg_) return;
  const DerivedParameters& d = ctx_.derived;
  avg_->write(out("fields.h5"), ctx_.comm,
              {{"scene", ctx_.scene.source_text}, {"scene_file", ctx_.scene.source_path},
               {"sbdem_version", SBDEM_VERSION}},
              {{"T_k_s", d.T_k_s}, {"T_eta_s", d.T_eta_s}, {"t_c_s", d.contact_time_s}, {"T_g_s", d.T_g_s},
               {"T_omega_s", d.T_omega_s}, {"kappa_g", d.kappa_g}, {"kappa", d.kappa}, {"dt_s", d.dt_s},
               {"steps", static_cast<double>(sim_->step_count())}, {"omega_rad_s", d.omega_rad_s},
               {"gravity_m_s2", d.gravity_m_s2}});
}

// --restart: the engine, the phase and the protocol numbers of the checkpoint. While
// settling (and at the prepared packing) the walls stand still.
void Driver::start_from_checkpoint(const Checkpoint& c) {
  rec_.restore(c);
  const bool settling =
      rec_.phase == "settle" || rec_.phase == "resettle" || rec_.phase == "prepared";
  sim_ = continued_simulation(ctx_, c, c.info.friction, settling ? 0.0 : c.info.drive_omega_rad_s);
  restore_energy_balance();
}

// [preparation] packing: the packing's particles, clock and reports; a re-settling phase
// first when it was settled under another g or k_n.
void Driver::start_from_packing(const Checkpoint& p) {
  rec_.restore(p);
  rec_.resettle.clear();
  rec_.stiffness_ramp.clear();
  sim_ = continued_simulation(ctx_, p, false, 0.0);
  const Scene own = checkpoint_scene(p);
  if (!packing_needs_resettle(ctx_, own)) return;  // phase "prepared": shear starts at once
  rec_.phase = "resettle";
  rec_.phase_start_step = sim_->step_count();
  begin_energy_balance();
  rec_.phase_min_time_s = sim_->time() + kResettleMinContactTimes * ctx_.derived.contact_time_s;
  // Into stiffer contacts the packing's overlaps would store (k_new / k_old) times their
  // energy and throw the bed up: k_n is ramped up instead, over kRampContactTimes contact
  // times of the old stiffness, so the overlaps relax as the contacts stiffen.
  const double k_old = own.material.stiffness_N_m, k_new = ctx_.derived.contact.k_n;
  if (k_old < k_new) {
    const double ramp_s = kRampContactTimes * ctx_.derived.contact_time_s * std::sqrt(k_new / k_old);
    rec_.stiffness_ramp = {k_old, sim_->time(), ramp_s};
    rec_.phase_min_time_s = std::max(rec_.phase_min_time_s, sim_->time() + ramp_s);
  }
}

// [preparation] packing as a LAMMPS data file: its particles settle as a fill would, the KE
// criterion counting from the start (the packing has no height to fall from).
void Driver::start_from_import() {
  sim_ = imported_simulation(ctx_);
  begin_energy_balance();
  rec_.phase = "settle";
  rec_.phase_min_time_s = 0.0;
  rec_.imported = {static_cast<double>(ctx_.imported->atoms)};
}

// A new run: the scene's particles, or the filled cell about to settle. The settling KE
// criterion counts once the top of the fill could have fallen to the bottom.
void Driver::start_fresh() {
  sim_ = fresh_simulation(ctx_);
  begin_energy_balance();
  if (ctx_.scene.kind != SceneKind::split_bottom) {
    rec_.phase = "run";
    return;
  }
  rec_.phase = "settle";
  double top = 0.0;
  const ParticleStore& ps = sim_->particles();
  for (std::size_t k = 0; k < ps.n_owned; ++k) top = std::max(top, ps.position[k].z);
  const double g = ctx_.derived.gravity_m_s2;
  rec_.phase_min_time_s = g > 0 ? std::sqrt(2.0 * sim_->domain().max(top) / g) : 0.0;
}

// settle -> glue (prepared.h5) -> shear, or resettle (prepared.h5) -> shear, or prepared ->
// shear, or the main phase alone; a restart enters this chain at its checkpoint's phase.
void Driver::loop() {
  if (rec_.phase == "settle") {
    settle_phase("settle", rec_.settle);
    glue_and_prepare();
    enter_shear();
  } else if (rec_.phase == "resettle") {
    settle_phase("resettle", rec_.resettle);
    write_state(out("prepared.h5"), "prepared");
    wrote_prepared_ = true;
    enter_shear();
  } else if (rec_.phase == "prepared") {
    enter_shear();
  }
  main_phase();
}

// Frictionless settling until the mean kinetic energy per particle is below
// settle_ke_fraction * E (E = m g d, or m (d / t_c)^2 at g = 0; after phase_min_time_s), or
// settle_max of simulated time; a bed that did not settle ends the run (end_settling).
void Driver::settle_phase(const char* name, std::vector<double>& report) {
  const DerivedParameters& d = ctx_.derived;
  const PreparationSpec& prep = ctx_.scene.preparation;
  const double threshold = prep.settle_ke_fraction * settle_energy_scale_J(d);
  const auto n_total = static_cast<double>(sim_->total_particles());
  auto ke_per_particle = [&] { return sim_->energies().kinetic_translational / n_total; };
  auto settled = [&] {
    return sim_->time() > rec_.phase_min_time_s && ke_per_particle() < threshold;
  };
  const auto max_steps = static_cast<std::int64_t>(std::ceil(prep.settle_max_s / d.dt_s));
  apply_stiffness_ramp();
  runner_->run(name, rec_.phase_start_step + max_steps, rec_.phase_start_step, kSettleCheckEvery,
               settled);
  sim_->set_contact_params(ctx_.derived.contact);  // the ramp's end, exactly
  const double ke = ke_per_particle();
  report = {static_cast<double>(sim_->step_count() - rec_.phase_start_step), sim_->time(), ke,
            threshold, ke < threshold ? 1.0 : 0.0};
  end_settling(name, ke < threshold);
}

// The end of a settling phase: its state guarded; a bed that did not meet the criterion ends
// the run (checkpoint of this state kept; run.json says why) unless allow_unsettled.
void Driver::end_settling(const char* name, bool settled) {
  guard_state(false);
  if (settled) return;
  const PreparationSpec& prep = ctx_.scene.preparation;
  const std::vector<double>& r = name == std::string("settle") ? rec_.settle : rec_.resettle;
  char buf[512];
  std::snprintf(
      buf, sizeof buf,
      "%s: the bed did not settle within preparation.settle_max = %g s of simulated time: the "
      "mean kinetic energy per particle is %.3g J, the criterion %.3g J "
      "(preparation.settle_ke_fraction %g x %s)",
      name, prep.settle_max_s, r[2], r[3], prep.settle_ke_fraction,
      ctx_.derived.gravity_m_s2 > 0.0 ? "m g d" : "m (d/t_c)^2 at g = 0");
  if (prep.allow_unsettled) {
    if (rank_ == 0)
      std::fprintf(stderr, "sbdem: warning: %s; shearing it anyway (preparation.allow_unsettled)\n",
                   buf);
    return;
  }
  checkpoint();
  throw RunFailure(std::string(buf) +
                   ". Raise preparation.settle_max and run again, or shear the bed as it is: " +
                   restart_command() + " --set preparation.allow_unsettled=true");
}

void Driver::glue_and_prepare() {
  const double shell = ctx_.scene.preparation.shell_radii * ctx_.derived.radius_mean_m;
  const GlueCounts glued = glue_wall_shells(sim_->particles(), ctx_.scene.geometry, shell);
  rec_.packing = packing_numbers(ctx_, *sim_, glued);
  write_state(out("prepared.h5"), "prepared");
  wrote_prepared_ = true;
}

// The shear phase begins: moving walls, friction on, the drive started now.
void Driver::enter_shear() {
  sim_->set_walls(phase_walls(ctx_, ctx_.derived.omega_rad_s));
  sim_->set_friction(ctx_.scene.material.friction > 0.0);
  sim_->start_drive(ctx_.derived.omega_rad_s, ctx_.derived.spinup_s);
  rec_.phase = "shear";
  rec_.phase_start_step = sim_->step_count();
  begin_energy_balance();
  begin_phase();
}

void Driver::main_phase() {
  start_averaging();
  if (rec_.energy_initial.empty()) {
    const Energies e = sim_->energies();
    rec_.energy_initial = {e.kinetic_translational, e.kinetic_rotational, e.potential_gravity,
                           e.elastic};
  }
  runner_->run(rec_.phase.c_str(), rec_.phase_start_step + ctx_.derived.steps,
               rec_.phase_start_step, 0, [] { return false; });
}

// Collective: the state guarded (a bad state is never written), then written to file.
void Driver::write_state(const std::string& file, const std::string& phase) {
  guard_state(false);
  CheckpointInfo info;
  info.phase = phase;
  info.step = sim_->step_count();
  info.time_s = sim_->time();
  info.phase_start_step = rec_.phase_start_step;
  info.drive_omega_rad_s = sim_->drive().omega_rad_s;
  info.drive_start_time_s = sim_->drive().start_time_s;
  info.friction = sim_->config().friction;
  const EnergyLedger& l = sim_->energy_ledger();
  double ledger[6] = {l.dissipated_damping_J, l.dissipated_sliding_J, l.work_walls_J,
                      l.damping_W, l.sliding_W, l.walls_W};
  MPI_Allreduce(MPI_IN_PLACE, ledger, 6, MPI_DOUBLE, MPI_SUM, ctx_.comm);
  rec_.energy_ledger.assign(ledger, ledger + 6);
  info.scene_text = scene_as_run_toml(ctx_.scene);
  info.scene_file = ctx_.scene.source_path;
  write_checkpoint(file, ctx_.comm, info, sim_->particles(), sim_->total_particles(),
                   {sim_->pair_springs(), sim_->wall_springs()}, rec_.arrays(ctx_.derived.dt_s),
                   extra_arrays());
}

void Driver::checkpoint() {
  if (last_checkpoint_step_ == sim_->step_count() && last_checkpoint_phase_ == rec_.phase) return;
  write_state(out("checkpoint.h5"), rec_.phase);
  last_checkpoint_step_ = sim_->step_count();
  last_checkpoint_phase_ = rec_.phase;
}

void Driver::epilog() {
  checkpoint();
  runner_->snapshot();
  writer_->close();
  write_fields();
  write_run_json();
  if (rank_ == 0 && !ctx_.quiet && stopped_.empty())
    std::printf("sbdem: done: %lld particles, %lld steps, %.1f s wall; outputs in %s\n",
                static_cast<long long>(sim_->total_particles()),
                static_cast<long long>(sim_->step_count()), seconds_since(t0_),
                ctx_.out_dir.c_str());
}

// Where the sheared bed came from, and whether it settled (never "settled" when it did not).
std::string packing_source(const RunContext& ctx, const ProtocolRecord& rec) {
  const bool settled = rec.settle.size() == 5 && rec.settle[4] != 0.0;
  const bool resettled = rec.resettle.size() != 5 || rec.resettle[4] != 0.0;
  const std::string not_settled =
      std::string(" (not settled") + (ctx.scene.preparation.allow_unsettled
                                          ? ": sheared as it was, preparation.allow_unsettled)"
                                          : ")");
  const std::string& packing = ctx.scene.preparation.packing;
  if (packing.empty())
    return settled ? "filled and settled in this run" : "filled in this run" + not_settled;
  if (!rec.imported.empty())
    return packing + " (LAMMPS data file, " +
           (settled ? "settled in this run)" : "not settled in this run)");
  std::string s = packing + (settled ? "" : " (its bed was not settled when it was prepared)");
  return resettled ? s : s + " (re-settled in this run, not settled)";
}

JsonValue Driver::protocol_json() const {
  const ProtocolRecord& rec = rec_;
  JsonValue p = JsonValue::object();
  p.set("packing_source", packing_source(ctx_, rec));
  if (!rec.settle.empty()) p.set("settle", settle_json(rec.settle));
  if (!rec.packing.empty()) p.set("packing", packing_json(rec.packing));
  if (!rec.resettle.empty()) {
    JsonValue r = settle_json(rec.resettle);
    r.set("reason", "the packing was settled with another gravity or material.stiffness");
    p.set("resettle", std::move(r));
  }
  p.set("shear_start_step", rec.phase_start_step);
  return p;
}

constexpr int kPhaseParts = 8;
constexpr const char* kPhaseNames[kPhaseParts] = {
    "integrate", "rebuild_check", "rebuild", "ghosts", "pairs", "walls", "averaging", "output"};

// This rank's wall seconds of each part of the stepping, in kPhaseNames order.
std::array<double, kPhaseParts> Driver::phase_seconds_here() const {
  const PhaseTimes& t = sim_->phase_times();
  return {t.integrate,
          t.rebuild_check,
          t.rebuild,
          t.ghosts,
          t.pair_contacts,
          t.wall_contacts,
          runner_->averaging_seconds(),
          runner_->output_seconds()};
}

// Collective: the min, mean and max over ranks of each part's wall seconds (LAMMPS' log).
JsonValue Driver::phase_seconds_over_ranks_json() const {
  std::array<double, kPhaseParts> lo = phase_seconds_here(), sum = lo, hi = lo;
  MPI_Allreduce(MPI_IN_PLACE, lo.data(), kPhaseParts, MPI_DOUBLE, MPI_MIN, ctx_.comm);
  MPI_Allreduce(MPI_IN_PLACE, sum.data(), kPhaseParts, MPI_DOUBLE, MPI_SUM, ctx_.comm);
  MPI_Allreduce(MPI_IN_PLACE, hi.data(), kPhaseParts, MPI_DOUBLE, MPI_MAX, ctx_.comm);
  int ranks = 1;
  MPI_Comm_size(ctx_.comm, &ranks);
  JsonValue j = JsonValue::object();
  for (int k = 0; k < kPhaseParts; ++k) {
    JsonValue part = JsonValue::object();
    part.set("min", lo[k]).set("avg", sum[k] / ranks).set("max", hi[k]);
    j.set(kPhaseNames[k], std::move(part));
  }
  j.set("ranks", ranks);
  j.set("note", "wall seconds of each part: fastest rank, mean over ranks, slowest rank");
  return j;
}

// Collective: wall seconds of each part of the stepping, slowest rank per part.
JsonValue Driver::phase_seconds_json() const {
  const PhaseTimes& t = sim_->phase_times();
  std::array<double, kPhaseParts> seconds = phase_seconds_here();
  MPI_Allreduce(MPI_IN_PLACE, seconds.data(), kPhaseParts, MPI_DOUBLE, MPI_MAX, ctx_.comm);
  JsonValue j = JsonValue::object();
  for (int k = 0; k < kPhaseParts; ++k) j.set(kPhaseNames[k], seconds[k]);
  j.set("steps", t.steps);
  j.set("note",
        "slowest rank per part; averaging includes the state guards after each step; output is "
        "the snapshots and checkpoints written while stepping; this process only on a restart");
  return j;
}

// The averaging grid as used: the bin sizes asked for and the ones that tile the extent.
JsonValue Driver::grid_json() const {
  const ToroidalGrid& g = avg_->grid();
  JsonValue j = JsonValue::object();
  j.set("dr_requested_m", ctx_.scene.averaging.dr_m).set("dr_m", g.dr()).set("nr", g.nr);
  j.set("dz_requested_m", ctx_.scene.averaging.dz_m).set("dz_m", g.dz()).set("nz", g.nz);
  j.set("r_min_m", g.r_min_m).set("r_max_m", g.r_max_m).set("z_max_m", g.z_max_m);
  j.set("note",
        "dr and dz are rounded so that whole bins tile the radial extent and the bed height");
  return j;
}

// run.json "decomposition": what the scene asked for and what the engine uses.
JsonValue Driver::decomposition_json() const {
  int ranks = 1;
  MPI_Comm_size(ctx_.comm, &ranks);
  JsonValue j = JsonValue::object();
  j.set("requested", ctx_.scene.parallel.decomposition);
  j.set("used", decomposition_name(sim_->domain().kind_in_use()));
  j.set("ranks", ranks);
  return j;
}

// The decomposition line of the run's start (rank 0).
void Driver::report_decomposition() const {
  int ranks = 1;
  MPI_Comm_size(ctx_.comm, &ranks);
  if (rank_ != 0 || ctx_.quiet) return;
  const char* used = decomposition_name(sim_->domain().kind_in_use());
  const bool automatic = ctx_.scene.parallel.decomposition == "auto";
  std::printf("sbdem: decomposition %s on %d rank%s%s\n", used, ranks, ranks == 1 ? "" : "s",
              !automatic ? ""
              : sim_->domain().kind_in_use() == DecompositionKind::sectors
                  ? " (auto: the sectors fit the ranks)"
                  : " (auto: sectors do not fit this many ranks here)");
  std::fflush(stdout);
}

void Driver::write_run_json() {
  int ranks = 1;
  MPI_Comm_size(ctx_.comm, &ranks);
  const double wall_s = seconds_since(t0_);
  const Simulation& sim = *sim_;
  const EnergyBalance balance = sim.energy_balance();
  const Energies& e1 = balance.now;
  const ContactStats cs = sim.contact_stats();
  JsonValue errors = errors_json(balance, cs);
  JsonValue j = JsonValue::object();
  j.set("sbdem_version", SBDEM_VERSION).set("scene_file", ctx_.scene.source_path);
  j.set("scene", ctx_.scene.source_text)
      .set("ranks", ranks)
      .set("particles", sim.total_particles());
  j.set("steps", sim.step_count()).set("simulated_time_s", sim.time()).set("wall_seconds", wall_s);
  j.set("particle_steps_per_second", wall_s > 0 ? runner_->particle_steps() / wall_s : 0.0);
  j.set("wall_seconds_per_simulated_second", sim.time() > 0 ? wall_s / sim.time() : 0.0);
  j.set("neighbor_rebuilds", sim.rebuild_count());
  j.set("phase_seconds", phase_seconds_json());
  j.set("phase_seconds_over_ranks", phase_seconds_over_ranks_json());
  j.set("completed", stopped_.empty() && failed_.empty());
  if (!stopped_.empty()) j.set("stopped", stopped_ + "; continue with: " + restart_command());
  if (!failed_.empty()) {
    j.set("failed", failed_);
    JsonValue c = JsonValue::object();
    c.set("file", "checkpoint.h5")
        .set("step", last_checkpoint_step_)
        .set("phase", last_checkpoint_phase_);
    c.set("note",
          "the last state that passed the guards; this run's state after it was not written");
    if (last_checkpoint_step_ >= 0) j.set("last_good_checkpoint", std::move(c));
  }
  if (avg_) j.set("averaging_grid", grid_json());
  j.set("resumable", !stopped_.empty());
  j.set("exit_status", !failed_.empty() ? 1 : stopped_.empty() ? 0 : kExitStopped);
  j.set("decomposition", decomposition_json());
  j.set("build", build_json());
  j.set("scene_as_run", scene_as_run_text(ctx_.scene));
  const RunProvenance* prov = ctx_.provenance;
  j.set("scene_overrides",
        JsonValue::array_of(prov ? prov->overrides : std::vector<std::string>{}));
  j.set("author", run_author(ctx_.scene));
  if (prov != nullptr) j.set("invocation", invocation_json(*prov, iso_time_now()));
  if (ctx_.restart != nullptr) {
    JsonValue r = JsonValue::object();
    r.set("checkpoint", ctx_.restart->path).set("step", ctx_.restart->info.step);
    r.set("time_s", ctx_.restart->info.time_s).set("phase", ctx_.restart->info.phase);
    r.set("snapshots", writer_->path());
    r.set("note",
          "wall_seconds, particle_steps_per_second and neighbor_rebuilds count this process only");
    j.set("restarted_from", std::move(r));
  }
  j.set("parameters", parameters_json(ctx_.scene, ctx_.derived));
  JsonValue energy = JsonValue::object();
  energy.set("initial", energies_json(energies_of(rec_.energy_initial)))
      .set("final", energies_json(e1))
      .set("balance", energy_balance_json(balance, rec_.phase));
  j.set("energy", std::move(energy));
  j.set("errors", std::move(errors));
  JsonValue contacts = JsonValue::object();
  contacts.set("pair_contacts", cs.pair_contacts).set("wall_contacts", cs.wall_contacts);
  contacts.set("max_overlap_m", cs.max_overlap_m);
  contacts.set("max_overlap_over_mean_diameter",
               cs.max_overlap_m / (2.0 * ctx_.derived.radius_mean_m));
  j.set("contacts", std::move(contacts));
  JsonValue files = JsonValue::object();
  files.set("snapshots", fs::path(writer_->path()).filename().string())
      .set("checkpoint", "checkpoint.h5");
  if (wrote_prepared_) files.set("prepared", "prepared.h5");
  j.set("files", std::move(files));
  if (ctx_.scene.kind == SceneKind::split_bottom) j.set("protocol", protocol_json());
  if (rank_ == 0) write_json_file(out("run.json"), j);
}

}  // namespace

// A failure on one rank must end the whole job at once: it is reported and the job aborted
// here, before any destructor runs (closing HDF5 files is collective and would wait forever
// for the other ranks). Collective outcomes (bad input, a requested stop, the test
// interruption, a RunFailure of the guards or the settling) unwind normally on every rank;
// a RunFailure first writes run.json saying why (the caller exits 1).
void run_scene(const RunContext& ctx) {
  Driver driver(ctx);
  try {
    driver.prolog();
    driver.loop();
    driver.epilog();
  } catch (const InputError&) {
    throw;
  } catch (const RunStopped&) {
    throw;
  } catch (const RunInterrupted&) {
    throw;
  } catch (const RunFailure& e) {  // collective: every rank writes what it can, then exit 1
    try {
      driver.fail(e.what());
    } catch (const std::exception& again) {
      std::fprintf(stderr, "sbdem: run-time failure: %s; then, writing run.json: %s\n", e.what(),
                   again.what());
      MPI_Abort(ctx.comm, 1);
    }
    throw;
  } catch (const std::exception& e) {
    int rank = 0;
    MPI_Comm_rank(ctx.comm, &rank);
    const bool collective = dynamic_cast<const RunFailure*>(&e) != nullptr;
    if (!collective || rank == 0) std::fprintf(stderr, "sbdem: run-time failure on rank %d: %s\n", rank, e.what());
    std::fflush(stderr);
    MPI_Abort(ctx.comm, 1);
  }
}

}  // namespace sbdem
