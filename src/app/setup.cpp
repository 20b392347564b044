// Derived parameters, the checks that need them (the cell holds a fill and its periodic images,
// the run plan means something: check_run_plan) and the initial state of explicit-particle
// scenes. Every refusal is an InputError naming the key; warnings go into d.warnings.
#include "sbdem/app/setup.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

#include "sbdem/app/report.hpp"
#include "sbdem/core/text.hpp"
#include "sbdem/averaging/toroidal_grid.hpp"
#include "sbdem/domain/domain.hpp"
#include "sbdem/domain/ownership.hpp"
#include "sbdem/geometry/split_bottom.hpp"
#include "sbdem/particles/sphere.hpp"

namespace sbdem {

namespace {
void radius_range(const Scene& s, DerivedParameters& d) {
  d.radius_mean_m = s.particles.radius_mean_m;
  if (s.kind == SceneKind::particles && !s.particles.list.empty()) {
    d.radius_min_m = d.radius_max_m = s.particles.list.front().radius_m;
    for (const auto& p : s.particles.list) {
      d.radius_min_m = std::min(d.radius_min_m, p.radius_m);
      d.radius_max_m = std::max(d.radius_max_m, p.radius_m);
    }
    return;
  }
  d.radius_min_m = 2.0 * d.radius_mean_m / (1.0 + s.particles.radius_ratio);
  d.radius_max_m = s.particles.radius_ratio * d.radius_min_m;
}

// Velocity Verlet is stable for omega dt < 2. The stiffest mode is the smallest particle
// held by about 12 contacts: omega^2 = 12 k_n / m_min (the tangential springs with the
// rotational inertia of a sphere give the same frequency for k_t/k_n = 2/7).
void check_time_step(const Scene& s, DerivedParameters& d) {
  d.dt_stable_s = 2.0 / std::sqrt(12.0 * s.material.stiffness_N_m / d.mass_min_kg);
  std::ostringstream m;
  if (d.dt_s > d.dt_stable_s && !s.time.allow_unstable_dt) {
    m << s.source_path << ": time.dt_fraction: dt = t_c/" << s.time.dt_fraction << " = " << d.dt_s
      << " s is above the stability bound " << d.dt_stable_s
      << " s = 2/sqrt(12 k_n/m_min) of the smallest "
      << "particle; use dt_fraction >= " << std::ceil(d.contact_time_s / d.dt_stable_s)
      << " (50 is the default)"
      << (s.kind == SceneKind::split_bottom
              ? ", or a smaller particles.radius_ratio (the smallest particle sets the bound)"
              : "")
      << ", or set time.allow_unstable_dt = true to run anyway";
    throw InputError(m.str());
  }
  if (d.steps_per_contact_min < 10.0) {
    m << s.source_path << ": time.dt_fraction: dt = " << d.dt_s << " s resolves the contact of the smallest pair (t_c = "
      << d.contact_time_min_s << " s) with only " << d.steps_per_contact_min
      << " steps (fewer than 10): restitution and contact forces of small particles lose accuracy";
    d.warnings.push_back(m.str());
  }
}

// The smallest pair has no real contact time (the mean pair has: scene_file checks it). The
// smallest radius is what to change: particles.radius_ratio, or the list's smallest radius.
[[noreturn]] void refuse_overdamped_smallest_pair(const Scene& s, const DerivedParameters& d) {
  const ContactParams& c = d.contact;
  // Underdamped while k_n / m_r > (eta_n / 2 m_r)^2, i.e. m_r > eta_n^2 / (4 k_n).
  const double m_r_min = c.eta_n * c.eta_n / (4.0 * c.k_n);
  const double a_lim =
      std::cbrt(2.0 * m_r_min / (4.0 / 3.0 * std::numbers::pi * s.material.density_kg_m3));
  std::ostringstream m;
  m << s.source_path << ": ";
  if (s.kind == SceneKind::split_bottom)
    m << "particles.radius_ratio, material.restitution: with a_max / a_min = "
      << s.particles.radius_ratio << " the smallest particles (radius " << d.radius_min_m
      << " m) are overdamped in pairs "
      << "(no real contact time with k_n = " << c.k_n << " N/m and eta_n = " << c.eta_n
      << " kg/s); radii must stay above " << a_lim << " m, "
      << (2.0 * d.radius_mean_m / a_lim - 1.0 > 1.0
              ? "so radius_ratio below " + std::to_string(2.0 * d.radius_mean_m / a_lim - 1.0) +
                    " (or raise material.restitution)"
              : std::string("which no radius_ratio >= 1 gives: raise material.restitution"));
  else
    m << "particles.list, material.restitution: the smallest radius " << d.radius_min_m
      << " m makes its pairs overdamped "
      << "(no real contact time with k_n = " << c.k_n << " N/m and eta_n = " << c.eta_n
      << " kg/s); every radius must stay above " << a_lim << " m (or raise material.restitution)";
  throw InputError(m.str());
}

void run_length(const Scene& s, DerivedParameters& d) {
  if (s.time.steps) {
    d.steps = *s.time.steps;
    d.duration_s = static_cast<double>(d.steps) * d.dt_s;
    return;
  }
  double duration = 0.0;
  if (s.time.duration_s) {
    duration = *s.time.duration_s;
  } else if (s.kind == SceneKind::split_bottom && s.geometry.rotation_hz > 0.0) {
    // The spin-up turns the drive half as far as the full rate would in the same time.
    duration = s.time.rotation_degrees.value_or(180.0) / 360.0 / s.geometry.rotation_hz +
               0.5 * d.spinup_s;
  }
  d.steps = static_cast<std::int64_t>(std::ceil(duration / d.dt_s - 1e-9));
  d.duration_s = static_cast<double>(d.steps) * d.dt_s;
}
}  // namespace

namespace {
// A periodic wedge must be one interaction range wide where particles come closest to the
// axis (images beyond the neighbouring wedges are never made), and hold fill sites.
void check_wedge(const Scene& s, const DerivedParameters& d, std::ostringstream& m) {
  const GeometrySpec& g = s.geometry;
  const double range = 2.0 * d.radius_max_m + d.skin_m, r_min = g.r_inner_m + d.radius_min_m;
  const double need_deg = std::asin(std::min(1.0, range / r_min)) * 180.0 / std::numbers::pi;
  if (g.sector_degrees < 360.0 && (range >= r_min || g.sector_degrees < need_deg)) {
    m << s.source_path << ": geometry.sector_degrees: a wedge of " << g.sector_degrees
      << " degrees is " << r_min * std::sin(g.sector_degrees * std::numbers::pi / 180.0)
      << " m wide at r = r_inner + a_min = " << r_min << " m, narrower than one interaction range ("
      << range
      << " m = 2 a_max + skin): particles would miss their periodic images; use sector_degrees >= "
      << std::ceil(need_deg) << (range >= r_min ? " (or 360: the range exceeds r_inner)" : "");
    return;
  }
  if (fill_plan(s, d.radius_min_m, d.radius_max_m).sites_per_layer == 0)
    m << s.source_path << ": geometry.sector_degrees: a wedge of " << g.sector_degrees
      << " degrees holds no fill site (" << 2.142 * d.radius_max_m
      << " m of arc = 2.1 a_max plus 2 %) on any ring between r_inner and r_outer: nothing can be "
         "filled";
}

// The fill lattice of particles.count must stand below the cell's top (10 fill heights plus
// 50 a_max, where the escape guard stops a run).
void check_fill_height(const Scene& s, const DerivedParameters& d, std::ostringstream& m) {
  const FillPlan p = fill_plan(s, d.radius_min_m, d.radius_max_m);
  const double z_max = 10.0 * s.geometry.fill_height_m + 50.0 * d.radius_max_m;
  if (!(p.top_m <= z_max))
    m << s.source_path << ": " << (s.particles.count ? "particles.count" : "geometry.fill_height")
      << ": " << p.count << " particles fill " << p.layers << " layers of the loose fill lattice ("
      << p.sites_per_layer << " sites per layer), a column " << p.top_m
      << " m high, above the cell's limit of " << z_max
      << " m (10 x geometry.fill_height + 50 a_max); raise geometry.fill_height, widen the cell or "
         "lower particles.count";
}
}  // namespace

// The cell must hold particles: an annulus a few particles wide, a fill a few layers deep, a
// wedge wide enough for the periodic images and the fill.
void check_cell_fits(const Scene& s, const DerivedParameters& d) {
  if (s.kind != SceneKind::split_bottom) return;
  const GeometrySpec& g = s.geometry;
  std::ostringstream m;
  if (!(g.r_outer_m - g.r_inner_m >= 4.0 * d.radius_max_m))
    m << s.source_path << ": geometry.r_outer, geometry.r_inner: the annulus is " << g.r_outer_m - g.r_inner_m
      << " m wide, narrower than two of the largest particles (" << 4.0 * d.radius_max_m << " m)";
  else if (!(g.fill_height_m >= 2.0 * d.radius_max_m) || !std::isfinite(g.fill_height_m))
    m << s.source_path << ": geometry.fill_height: " << g.fill_height_m
      << " m does not hold one layer of the largest particles (" << 2.0 * d.radius_max_m << " m)";
  else
    check_wedge(s, d, m);
  if (m.str().empty() && s.preparation.packing.empty()) check_fill_height(s, d, m);
  if (!m.str().empty()) throw InputError(m.str());
}

DerivedParameters derive_parameters(const Scene& s) {
  DerivedParameters d{};
  radius_range(s, d);
  const double rho = s.material.density_kg_m3;
  d.mass_mean_kg = sphere_mass(d.radius_mean_m, rho);
  d.mass_min_kg = sphere_mass(d.radius_min_m, rho);
  d.reduced_mass_kg = 0.5 * d.mass_mean_kg;
  ContactParams& c = d.contact;
  c.k_n = s.material.stiffness_N_m;
  c.eta_n = damping_from_restitution(c.k_n, s.material.restitution, d.reduced_mass_kg);
  c.k_t = s.material.tangential_stiffness_ratio * c.k_n;
  c.eta_t = s.material.tangential_damping_ratio * c.eta_n;
  c.mu_p = s.material.friction;
  d.contact_time_s = contact_time(c.k_n, c.eta_n, d.reduced_mass_kg);
  d.contact_time_min_s = contact_time(c.k_n, c.eta_n, 0.5 * d.mass_min_kg);
  if (!std::isfinite(d.contact_time_s) || !std::isfinite(d.contact_time_min_s))
    refuse_overdamped_smallest_pair(s, d);
  d.dt_s = d.contact_time_s / s.time.dt_fraction;
  d.steps_per_contact_min = d.contact_time_min_s / d.dt_s;
  check_time_step(s, d);
  d.gravity_m_s2 = norm(s.gravity_m_s2);
  d.omega_rad_s = s.kind == SceneKind::split_bottom ? 2.0 * std::numbers::pi * s.geometry.rotation_hz : 0.0;
  d.spinup_s = d.omega_rad_s > 0.0 ? 2.0 * s.time.spinup_degrees * std::numbers::pi / 180.0 / d.omega_rad_s
                                   : 0.0;
  d.skin_m = s.neighbors.skin_fraction * 2.0 * d.radius_mean_m;
  check_cell_fits(s, d);
  const double diameter = 2.0 * d.radius_mean_m;
  const double inf = std::numeric_limits<double>::infinity();
  d.T_k_s = std::sqrt(d.mass_mean_kg / c.k_n);
  d.T_eta_s = c.eta_n > 0.0 ? d.mass_mean_kg / c.eta_n : inf;
  d.T_g_s = d.gravity_m_s2 > 0.0 ? std::sqrt(diameter / d.gravity_m_s2) : inf;
  d.T_omega_s = d.omega_rad_s > 0.0 ? 2.0 * std::numbers::pi / d.omega_rad_s : inf;
  d.kappa_g = d.T_k_s / d.T_g_s;
  d.kappa = d.kappa_g * d.kappa_g;
  run_length(s, d);
  return d;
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

void check_run_plan(const Scene& s, DerivedParameters& d) {
  check_run_length(s, d, d.warnings);
  check_output(s, d, d.warnings);
  check_speeds(s, d);
  note_grid_rounding(s, d.warnings);
  if (s.kind == SceneKind::split_bottom && d.gravity_m_s2 == 0.0 && s.preparation.packing.empty())
    d.warnings.push_back(
        s.source_path +
        ": gravity.g: 0: nothing packs the fill, the bed stays the loose lattice "
        "and settling only waits for its motion to die out (preparation.settle_ke_fraction); "
        "start from a packing (preparation.packing) for a dense bed");
}

double settle_energy_scale_J(const DerivedParameters& d) {
  const double diameter = 2.0 * d.radius_mean_m;
  if (d.gravity_m_s2 > 0.0) return d.mass_mean_kg * d.gravity_m_s2 * diameter;
  const double v = diameter / d.contact_time_s;  // a diameter per contact time
  return d.mass_mean_kg * v * v;
}

double scene_particle_count(const Scene& s, const DerivedParameters& d) {
  if (s.kind == SceneKind::particles) return static_cast<double>(s.particles.list.size());
  return split_bottom_count_estimate(s, d.radius_min_m, d.radius_max_m);
}

void check_decomposition(const Scene& s, const DerivedParameters& d, int ranks) {
  if (ranks <= 1 || s.parallel.decomposition != "sectors") return;
  double r_min = s.geometry.r_inner_m + d.radius_min_m;
  if (s.kind == SceneKind::particles) {
    r_min = 1e300;
    for (const ParticleEntry& p : s.particles.list) r_min = std::min(r_min, std::hypot(p.position_m.x, p.position_m.y));
  }
  const WedgeTransform wedge(s.kind == SceneKind::split_bottom ? s.geometry.sector_degrees : 360.0);
  const int max_ranks = SectorMap::max_ranks(wedge, r_min, 2.0 * d.radius_max_m + d.skin_m);
  if (ranks > max_ranks) throw InputError(s.source_path + ": " + sectors_limit_message(ranks, max_ranks));
}

void check_memory(const Scene& s, const DerivedParameters& d, int ranks) {
  const double n = scene_particle_count(s, d);
  const double machine = static_cast<double>(sysconf(_SC_PHYS_PAGES)) * static_cast<double>(sysconf(_SC_PAGE_SIZE));
  // Every rank builds the initial set before keeping its share: the full set must fit once.
  const double need = n * (static_cast<double>(ParticleStore::bytes_per_particle()) +
                           memory_per_particle_bytes() / std::max(1, ranks));
  if (std::isfinite(need) && need < 0.8 * machine) return;
  std::ostringstream m;
  m << s.source_path << ": " << (s.particles.count ? "particles.count" : "geometry.fill_height") << ": " << n
    << " particles need about " << need / 1e9 << " GB per rank, more than this machine's " << machine / 1e9
    << " GB; use fewer particles or more ranks on more nodes";
  throw InputError(m.str());
}

EngineConfig engine_config(const Scene& s, const DerivedParameters& d) {
  EngineConfig e;
  e.contact = d.contact;
  e.dt_s = d.dt_s;
  e.skin_m = d.skin_m;
  e.gravity_m_s2 = s.gravity_m_s2;
  e.friction = s.material.friction > 0.0;
  e.store_pair_forces = s.averaging.enabled;  // only the averaging reads the pairs' forces
  e.sector_degrees = s.kind == SceneKind::split_bottom ? s.geometry.sector_degrees : 360.0;
  e.decomposition = s.parallel.decomposition == "metis"     ? DecompositionKind::metis
                    : s.parallel.decomposition == "sectors" ? DecompositionKind::sectors
                                                            : DecompositionKind::automatic;
  return e;
}

InitialState particles_scene_state(const Scene& s) {
  InitialState st;
  const double rho = s.material.density_kg_m3;
  std::int64_t gid = 0;
  for (const ParticleEntry& p : s.particles.list) {
    const Motion m = p.fixed ? Motion::fixed : Motion::free;
    const Vec3 v = p.fixed ? Vec3{} : p.velocity_m_s;
    const Vec3 w = p.fixed ? Vec3{} : p.angular_velocity_rad_s;
    st.particles.push_back(gid++, p.position_m, v, w, p.radius_m, sphere_mass(p.radius_m, rho), m);
  }
  for (const WallEntry& w : s.walls) {
    if (w.kind == "cylinder")
      st.walls.push_back(CylinderWall{w.radius_m, w.side == "inside", 0.0});
    else
      st.walls.push_back(PlaneWall{w.point_m, w.normal, w.velocity_m_s});
  }
  return st;
}

RestartState restart_state(const Checkpoint& c) {
  RestartState rs;
  rs.springs = c.springs;
  rs.time_s = c.info.time_s;
  rs.step = c.info.step;
  rs.drive = Drive{c.info.drive_omega_rad_s, c.info.drive_start_time_s};
  return rs;
}

}  // namespace sbdem
