// The observables series of a run (see driver.hpp and sbdem/io/observables.hpp): every
// [output] observables_interval of simulated time, on the global step grid (a restarted run
// observes at the same steps as the uninterrupted one), one row of each observable in
// kObservables, measured collectively and kept by rank 0's writer; the rows go to
// observables.h5 at every checkpoint (before it: the file then holds every row of the
// checkpoint's state), every progress line and the end. A restart continues the file after
// dropping the rows past its checkpoint's step (those of a run that went on after it), so the
// series has each step once. The energies, the contacts, the largest overlap and the torques
// are the same bits on any number of ranks (exact sums, engine/observe.cpp); the energy
// balance and the band centre are sums over ranks of per-rank figures (equal to round-off).
#include <filesystem>

#include "sbdem/app/driver.hpp"
#include "sbdem/app/provenance.hpp"
#include "sbdem/core/log.hpp"
#include "sbdem/domain/collective.hpp"
#include "sbdem/scene/schema.hpp"

namespace sbdem {

namespace fs = std::filesystem;

namespace {

enum Obs : std::size_t {
  kKineticT,
  kKineticR,
  kElastic,
  kGravity,
  kBalanceJ,
  kBalanceRel,
  kContacts,
  kOverlap,
  kTorqueRotating,
  kTorqueStatic,
  kBandMu,
  kBandMuErr,
  kBandP,
  kBandPErr,
  kBandNu,
  kBandNuErr,
  kCount
};

const std::vector<ObservableSpec>& observable_specs() {
  static const std::vector<ObservableSpec> specs = {
      {"kinetic_energy_translational", "J", "sum of m v^2/2 over the free particles"},
      {"kinetic_energy_rotational", "J", "sum of I w^2/2 over the free particles"},
      {"elastic_energy", "J",
       "energy stored in the contacts, the law's (Hooke: k_n d^2/2 + k_t xi^2/2; with rolling "
       "resistance + k_r theta^2/2)"},
      {"potential_energy_gravity", "J", "-m g . x summed over the free particles"},
      {"energy_balance_residual", "J",
       "(E_now - E_start) - W_walls + D_damping + D_sliding since the phase began (NaN during a "
       "stiffness ramp)"},
      {"energy_balance_relative_error", "",
       "the residual over the energy that went through the system (the progress line's Ebal)"},
      {"contacts", "", "number of touching pairs and particle-wall contacts"},
      {"max_overlap_over_mean_diameter", "", "largest overlap of any contact / mean diameter"},
      {"torque_rotating_part", "N m",
       "torque about +z exerted by the free particles on the rotating part: the outer cylinder, "
       "the bottom beyond r_split and the particles glued to them"},
      {"torque_static_part", "N m",
       "torque about +z exerted by the free particles on the static part: every other wall and "
       "glued or fixed particle"},
      {"band_centre_mu", "", "mu = tau/p at the band centre of the fields averaged so far"},
      {"band_centre_mu_stderr", "", "its standard error; NaN where blocking has no plateau"},
      {"band_centre_p", "Pa", "pressure at the band centre of the fields averaged so far"},
      {"band_centre_p_stderr", "Pa", "its standard error; NaN where blocking has no plateau"},
      {"band_centre_nu", "", "volume fraction at the band centre of the fields averaged so far"},
      {"band_centre_nu_stderr", "", "its standard error; NaN where blocking has no plateau"}};
  return specs;
}

}  // namespace

// Rank 0's writer: a new observables.h5, or the one of the run continued (a file that cannot
// be continued is kept as observables_before_STEP.h5 and a new one begun, with a warning).
void Driver::open_observables() {
  if (ctx_.scene.output.observables_interval_s <= 0.0) return;
  on_rank0<RunFailure>(ctx_.comm, [&] {
    const std::string path = out("observables.h5");
    std::int64_t after = -1;
    if (ctx_.restart != nullptr && fs::exists(path)) {
      const std::int64_t step = ctx_.restart->info.step;
      const std::string problem = observables_append_problem(path, observable_specs());
      if (problem.empty()) after = step;
      if (!problem.empty()) {
        const std::string kept = out("observables_before_" + std::to_string(step) + ".h5");
        fs::rename(path, kept);
        tell(stderr, "sbdem: warning: cannot continue " + path + " (" + problem + "); kept as " +
                         kept + ", a new series begins at step " + std::to_string(step) + "\n");
      }
    }
    observables_ = std::make_unique<ObservablesWriter>(
        path, observable_specs(), run_author(ctx_.scene),
        std::vector<std::pair<std::string, std::string>>{{"scene", scene_as_run_toml(ctx_.scene)},
                                                         {"sbdem_version", SBDEM_VERSION}},
        after);
  });
}

// Collective: one row of every observable defined now (the band centre once it is found).
void Driver::observe() {
  const Observed o = sim_->observe();
  const EnergyBalance b = sim_->energy_balance();
  const ContactStats cs = sim_->contact_stats();
  const bool ramp = in_stiffness_ramp();
  const BandCentre band = current_band_centre();
  if (!observables_) return;  // ranks other than 0
  const std::int64_t step = sim_->step_count();
  const double t = sim_->time(), nan = BandCentre::kNaN;
  auto add = [&](Obs k, double v) { observables_->add(k, step, t, v); };
  add(kKineticT, o.kinetic_translational_J);
  add(kKineticR, o.kinetic_rotational_J);
  add(kElastic, o.elastic_J);
  add(kGravity, o.potential_gravity_J);
  add(kBalanceJ, ramp ? nan : b.residual_J());
  add(kBalanceRel, ramp ? nan : b.relative_error());
  add(kContacts, static_cast<double>(cs.pair_contacts + cs.wall_contacts));
  add(kOverlap, cs.max_overlap_m / (2.0 * ctx_.derived.radius_mean_m));
  add(kTorqueRotating, o.torque_rotating_N_m);
  add(kTorqueStatic, o.torque_static_N_m);
  if (!band.found) return;
  add(kBandMu, band.mu), add(kBandMuErr, band.mu_stderr);
  add(kBandP, band.p_Pa), add(kBandPErr, band.p_stderr_Pa);
  add(kBandNu, band.nu), add(kBandNuErr, band.nu_stderr);
}

// Collective: the rows kept so far into observables.h5 (a failure is every rank's).
void Driver::flush_observables() {
  const auto t0 = Clock::now();
  on_rank0<RunFailure>(ctx_.comm, [&] {
    if (observables_) observables_->flush();
  });
  output_s_ += seconds_since(t0);
}

}  // namespace sbdem
