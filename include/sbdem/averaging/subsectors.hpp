// The spatial error of the toroidal fields (issue 26): the wedge's averaging sums are also
// kept per azimuthal sub-sector (K equal sectors of the wedge, a particle and everything it
// books in the sub-sector of its centre), over the whole window. The error of a field's
// full-wedge value is the delete-one jackknife over the sub-sectors: f_(k) is the field
// derived from the sums of all sub-sectors but k (on a grid of (K-1)/K of the wedge), and
//   se^2 = (K-1)/K sum_k (f_(k) - mean_k f_(k))^2,
// which handles ratios and the nonlinear invariants (mu = tau / p, gammadot from gradients)
// the same way the fields are derived (the leave-one-out values are near the full value, so a
// ratio of noisy sums is not biased as sector-by-sector ratios would be). It sees the time
// noise and the quenched structure of the packing alike, as long as sub-sectors several
// diameters wide are nearly independent; a global property of one packing (its bed height)
// it cannot see. The material fractions (the normaliser) are the full wedge's in every
// sub-sector, and the mean flow of the kinetic stress each sub-sector's own.
// The fields of the mean flow (velocity, angular_velocity, strain_rate, gammadot, I, I_k,
// T_gammadot) get no spatial error: the flow of the band fluctuates coherently over the whole
// wedge, so its sub-sectors are far from independent (demo, 70 degrees, 8 seeds: the seeds'
// variance of angular_velocity was 4.4x the jackknife's) and their error stays the time one.
#pragma once
#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#include "sbdem/averaging/toroidal_fields.hpp"
#include "sbdem/averaging/toroidal_grid.hpp"
#include "sbdem/core/vec3.hpp"

namespace sbdem {

inline constexpr int kMinErrorSubsectors = 4;            // fewer: off (too few for a spread)
inline constexpr int kMaxAutoErrorSubsectors = 16;       // automatic choice at most this
inline constexpr double kSubsectorWidthDiameters = 3.0;  // automatic: at least this wide

// The automatic number of sub-sectors: as many as leave each at least
// kSubsectorWidthDiameters mean diameters wide at the grid's mid radius, at most
// kMaxAutoErrorSubsectors; 0 (off) when that is fewer than kMinErrorSubsectors.
int auto_error_subsectors(double wedge_rad, double r_inner_m, double r_outer_m, double diameter_m);

// Whether a field (SBDEM_TOROIDAL_FIELDS name) is one of the mean flow (no spatial error).
bool of_the_mean_flow(const char* field);

// The sub-sector (0 .. k-1) of the wedge 0 <= theta < wedge_rad that holds x (clamped).
inline int subsector_of(Vec3 x, double wedge_rad, int k) {
  double theta = std::atan2(x.y, x.x);
  if (theta < 0.0) theta += 2.0 * std::numbers::pi;
  const int s = static_cast<int>(theta / wedge_rad * k);
  return s < 0 ? 0 : (s >= k ? k - 1 : s);
}

// Jackknife standard error of the values f_(k) of the K leave-one-out estimates:
// sqrt((K-1)/K sum (f_(k) - mean)^2); NaN with fewer than two or when they do not vary.
double jackknife_stderr(const double* leave_one_out, int k, std::size_t stride = 1);

// Per element of the flattened fields (flatten_fields order): the jackknife error over the
// k sub-sector records (k x bins x kSumFields, summed over the window's samples), NaN where
// the bin is invalid in the full sum or any leave-one-out sum and for the mean flow's fields.
// total: the full wedge's sums (its material fractions are every sub-sector's).
std::vector<double> subsector_errors(const ToroidalGrid& grid, const FieldConstants& c,
                                     const double* sectors, int k, const double* total,
                                     const std::vector<double>& open_fraction, double n_samples);

}  // namespace sbdem
