// The shear-band centre at mid-height of a fields file, picked as tools/fields.py picks it:
// the row of bins whose centre is nearest half the top of the valid region, and in it the
// valid bin of largest gammadot. Its mu, p and nu come with their standard errors (NAME_stderr,
// blocking with the block length chosen from the data; 0 while too few blocks are complete)
// and effective numbers of independent samples (NAME_neff), so that a run can report how its
// statistical error shrinks with run time.
#pragma once
#include <cstdint>

#include "sbdem/io/fields_h5.hpp"

namespace sbdem {

struct BandCentre {
  bool found = false;  // false: no valid bin at mid-height (yet)
  double r_m = 0.0, z_m = 0.0;
  double mu = 0.0, mu_stderr = 0.0;
  double p_Pa = 0.0, p_stderr_Pa = 0.0;
  double nu = 0.0, nu_stderr = 0.0;
  double gammadot_1_s = 0.0, I = 0.0;
  double mu_neff = 0.0, p_neff = 0.0, nu_neff = 0.0;
  std::int64_t blocks = 0;  // complete blocks behind the standard errors
  int bin = -1;             // flat index of the bin in the grid
};

BandCentre band_centre(const FieldsFile& f);

}  // namespace sbdem
