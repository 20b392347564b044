// The run plan's checks (see the header). Every refusal is an InputError naming the key.
#include "sbdem/app/run_plan.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "sbdem/averaging/toroidal_grid.hpp"
#include "sbdem/core/text.hpp"
#include "sbdem/domain/domain.hpp"
#include "sbdem/domain/ownership.hpp"
#include "sbdem/particles/particle_store.hpp"

namespace sbdem {

double memory_per_particle_bytes() {
  const double pairs_per_particle = 7.0;  // listed pairs (contacts and skin) per particle
  const double pair_bytes =
      2 * 4 + 1 + sizeof(Vec3) + 4 * sizeof(Vec3) + 2 * 4;  // list, spring, sides, rows
  const double ghost_share = 0.2;  // ghosts per owned particle at moderate rank counts
  return (1.0 + ghost_share) * ParticleStore::bytes_per_particle() +
         pairs_per_particle * pair_bytes;
}

namespace {

// The rotation angle of the drive at the end of the shear phase, degrees.
double final_rotation_degrees(const DerivedParameters& d) {
  const double tau = d.duration_s, T = d.spinup_s;
  const double rad =
      tau >= T ? d.omega_rad_s * (tau - 0.5 * T) : 0.5 * d.omega_rad_s * tau * tau / T;
  return rad * 180.0 / std::numbers::pi;
}

// The run must be able to do what it is for: steps to run, a drive that turns when the run
// is measured in rotation, samples in the averaging window.
void check_run_length(const Scene& s, const DerivedParameters& d, std::vector<std::string>& w) {
  const std::string f = s.source_path + ": ";
  const bool split = s.kind == SceneKind::split_bottom;
  if (split && d.omega_rad_s == 0.0 && !s.time.steps && !s.time.duration_s)
    throw InputError(
        f +
        "geometry.rotation_hz: 0 (the drive does not turn), so a run measured in rotation "
        "(time.rotation_degrees, " +
        g6(s.time.rotation_degrees.value_or(180.0)) +
        " degrees) has no shear steps; give rotation_hz > 0, or time.duration or time.steps for a "
        "run "
        "without a drive");
  if (d.steps <= 0)
    throw InputError(f + "time: the run has no steps (duration " + g6(d.duration_s) + " s)");
  if (split && d.omega_rad_s == 0.0)
    w.push_back(f + "geometry.rotation_hz: 0: the walls do not turn, nothing is sheared");
  if (!split || !s.averaging.enabled || d.omega_rad_s == 0.0) return;
  const double end_deg = final_rotation_degrees(d);
  const double window_s = d.duration_s * std::max(0.0, 1.0 - s.averaging.start_degrees / end_deg);
  const double samples = std::floor(window_s / std::max(s.averaging.interval_s, d.dt_s));
  const bool whole_run = !s.time.steps && !s.time.duration_s;  // measured in rotation
  std::string what;
  if (!(s.averaging.start_degrees < end_deg))
    what = "averaging.start_degrees: " + g6(s.averaging.start_degrees) +
           " degrees is not before the end of the run (the drive turns " + g6(end_deg) +
           " degrees in the shear phase)";
  else if (samples < 1.0)
    what = "averaging.interval: " + g6(s.averaging.interval_s) + " s is longer than the " +
           g6(window_s) + " s from start_degrees " + g6(s.averaging.start_degrees) +
           " to the end of the run at " + g6(end_deg) + " degrees";
  if (!what.empty() && whole_run)
    throw InputError(
        f + what +
        ": no field sample would be taken; lower it or run longer (time.rotation_degrees)");
  if (!what.empty())
    w.push_back(f + what +
                ": this part of the run takes no field sample (fields.h5 stays empty unless a "
                "restart runs further)");
  else if (samples < 10.0)
    w.push_back(f + "averaging: only " + g6(samples) + " samples between start_degrees " +
                g6(s.averaging.start_degrees) + " and the end of the run at " + g6(end_deg) +
                " degrees: the fields' standard errors will not mean much");
}

// Output cadences below the time step cannot be honoured: every step would write.
void check_output(const Scene& s, const DerivedParameters& d, std::vector<std::string>& w) {
  const std::string f = s.source_path + ": ";
  const OutputSpec& o = s.output;
  const double n = scene_particle_count(s, d);
  const double total_s =
      d.duration_s + (s.kind == SceneKind::split_bottom ? s.preparation.settle_max_s : 0.0);
  if (o.snapshot_interval_s > 0.0 && o.snapshot_interval_s < d.dt_s)
    throw InputError(
        f + "output.snapshot_interval: " + g6(o.snapshot_interval_s) +
        " s is shorter than the time step dt = " + g6(d.dt_s) + " s: a snapshot every step (" +
        g6(static_cast<double>(d.steps)) + " snapshots, about " +
        g6(88.0 * n * static_cast<double>(d.steps) / 1e9) +
        " GB); give at least dt (dt itself: every step) or 0 (the first and final states only)");
  if (o.snapshot_interval_s > 0.0) {
    const double snaps = total_s / o.snapshot_interval_s, bytes = 88.0 * n * snaps;
    if (snaps > 1e4 || bytes > 1e10)
      w.push_back(f + "output.snapshot_interval: about " + g6(std::round(snaps)) + " snapshots, " +
                  g6(bytes / 1e9) + " GB in particles.h5: writing may dominate the run");
  }
  if (o.observables_interval_s > 0.0 && o.observables_interval_s < d.dt_s)
    throw InputError(f + "output.observables_interval: " + g6(o.observables_interval_s) +
                     " s is shorter than the time step dt = " + g6(d.dt_s) +
                     " s; give at least dt (dt itself: a row every step) or 0 (no series)");
  if (o.checkpoint_interval_s > 0.0 && o.checkpoint_interval_s < d.dt_s)
    w.push_back(f + "output.checkpoint_interval: " + g6(o.checkpoint_interval_s) +
                " s is shorter than dt = " + g6(d.dt_s) +
                " s: a checkpoint every step, most of the run will be writing");
}

// |v| without overflow (a velocity of 1e300 has a length, not inf).
double length(Vec3 v) {
  return std::hypot(std::hypot(v.x, v.y), v.z);
}

// A particle (or plane) that moves a radius in one step misses its contacts.
void check_speeds(const Scene& s, const DerivedParameters& d) {
  for (std::size_t i = 0; i < s.particles.list.size(); ++i) {
    const ParticleEntry& p = s.particles.list[i];
    const double v = length(p.velocity_m_s), w = length(p.angular_velocity_rad_s);
    std::string key;
    if (!(v * d.dt_s <= p.radius_m))
      key = "velocity: |v| = " + g6(v) + " m/s moves it " + g6(v * d.dt_s) +
            " m per time step (dt = " + g6(d.dt_s) + " s), more than its radius " + g6(p.radius_m) +
            " m";
    else if (!(w * d.dt_s <= 1.0))
      key = "angular_velocity: |w| = " + g6(w) + " rad/s turns it " + g6(w * d.dt_s) +
            " rad per time step, more than 1 rad";
    if (key.empty()) continue;
    const std::string where =
        s.particles.file.empty()
            ? "particles.list[" + std::to_string(i) + "]."
            : "particles.file: atom " + std::to_string(i + 1) + " (in id order): ";
    throw InputError(s.source_path + ": " + where + key +
                     ": contacts would be missed; lower it (or the time step, time.dt_fraction)");
  }
  for (std::size_t i = 0; i < s.walls.size(); ++i) {
    const double step = std::abs(dot(s.walls[i].velocity_m_s, s.walls[i].normal)) * d.dt_s;
    if (!(step <= d.radius_min_m))
      throw InputError(s.source_path + ": walls[" + std::to_string(i) +
                       "].velocity: the plane moves " + g6(step) +
                       " m per time step along its normal, more than the smallest radius " +
                       g6(d.radius_min_m) + " m: contacts would be missed");
  }
}

// The averaging grid tiles its extent exactly: say when the bin size used is not the one asked.
void note_grid_rounding(const Scene& s, std::vector<std::string>& w) {
  if (!s.averaging.enabled || s.kind != SceneKind::split_bottom) return;
  const GeometrySpec& g = s.geometry;
  const ToroidalGrid grid =
      ToroidalGrid::from_spacing(g.r_inner_m, g.r_outer_m, 0.0, 1.0, s.averaging.dr_m, 1.0, 1.0);
  if (std::abs(grid.dr() - s.averaging.dr_m) <= 1e-12 * s.averaging.dr_m) return;
  w.push_back(s.source_path + ": averaging.dr: " + g6(s.averaging.dr_m) +
              " m does not tile the annulus (" + g6(g.r_outer_m - g.r_inner_m) +
              " m from r_inner to r_outer): the grid uses " + std::to_string(grid.nr) +
              " bins of " + g6(grid.dr()) +
              " m (dz is likewise rounded to tile the bed height at the start of "
              "the shear; run.json says both)");
}

}  // namespace

// The work of closing the glued shells on the material-volume rays (once per run: the
// envelopes of the bottom and both cylinders, each ray cell against the cells within a probe
// radius, d/2): rays every min(d, dr, dz)/4, so it grows as the cube of 1/(bin size) once
// the bins are smaller than a particle.
double material_volume_operations(const Scene& s, const DerivedParameters& d) {
  const GeometrySpec& g = s.geometry;
  const double diameter = 2.0 * d.radius_mean_m;
  const double spacing = 0.25 * std::min({diameter, s.averaging.dr_m, s.averaging.dz_m});
  const double w = 2.0 * std::ceil(0.5 * diameter / spacing) + 1.0;  // cells across the probe
  const double height = g.fill_height_m + 2.0 * s.averaging.dz_m;
  const double theta = g.sector_degrees * std::numbers::pi / 180.0 * g.r_outer_m / spacing;
  const double cells = theta * (2.0 * height + (g.r_outer_m - g.r_inner_m)) / spacing;
  return cells * w * w;
}

// Ray-cell operations per second of the shell closing: 5.5e7 took 4.6 s on the 2-core
// development VM (AMD EPYC, the tiny cell of tests/data/hostile_tiny.toml with bins of d/5).
constexpr double kMaterialVolumeOpsPerSecond = 1.2e7;

// Bins far below a particle cannot hold a field (a bin a tenth of a diameter wide holds a
// hundredth of a particle), and their material volume costs as the cube of 1/(bin size):
// refused below a tenth of the mean diameter; a warning with the cost below half of it, or
// when the closing takes over a minute.
void check_bin_size(const Scene& s, const DerivedParameters& d, std::vector<std::string>& w) {
  if (!s.averaging.enabled || s.kind != SceneKind::split_bottom) return;
  const double diameter = 2.0 * d.radius_mean_m;
  const double seconds = material_volume_operations(s, d) / kMaterialVolumeOpsPerSecond;
  const std::string cost =
      "the material volume's rays (every " +
      g6(0.25 * std::min({diameter, s.averaging.dr_m, s.averaging.dz_m})) + " m) take about " +
      g6(seconds) + " s to close the glued shells when the averaging begins (measured rate " +
      g6(kMaterialVolumeOpsPerSecond) + " ray cells per second)";
  bool warned = false;
  for (const auto& [key, size] :
       {std::pair{"averaging.dr", s.averaging.dr_m}, std::pair{"averaging.dz", s.averaging.dz_m}}) {
    const std::string what = s.source_path + ": " + key + ": " + g6(size) + " m is " +
                             g6(size / diameter) + " of a mean diameter (" + g6(diameter) + " m)";
    if (size < 0.1 * diameter * (1.0 - 1e-9))
      throw InputError(what +
                       ": bins below a tenth of a diameter hold a hundredth of a particle and "
                       "cannot carry a field; " +
                       cost + "; use at least " + g6(0.1 * diameter) +
                       " m (fields are usually taken on bins of one to two diameters)");
    if (size < 0.5 * diameter && !warned) {
      w.push_back(what + ": bins below half a diameter are noisy; " + cost);
      warned = true;
    }
  }
  if (!warned && seconds > 60.0) w.push_back(s.source_path + ": averaging: " + cost);
}

void check_run_plan(const Scene& s, DerivedParameters& d) {
  check_run_length(s, d, d.warnings);
  check_output(s, d, d.warnings);
  check_speeds(s, d);
  check_bin_size(s, d, d.warnings);
  note_grid_rounding(s, d.warnings);
  if (s.kind == SceneKind::split_bottom && d.gravity_m_s2 == 0.0 && s.preparation.packing.empty())
    d.warnings.push_back(
        s.source_path +
        ": gravity.g: 0: nothing packs the fill, the bed stays the loose lattice "
        "and settling only waits for its motion to die out (preparation.settle_ke_fraction); "
        "start from a packing (preparation.packing) for a dense bed");
}

void check_decomposition(const Scene& s, const DerivedParameters& d, int ranks) {
  if (ranks <= 1 || s.parallel.decomposition != ParallelSpec::Decomposition::sectors) return;
  double r_min = s.geometry.r_inner_m + d.radius_min_m;
  if (s.kind == SceneKind::particles) {
    r_min = 1e300;
    for (const ParticleEntry& p : s.particles.list)
      r_min = std::min(r_min, std::hypot(p.position_m.x, p.position_m.y));
  }
  const WedgeTransform wedge(s.kind == SceneKind::split_bottom ? s.geometry.sector_degrees : 360.0);
  const int max_ranks = SectorMap::max_ranks(wedge, r_min, 2.0 * d.radius_max_m + d.skin_m);
  if (ranks > max_ranks)
    throw InputError(s.source_path + ": " + sectors_limit_message(ranks, max_ranks));
}

void check_memory(const Scene& s, const DerivedParameters& d, int ranks) {
  const double n = scene_particle_count(s, d);
  const double machine =
      static_cast<double>(sysconf(_SC_PHYS_PAGES)) * static_cast<double>(sysconf(_SC_PAGE_SIZE));
  // Every rank builds the initial set before keeping its share: the full set must fit once.
  const double need = n * (static_cast<double>(ParticleStore::bytes_per_particle()) +
                           memory_per_particle_bytes() / std::max(1, ranks));
  if (std::isfinite(need) && need < 0.8 * machine) return;
  throw InputError(fmt::format(
      "{}: {}: {:g} particles need about {:g} GB per rank, more than this machine's {:g} GB; use "
      "fewer particles or more ranks on more nodes",
      s.source_path, s.particles.count ? "particles.count" : "geometry.fill_height", n, need / 1e9,
      machine / 1e9));
}

}  // namespace sbdem
