// Expected errors from the measured scaling, and a run's progress towards a target error (see
// the header).
#include "sbdem/app/error_scaling.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "sbdem/averaging/blocking.hpp"
#include "sbdem/averaging/toroidal_grid.hpp"
#include "sbdem/core/text.hpp"

namespace sbdem {

double band_particles_per_bin(const Scene& s, const DerivedParameters& d) {
  if (s.kind != SceneKind::split_bottom || !s.averaging.enabled) return 0.0;
  const GeometrySpec& g = s.geometry;
  const double wedge = g.sector_degrees * std::numbers::pi / 180.0;
  const ToroidalGrid grid =
      ToroidalGrid::from_spacing(g.r_inner_m, g.r_outer_m, 0.0, 1.0, s.averaging.dr_m, 1.0, wedge);
  const double a_min = d.radius_min_m, a_max = d.radius_max_m;
  const double mean_a3 = a_max > a_min
                             ? (std::pow(a_max, 4) - std::pow(a_min, 4)) / (4.0 * (a_max - a_min))
                             : a_min * a_min * a_min;
  const double particle_volume = 4.0 / 3.0 * std::numbers::pi * mean_a3;
  return s.preparation.fill_fraction * wedge * g.r_split_m * grid.dr() * s.averaging.dz_m /
         particle_volume;
}

double averaging_window_degrees(const Scene& s, const DerivedParameters& d) {
  if (s.kind != SceneKind::split_bottom || !s.averaging.enabled || !(d.omega_rad_s > 0.0))
    return 0.0;
  // The spin-up turns the drive half as far as the full rate would in its time.
  const double turned =
      (d.duration_s - 0.5 * d.spinup_s) * d.omega_rad_s * 180.0 / std::numbers::pi;
  return std::max(0.0, turned - s.averaging.start_degrees);
}

ExpectedErrors expected_errors(double window_degrees, double particles_per_bin) {
  ExpectedErrors e;
  e.window_degrees = window_degrees, e.particles_per_bin = particles_per_bin;
  const double k = std::sqrt(window_degrees * particles_per_bin);
  if (!(k > 0.0)) return e;
  e.rel_mu = kErrorScaleMu / k, e.rel_p = kErrorScaleP / k, e.nu = kErrorScaleNu / k;
  return e;
}

double window_for_rel_error(double target, double particles_per_bin) {
  if (!(target > 0.0) || !(particles_per_bin > 0.0)) return std::numeric_limits<double>::infinity();
  const double k = kErrorScaleMu / target;
  return k * k / particles_per_bin;
}

ErrorTarget error_target(const BandCentre& b, double target, double window_degrees) {
  ErrorTarget t;
  t.target = target, t.window_degrees = window_degrees;
  if (!(target > 0.0) || !b.found) return t;
  if (std::isfinite(b.mu_stderr) && b.mu != 0.0) {
    t.rel_error = b.mu_stderr / std::fabs(b.mu);
    t.reached = t.rel_error <= target;
    t.window_needed_degrees = window_degrees * (t.rel_error / target) * (t.rel_error / target);
    t.basis = "this run's stated error of band mu, scaled as window^-1/2";
  } else {
    // Unstated: the window must reach the forecast error and hold kMinIndependent samples (at
    // the rate this window gives them, mu_neff per window_degrees).
    const double for_samples = b.mu_neff > 0.0 ? window_degrees * kMinIndependent / b.mu_neff : 0.0;
    t.window_needed_degrees =
        std::max({window_degrees, window_for_rel_error(target, b.n_particles), for_samples});
    t.basis =
        "the measured scaling at this bin's particle count and the independent samples so far "
        "(band mu's own error is not stated yet: no plateau or fewer than 32 independent "
        "samples)";
  }
  return t;
}

Json error_target_json(const ErrorTarget& t) {
  return Json{{"target_rel_error", t.target}, {"window_degrees", t.window_degrees},
              {"rel_error_mu", t.rel_error},  {"window_needed_degrees", t.window_needed_degrees},
              {"reached", t.reached},         {"basis", t.basis}};
}

std::string progress_target(const ErrorTarget& t) {
  if (!(t.target > 0.0)) return "";
  std::string s = fmt::format("  target mu {:.3g}%: ", 100.0 * t.target);
  s += std::isfinite(t.rel_error) ? fmt::format("{:.3g}% now", 100.0 * t.rel_error) : "n/a now";
  if (t.reached) return s + " (reached)";
  if (std::isfinite(t.window_needed_degrees))
    s += fmt::format(", about {:.0f} deg of window needed", t.window_needed_degrees);
  return s;
}

}  // namespace sbdem
