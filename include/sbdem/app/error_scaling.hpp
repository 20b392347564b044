// A run's statistical error against its run time (issue 26, item 5): the error of the band
// centre's time averages expected for an averaging window, from a scaling measured on the
// demo's independent seeds, the reference run and the paper-cell sweep
// (validation/error_coverage/scaling.py and scaling.json):
//     relative error of mu (and of p) = C / sqrt(W N),   error of nu = C_nu / sqrt(W N),
// W the window in degrees of rotation, N the particles per bin at the band centre estimated
// from the scene: fill_fraction x Theta x r_split x dr x dz / V_p (Theta the wedge, dr the
// grid's radial bin, dz the one asked for, V_p the mean particle volume). A fixed correlation
// strain in the band (a fixed rotation angle) gives W^-1/2, the variance of one sample of a
// bin falls as 1/N. Measured over 10 sources (the spread of 8-16 demo seeds at 40 and 120
// degrees, four groups; the stated errors of the reference run and five paper-cell sweep
// points: W 40-150 degrees, N 30-250, 0.01-0.5 rev/s, g 1-10): C_mu = 1.96 (1.43-2.64, scatter
// x1.18), C_p = 0.84 (0.53-1.30; the seeds' spread of p includes their bed heights), C_nu = 0.17
// (0.06-0.35, rough: nu's seeds differ beyond its time error). It holds while samples come
// faster than the correlation time (1-3 degrees in the band).
// With a target relative error of mu (averaging.target_rel_error), error_target says whether
// a run has reached it and the window it needs: from its own stated error where there is one
// (W (rel / target)^2), else from the scaling.
#pragma once
#include <limits>

#include "sbdem/averaging/band_centre.hpp"
#include "sbdem/io/json.hpp"
#include "sbdem/model/derived.hpp"
#include "sbdem/scene/scene.hpp"

namespace sbdem {

inline constexpr double kErrorScaleMu = 1.96;  // C_mu (relative error of mu)
inline constexpr double kErrorScaleP = 0.84;   // C_p (relative error of p)
inline constexpr double kErrorScaleNu = 0.17;  // C_nu (error of nu)
inline constexpr const char* kErrorScaling =
    "the scaling measured in validation/error_coverage: relative error = C / sqrt(window in "
    "degrees x particles per bin), C_mu 1.96, C_p 0.84; nu's error C_nu 0.17 / sqrt(...)";

// Particles per bin at the band centre (split_bottom scenes with averaging; 0 otherwise).
double band_particles_per_bin(const Scene& s, const DerivedParameters& d);
// The averaging window in degrees of rotation the scene asks for (0 without one).
double averaging_window_degrees(const Scene& s, const DerivedParameters& d);

struct ExpectedErrors {
  double window_degrees = 0.0, particles_per_bin = 0.0;
  double rel_mu = 0.0, rel_p = 0.0, nu = 0.0;  // 1 sigma
};
ExpectedErrors expected_errors(double window_degrees, double particles_per_bin);
// The window (degrees) at which mu's relative error is expected to reach target.
double window_for_rel_error(double target, double particles_per_bin);

// Band mu against a target relative error (0: none).
struct ErrorTarget {
  double target = 0.0;                                          // relative error asked for
  double window_degrees = 0.0;                                  // averaged so far
  double rel_error = std::numeric_limits<double>::quiet_NaN();  // now (NaN: not stated)
  double window_needed_degrees = std::numeric_limits<double>::quiet_NaN();
  bool reached = false;  // the stated relative error is at or below target
  const char* basis = "";
};
// window_degrees: the window averaged so far; b: the band centre (found, with its errors).
ErrorTarget error_target(const BandCentre& b, double target, double window_degrees);
Json error_target_json(const ErrorTarget& t);
// "  target mu 2% : 3.1% now, about 160 deg needed" (empty without a target).
std::string progress_target(const ErrorTarget& t);

}  // namespace sbdem
