// What a run writes (see driver.hpp): checkpoint.h5 at the start of every phase, at the
// schedule's cadence and at the end; prepared.h5 after glue (or after resettle);
// particles.h5 (a restarted run appends to it from the checkpoint's step on, so it holds one
// series; only when the file there cannot be continued does it write
// particles_restart_STEP.h5 instead); fields.h5 at the end; run.json at the end (rewritten by
// a restart, with "restarted_from"; its key names are a contract, see
// tests/python/check_run_json.py). The averaging accumulators go into checkpoints as their
// extra arrays, the protocol record as /protocol.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "sbdem/app/commands.hpp"
#include "sbdem/app/driver.hpp"
#include "sbdem/app/provenance.hpp"
#include "sbdem/app/report.hpp"
#include "sbdem/core/log.hpp"
#include "sbdem/core/text.hpp"
#include "sbdem/domain/collective.hpp"
#include "sbdem/scene/schema.hpp"

namespace sbdem {

namespace fs = std::filesystem;

namespace {

// The particles file's /parameters: the scene as run and where the run comes from.
std::vector<std::pair<std::string, std::string>> snapshot_parameters(const RunContext& ctx) {
  std::vector<std::pair<std::string, std::string>> p = {
      {"scene", scene_as_run_toml(ctx.scene)},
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

// A word for a POSIX shell: as it is when it is plain, else in single quotes.
std::string shell_word(const std::string& w) {
  if (!w.empty() && w.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                        "0123456789_./=+-,:@%") == std::string::npos)
    return w;
  std::string q = "'";
  for (char ch : w) q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  return q + "'";
}

}  // namespace

std::string Driver::out(const std::string& name) const {
  return (fs::path(ctx_.out_dir) / name).string();
}

// Where a continued run's snapshots go: appended to particles.h5 (one series), a new
// particles.h5 when the output directory has none, or, when the one there cannot be continued
// (written by an earlier version, unreadable after a crash), particles_restart_STEP.h5.
void Driver::open_snapshots() {
  SnapshotFileOptions opt;
  opt.author = run_author(ctx_.scene);
  opt.parameters = snapshot_parameters(ctx_);
  std::string name = "particles.h5";
  if (ctx_.restart != nullptr) {
    const bool exists = rank_ == 0 && fs::exists(out(name));
    std::string problem =
        exists ? snapshot_append_problem(out(name), sim_->total_particles()) : std::string();
    std::string verdict = exists ? "exists" : "";
    broadcast(verdict, 0, ctx_.comm);
    broadcast(problem, 0, ctx_.comm);
    if (!verdict.empty() && problem.empty()) opt.append_from_step = ctx_.restart->info.step;
    if (!verdict.empty() && !problem.empty()) {
      const std::string other =
          "particles_restart_" + std::to_string(ctx_.restart->info.step) + ".h5";
      if (rank_ == 0)
        tellf(stderr, "sbdem: warning: cannot continue the snapshots of %s (%s); they go to %s\n",
              out(name).c_str(), problem.c_str(), other.c_str());
      name = other;
    }
  }
  writer_ =
      std::make_unique<ParticleSnapshotWriter>(out(name), ctx_.comm, sim_->total_particles(), opt);
}

void Driver::snapshot() {
  if (writer_->snapshots_written() > 0 && last_snapshot_step_ == sim_->step_count()) return;
  const auto t0 = Clock::now();
  writer_->write(sim_->particles(), sim_->step_count(), sim_->time());
  last_snapshot_step_ = sim_->step_count();
  output_s_ += seconds_since(t0);
}

// A phase begins: its state is guarded and checkpointed, so a run that fails later keeps a
// good checkpoint of this phase at least (a restart continues from it).
void Driver::begin_phase() {
  guard_state(false);
  checkpoint();
}

// Collective: the state guarded (a bad state is never written), then written to file.
void Driver::write_state(const std::string& file, Phase phase) {
  guard_state(false);
  CheckpointInfo info;
  info.phase = phase_name(phase);
  info.step = sim_->step_count();
  info.time_s = sim_->time();
  info.phase_start_step = rec_.phase_start_step;
  info.drive_omega_rad_s = sim_->drive().omega_rad_s;
  info.drive_start_time_s = sim_->drive().start_time_s;
  info.friction = sim_->config().friction;
  std::vector<double> ledger = to_values(sim_->energy_ledger());
  sum_in_place(ctx_.comm, ledger);
  rec_.energy_ledger = from_values<EnergyLedger>(ledger);
  info.scene_text = scene_as_run_toml(ctx_.scene);
  info.scene_file = ctx_.scene.source_path;
  write_checkpoint(file, ctx_.comm, info, sim_->particles(), sim_->total_particles(),
                   sim_->contact_history(), rec_.arrays(ctx_.derived.dt_s),
                   avg_ ? avg_->checkpoint_arrays(ctx_.comm) : NamedArrays{});
}

void Driver::checkpoint() {
  if (last_checkpoint_step_ == sim_->step_count() && last_checkpoint_phase_ == rec_.phase) return;
  flush_observables();  // the file holds every row of the state checkpointed
  write_state(out("checkpoint.h5"), rec_.phase);
  last_checkpoint_step_ = sim_->step_count();
  last_checkpoint_phase_ = rec_.phase;
}

void Driver::write_fields() {
  if (!avg_) return;
  const DerivedParameters& d = ctx_.derived;
  valid_bins_ = avg_->write(out("fields.h5"), ctx_.comm,
                            {{"scene", ctx_.scene.source_text},
                             {"scene_file", ctx_.scene.source_path},
                             {"sbdem_version", SBDEM_VERSION}},
                            {{"T_k_s", d.T_k_s},
                             {"T_eta_s", d.T_eta_s},
                             {"t_c_s", d.contact_time_s},
                             {"T_g_s", d.T_g_s},
                             {"T_omega_s", d.T_omega_s},
                             {"kappa_g", d.kappa_g},
                             {"kappa", d.kappa},
                             {"dt_s", d.dt_s},
                             {"steps", static_cast<double>(sim_->step_count())},
                             {"omega_rad_s", d.omega_rad_s},
                             {"gravity_m_s2", d.gravity_m_s2}});
  warn_no_valid_bins();
}

// A fields file without one valid bin is worth a word: nothing in it is a field of the flow.
void Driver::warn_no_valid_bins() const {
  if (valid_bins_ != 0 || avg_->samples() == 0 || rank_ != 0) return;
  const ToroidalGrid& g = avg_->grid();
  tellf(stderr,
        "sbdem: warning: %s: no bin of the %d x %d grid is valid: every bin lies in the "
        "glued shells, at the free surface or within averaging.wall_margin of them, or "
        "carries less than a tenth of its weight (bulk_fraction and the fractions in the "
        "file show which); a deeper bed or smaller averaging.dr, dz give bulk bins\n",
        out("fields.h5").c_str(), g.nr, g.nz);
}

// The command that continues this run: the scene file with the same overrides (the scene
// as run, which the checkpoint also holds) and the checkpoint.
// The command that continues this run, its --set overrides each given once (the last value of
// a key wins, as on the command line), then `extra_set` (KEY=VALUE) if given, replacing KEY's.
std::string Driver::restart_command(const std::string& extra_set) const {
  const auto key_of = [](const std::string& o) { return o.substr(0, o.find('=')); };
  std::vector<std::string> sets = ctx_.scene.overrides;
  if (!extra_set.empty()) sets.push_back(extra_set);
  std::string cmd = "sbdem run " + shell_word(ctx_.scene.source_path);
  for (std::size_t i = 0; i < sets.size(); ++i) {
    const bool repeated =
        std::any_of(sets.begin() + static_cast<std::ptrdiff_t>(i) + 1, sets.end(),
                    [&](const std::string& later) { return key_of(later) == key_of(sets[i]); });
    if (!repeated) cmd += " --set " + shell_word(sets[i]);
  }
  return cmd + " --restart " + shell_word(out("checkpoint.h5"));
}

// The decomposition line of the run's start (rank 0).
void Driver::report_decomposition() const {
  const int ranks = size_of(ctx_.comm);
  if (rank_ != 0 || ctx_.quiet) return;
  const DecompositionKind used = sim_->domain().kind_in_use();
  const bool automatic =
      ctx_.scene.parallel.decomposition == ParallelSpec::Decomposition::automatic;
  tellf(stdout, "sbdem: decomposition %s on %d rank%s%s\n", decomposition_name(used), ranks,
        ranks == 1 ? "" : "s",
        !automatic                           ? ""
        : used == DecompositionKind::sectors ? " (auto: the sectors fit the ranks)"
                                             : " (auto: sectors do not fit this many ranks here)");
  std::fflush(stdout);
}

// Collective: the progress line's error figures (text on rank 0).
std::string Driver::progress_errors() const {
  // (The ramp's state is the same on every rank: all skip the collective figures together.)
  if (in_stiffness_ramp()) return rank_ == 0 ? "  Ebal n/a (stiffness ramp)" : "";
  const EnergyBalance b = sim_->energy_balance();
  const BandCentre band = current_band_centre();
  if (rank_ != 0) return std::string();
  const double target = ctx_.scene.averaging.target_rel_error;
  return sbdem::progress_errors(b, avg_ ? &band : nullptr) +
         (avg_ && band.found ? progress_target(error_target(band, target, window_degrees())) : "");
}

// Collective: band mu against averaging.target_rel_error (on rank 0).
ErrorTarget Driver::current_target() const {
  const BandCentre band = current_band_centre();
  return error_target(band, ctx_.scene.averaging.target_rel_error, window_degrees());
}

// Collective: with averaging.target_rel_error not reached by the end of the run, how far to
// continue (on rank 0; empty elsewhere, without a target, or once reached or stopped).
std::string Driver::target_continuation() const {
  const double target = ctx_.scene.averaging.target_rel_error;
  if (!avg_ || !(target > 0.0) || !stopped_.empty() || !ended_early_.empty()) return "";
  const ErrorTarget t = current_target();
  if (rank_ != 0 || t.reached) return "";
  std::string s = fmt::format("averaging.target_rel_error {} not reached", shortest(target));
  if (std::isfinite(t.rel_error))
    s += fmt::format(" (band mu's relative error {:.3g})", t.rel_error);
  if (!std::isfinite(t.window_needed_degrees)) return s + "; no window can be forecast";
  const double end = std::ceil(ctx_.scene.averaging.start_degrees + t.window_needed_degrees);
  return s + fmt::format(": about {:.0f} degrees of window needed; continue with: {}",
                         t.window_needed_degrees,
                         restart_command(fmt::format("time.rotation_degrees={:.0f}", end)));
}

// Collective: the band centre of the fields averaged so far (on rank 0; empty elsewhere).
BandCentre Driver::current_band_centre() const {
  if (!avg_ || avg_->samples() == 0) return {};
  return avg_->band_centre(ctx_.comm);
}

// Collective: run.json's "errors", the run's own accuracy figures beside its cost.
Json Driver::errors_json(const EnergyBalance& b, const ContactStats& cs) const {
  const double d = 2.0 * ctx_.derived.radius_mean_m;
  const double peak_m =
      std::max(cs.max_overlap_m, rec_.overlap_peak ? rec_.overlap_peak->max_overlap_m : 0.0);
  Json j = {{"energy_balance_relative_error", b.relative_error()},
            {"max_overlap_over_mean_diameter", peak_m / d},
            {"final_overlap_over_mean_diameter", cs.max_overlap_m / d},
            {"steps_per_contact_smallest_pair", ctx_.derived.steps_per_contact_min}};
  if (rec_.overlap_peak) j["max_overlap_step"] = rec_.overlap_peak->step;
  if (avg_) j["band_centre"] = band_centre_json(current_band_centre());
  if (avg_ && ctx_.scene.averaging.target_rel_error > 0.0) {
    j["target"] = error_target_json(current_target());
    const std::string more = target_continuation();
    if (!more.empty()) j["target"]["not_reached"] = more;
  }
  return j;
}

PartSeconds Driver::part_seconds() const {
  const PhaseTimes& t = sim_->phase_times();
  return {{t.integrate, t.rebuild_check, t.rebuild, t.ghosts, t.pair_contacts, t.wall_contacts,
           averaging_s_, output_s_}};
}

Json Driver::restarted_from_json() const {
  const Checkpoint& c = *ctx_.restart;
  return {{"checkpoint", c.path},
          {"step", c.info.step},
          {"time_s", c.info.time_s},
          {"phase", c.info.phase},
          {"snapshots", writer_->path()},
          {"note",
           "wall_seconds, particle_steps_per_second and neighbor_rebuilds count this process "
           "only"}};
}

// Collective (the figures), written by rank 0.
void Driver::write_run_json() {
  const int ranks = size_of(ctx_.comm);
  const double wall_s = seconds_since(t0_);
  const Simulation& sim = *sim_;
  const EnergyBalance balance = sim.energy_balance();
  const ContactStats cs = sim.contact_stats();
  const PartSeconds parts = part_seconds();
  Json errors = errors_json(balance, cs);
  Json j = {{"sbdem_version", SBDEM_VERSION},
            {"scene_file", ctx_.scene.source_path},
            {"scene", ctx_.scene.source_text},
            {"ranks", ranks},
            {"particles", sim.total_particles()},
            {"steps", sim.step_count()},
            {"simulated_time_s", sim.time()},
            {"wall_seconds", wall_s},
            {"particle_steps_per_second", wall_s > 0 ? particle_steps_ / wall_s : 0.0},
            {"wall_seconds_per_simulated_second", sim.time() > 0 ? wall_s / sim.time() : 0.0},
            {"neighbor_rebuilds", sim.rebuild_count()},
            {"phase_seconds", phase_seconds_json(ctx_.comm, parts, sim.phase_times().steps)},
            {"phase_seconds_over_ranks", phase_seconds_over_ranks_json(ctx_.comm, parts)},
            {"completed", stopped_.empty() && failed_.empty()}};
  if (!stopped_.empty()) j["stopped"] = stopped_ + "; continue with: " + restart_command();
  if (!ended_early_.empty()) j["ended_early"] = ended_early_;
  if (!failed_.empty()) {
    j["failed"] = failed_;
    if (last_checkpoint_step_ >= 0)
      j["last_good_checkpoint"] = {
          {"file", "checkpoint.h5"},
          {"step", last_checkpoint_step_},
          {"phase", phase_name(last_checkpoint_phase_)},
          {"note",
           "the last state that passed the guards; this run's state after it was not written"}};
  }
  if (avg_) {
    j["averaging_grid"] = grid_json(ctx_.scene.averaging, avg_->grid());
    if (valid_bins_ >= 0) j["averaging_grid"]["valid_bins"] = valid_bins_;
  }
  j["resumable"] = !stopped_.empty();
  j["exit_status"] = !failed_.empty() ? 1 : stopped_.empty() ? 0 : kExitStopped;
  j["decomposition"] = decomposition_json(ctx_.comm, enum_name(ctx_.scene.parallel.decomposition),
                                          sim.domain().kind_in_use());
  j["build"] = build_json();
  j["scene_as_run"] = scene_as_run_toml(ctx_.scene);
  const RunProvenance* prov = ctx_.provenance;
  j["scene_overrides"] = prov ? prov->overrides : std::vector<std::string>{};
  j["author"] = run_author(ctx_.scene);
  if (prov != nullptr) j["invocation"] = invocation_json(*prov, iso_time_now());
  if (ctx_.restart != nullptr) j["restarted_from"] = restarted_from_json();
  j["parameters"] = parameters_json(ctx_.scene, ctx_.derived);
  j["energy"] = {{"initial", energies_json(rec_.energy_initial.value_or(Energies{}))},
                 {"final", energies_json(balance.now)},
                 {"balance", energy_balance_json(balance, rec_.phase)}};
  j["errors"] = std::move(errors);
  j["contacts"] = {
      {"pair_contacts", cs.pair_contacts},
      {"wall_contacts", cs.wall_contacts},
      {"max_overlap_m", cs.max_overlap_m},
      {"max_overlap_over_mean_diameter", cs.max_overlap_m / (2.0 * ctx_.derived.radius_mean_m)}};
  Json files = {{"snapshots", fs::path(writer_->path()).filename().string()},
                {"snapshots_xdmf", fs::path(writer_->xdmf_path()).filename().string()},
                {"checkpoint", "checkpoint.h5"},
                {"log", "log.txt"}};
  if (wrote_prepared_) files["prepared"] = "prepared.h5";
  if (ctx_.scene.output.observables_interval_s > 0.0) files["observables"] = "observables.h5";
  if (valid_bins_ >= 0) files["fields"] = "fields.h5", files["fields_xdmf"] = "fields.xdmf";
  j["files"] = std::move(files);
  if (ctx_.scene.kind == SceneKind::split_bottom) j["protocol"] = protocol_json(rec_, ctx_.scene);
  on_rank0<RunFailure>(ctx_.comm, [&] { write_json_file(out("run.json"), j); });
}

}  // namespace sbdem
