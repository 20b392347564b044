// The shear-band centre at mid-height of a fields file, picked as tools/fields.py picks it:
// the row of bins whose centre is nearest half the top of the valid region, and in it the
// valid bin of largest gammadot. Its mu, p and nu come with their standard errors (NAME_stderr,
// blocking with the block length chosen from the data: NaN where it cannot be trusted, i.e.
// no plateau, fewer than kMinIndependent independent samples, too few blocks yet; the verdict
// says which) and effective numbers of independent samples (NAME_neff), so that a run can
// report how its statistical error shrinks with run time.
#pragma once
#include <cstdint>
#include <limits>

#include "sbdem/averaging/blocking.hpp"
#include "sbdem/io/fields_h5.hpp"

namespace sbdem {

struct BandCentre {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  bool found = false;  // false: no valid bin at mid-height (yet)
  double r_m = 0.0, z_m = 0.0;
  double mu = 0.0, mu_stderr = kNaN;
  double p_Pa = 0.0, p_stderr_Pa = kNaN;
  double nu = 0.0, nu_stderr = kNaN;
  double gammadot_1_s = 0.0, I = 0.0;
  double n_particles = 0.0;  // mean particles in the bin
  double mu_neff = kNaN, p_neff = kNaN, nu_neff = kNaN;
  // Whether each error is stated and why not (a file read back: stated where it is finite).
  BlockingVerdict mu_error = BlockingVerdict::too_short, p_error = BlockingVerdict::too_short,
                  nu_error = BlockingVerdict::too_short;
  std::int64_t blocks = 0;  // complete blocks behind the standard errors
  int bin = -1;             // flat index of the bin in the grid
};

BandCentre band_centre(const FieldsFile& f);

}  // namespace sbdem
