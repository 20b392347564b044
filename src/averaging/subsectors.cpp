// Sub-sector errors (subsectors.hpp): the automatic sub-sector count and the delete-one
// jackknife over the sub-sectors' sums. Each leave-one-out record is the sum of all
// sub-sectors minus one, with the full wedge's material fractions, derived on a grid of
// (K-1)/K of the wedge exactly as the full fields are (derive_fields); each element's error
// is the jackknife spread of its K values, but for the fields of the mean flow.
#include "sbdem/averaging/subsectors.hpp"

#include <algorithm>
#include <limits>
#include <string_view>

namespace sbdem {

bool of_the_mean_flow(const char* field) {
  const std::string_view n(field);
  return n == "velocity" || n == "angular_velocity" || n == "strain_rate" || n == "gammadot" ||
         n == "I" || n == "I_k" || n == "T_gammadot";
}

int auto_error_subsectors(double wedge_rad, double r_inner_m, double r_outer_m, double diameter_m) {
  if (!(diameter_m > 0.0) || !(wedge_rad > 0.0)) return 0;
  const double arc_m = wedge_rad * 0.5 * (r_inner_m + r_outer_m);
  const int k = std::min(kMaxAutoErrorSubsectors,
                         static_cast<int>(arc_m / (kSubsectorWidthDiameters * diameter_m)));
  return k >= kMinErrorSubsectors ? k : 0;
}

double jackknife_stderr(const double* f, int k, std::size_t stride) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (k < 2) return nan;
  double mean = 0.0;
  for (int j = 0; j < k; ++j) mean += f[j * stride];
  mean /= k;
  double ss = 0.0;
  for (int j = 0; j < k; ++j) {
    const double d = f[j * stride] - mean;
    ss += d * d;
  }
  const double var = (k - 1.0) / k * ss;
  return var > 0.0 && std::isfinite(var) ? std::sqrt(var) : nan;
}

std::vector<double> subsector_errors(const ToroidalGrid& grid, const FieldConstants& c,
                                     const double* sectors, int k, const double* total,
                                     const std::vector<double>& open_fraction, double n_samples) {
  const auto nb = static_cast<std::size_t>(grid.n_bins());
  const std::size_t rec = nb * kSumFields;
  std::vector<double> all(rec, 0.0);
  for (int j = 0; j < k; ++j)
    for (std::size_t e = 0; e < rec; ++e) all[e] += sectors[j * rec + e];
  ToroidalGrid g = grid;
  g.wedge_rad = grid.wedge_rad * (k - 1.0) / k;
  std::vector<double> loo(rec), x, values;  // values: k x elements
  std::vector<std::uint8_t> valid(nb, 1);
  std::size_t elements = 0;
  for (int j = 0; j < k; ++j) {
    for (std::size_t e = 0; e < rec; ++e) loo[e] = all[e] - sectors[j * rec + e];
    for (std::size_t b = 0; b < nb; ++b)
      for (const int f : {kSumMaterial, kSumBelow, kSumBulk})
        loo[b * kSumFields + f] = total[b * kSumFields + f];
    const FieldValues fv = derive_fields(g, c, loo.data(), open_fraction, n_samples);
    flatten_fields(fv, x);
    elements = x.size();
    values.insert(values.end(), x.begin(), x.end());
    for (std::size_t b = 0; b < nb; ++b) valid[b] &= fv.valid[b];
  }
  // The bin of each element (fields follow one another, nb x components each), and whether
  // its field is one of the mean flow (no spatial error).
  std::vector<std::size_t> bin_of;
  std::vector<std::uint8_t> flow;
  bin_of.reserve(elements);
#define SBDEM_SUBSECTOR_BIN(name, nc, unit, doc)     \
  for (std::size_t e = 0; e < nb * (nc); ++e) {      \
    bin_of.push_back(e / (nc));                      \
    flow.push_back(of_the_mean_flow(#name) ? 1 : 0); \
  }
  SBDEM_TOROIDAL_FIELDS(SBDEM_SUBSECTOR_BIN)
#undef SBDEM_SUBSECTOR_BIN
  std::vector<double> out(elements, std::numeric_limits<double>::quiet_NaN());
  for (std::size_t e = 0; e < elements; ++e)
    if (valid[bin_of[e]] && !flow[e]) out[e] = jackknife_stderr(&values[e], k, elements);
  return out;
}

}  // namespace sbdem
