// Derived parameters (see the header). The checks name the key to change; warnings go into
// d.warnings.
#include "sbdem/model/derived.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

#include "sbdem/contact/laws.hpp"
#include "sbdem/core/text.hpp"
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
  d.dt_stable_s = 2.0 / std::sqrt(12.0 * d.contact.k_n / d.mass_min_kg);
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
    m << s.source_path << ": time.dt_fraction: dt = " << d.dt_s
      << " s resolves the contact of the smallest pair (t_c = " << d.contact_time_min_s
      << " s) with only " << d.steps_per_contact_min
      << " steps (fewer than 10): restitution and contact forces of small particles lose accuracy";
    d.warnings.push_back(m.str());
  }
}

// The contact law needs a real (underdamped) contact time for a pair of mean particles (a
// mass that underflows to 0 gives none either).
void check_mean_pair(const Scene& s, const DerivedParameters& d) {
  const double t_c = d.contact_time_s;
  if (t_c > 0.0 && std::isfinite(t_c)) return;
  const ContactParams& c = d.contact;
  throw InputError(s.source_path + ": material.restitution, material.stiffness: a pair of mean " +
                   "particles (radius " + shortest(d.radius_mean_m) + " m, reduced mass " +
                   shortest(d.reduced_mass_kg) + " kg) has no real contact time (overdamped: " +
                   "k_n = " + shortest(c.k_n) + " N/m, eta_n = " + shortest(c.eta_n) + " kg/s)");
}

// The smallest pair has no real contact time (the mean pair has: check_mean_pair). The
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

// The most steps a run may take: 2^50 (1.1e15, years of any machine), far below the 64-bit
// step counter's limit, so no step count, end step or particle-step product overflows.
constexpr std::int64_t kMaxSteps = std::int64_t{1} << 50;

[[noreturn]] void too_many_steps(const Scene& s, const char* key, double steps) {
  std::ostringstream m;
  m << s.source_path << ": " << key << ": " << steps
    << " steps is more than a run can take (at most " << static_cast<double>(kMaxSteps)
    << ", about 1e15; the step counter would overflow)";
  throw InputError(m.str());
}

void run_length(const Scene& s, DerivedParameters& d) {
  if (s.time.steps) {
    if (*s.time.steps > kMaxSteps)
      too_many_steps(s, "time.steps", static_cast<double>(*s.time.steps));
    d.steps = *s.time.steps;
    d.duration_s = static_cast<double>(d.steps) * d.dt_s;
    return;
  }
  double duration = 0.0;
  if (s.time.duration_s) {
    duration = *s.time.duration_s;
  } else if (s.kind == SceneKind::split_bottom && s.geometry.rotation_hz > 0.0) {
    // The spin-up turns the drive half as far as the full rate would in the same time.
    duration =
        s.time.rotation_degrees.value_or(180.0) / 360.0 / s.geometry.rotation_hz + 0.5 * d.spinup_s;
  }
  const double steps = std::ceil(duration / d.dt_s - 1e-9);
  if (!(steps <= static_cast<double>(kMaxSteps)))
    too_many_steps(s, s.time.duration_s ? "time.duration" : "time.rotation_degrees", steps);
  d.steps = static_cast<std::int64_t>(steps);
  d.duration_s = static_cast<double>(d.steps) * d.dt_s;
}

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

// The cell must hold particles: an annulus a few particles wide, a fill a few layers deep, a
// wedge wide enough for the periodic images and the fill.
void check_cell_fits(const Scene& s, const DerivedParameters& d) {
  if (s.kind != SceneKind::split_bottom) return;
  const GeometrySpec& g = s.geometry;
  std::ostringstream m;
  if (!(g.r_outer_m - g.r_inner_m >= 4.0 * d.radius_max_m))
    m << s.source_path << ": geometry.r_outer, geometry.r_inner: the annulus is "
      << g.r_outer_m - g.r_inner_m << " m wide, narrower than two of the largest particles ("
      << 4.0 * d.radius_max_m << " m)";
  else if (!(g.fill_height_m >= 2.0 * d.radius_max_m) || !std::isfinite(g.fill_height_m))
    m << s.source_path << ": geometry.fill_height: " << g.fill_height_m
      << " m does not hold one layer of the largest particles (" << 2.0 * d.radius_max_m << " m)";
  else
    check_wedge(s, d, m);
  if (m.str().empty() && s.preparation.packing.empty()) check_fill_height(s, d, m);
  if (!m.str().empty()) throw InputError(m.str());
}
}  // namespace

DerivedParameters derive_parameters(const Scene& s) {
  DerivedParameters d{};
  radius_range(s, d);
  const double rho = s.material.density_kg_m3;
  d.mass_mean_kg = sphere_mass(d.radius_mean_m, rho);
  d.mass_min_kg = sphere_mass(d.radius_min_m, rho);
  d.reduced_mass_kg = 0.5 * d.mass_mean_kg;
  ContactParams& c = d.contact;
  visit_law(s.material.contact_law, [&](auto law) {  // a mean pair, and the smallest
    using L = decltype(law);
    c = L::from_material(s.material, 0.5 * d.radius_mean_m, d.reduced_mass_kg);
    d.contact_time_s = L::contact_time_s(c, 0.5 * d.radius_mean_m, d.reduced_mass_kg);
    d.contact_time_min_s = L::contact_time_s(c, 0.5 * d.radius_min_m, 0.5 * d.mass_min_kg);
  });
  c.rolling.mu_r = s.material.rolling_friction;  // any law (contact/rolling.hpp)
  c.rolling.damping_ratio = s.material.rolling_damping;
  c.rolling.mass_per_cubic_radius = 4.0 / 3.0 * std::numbers::pi * rho;
  check_mean_pair(s, d);
  if (!std::isfinite(d.contact_time_s) || !std::isfinite(d.contact_time_min_s))
    refuse_overdamped_smallest_pair(s, d);
  d.dt_s = d.contact_time_s / s.time.dt_fraction;
  d.steps_per_contact_min = d.contact_time_min_s / d.dt_s;
  check_time_step(s, d);
  d.gravity_m_s2 = norm(s.gravity_m_s2);
  d.omega_rad_s =
      s.kind == SceneKind::split_bottom ? 2.0 * std::numbers::pi * s.geometry.rotation_hz : 0.0;
  d.spinup_s = d.omega_rad_s > 0.0
                   ? 2.0 * s.time.spinup_degrees * std::numbers::pi / 180.0 / d.omega_rad_s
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

double settle_energy_scale_J(const DerivedParameters& d) {
  const double diameter = 2.0 * d.radius_mean_m;
  if (d.gravity_m_s2 > 0.0) return d.mass_mean_kg * d.gravity_m_s2 * diameter;
  const double v = diameter / d.contact_time_s;  // a diameter per contact time
  return d.mass_mean_kg * v * v;
}

double linear_stiffness_N_m(const Scene& s) {
  if (s.material.contact_law == ContactLawKind::hooke) return s.material.stiffness_N_m;
  return derive_parameters(s).contact.k_n;
}

double scene_particle_count(const Scene& s, const DerivedParameters& d) {
  if (s.kind == SceneKind::particles) return static_cast<double>(s.particles.list.size());
  return split_bottom_count_estimate(s, d.radius_min_m, d.radius_max_m);
}

}  // namespace sbdem
