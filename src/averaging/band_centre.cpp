// Band centre of a fields file (see the header): two scans of the (r, z) grid.
#include "sbdem/averaging/band_centre.hpp"

#include <cmath>
#include <string>

namespace sbdem {

namespace {

// Value of field name at bin (i, k) of an (nr, nz) grid, 0 if the file lacks it.
double at(const FieldsFile& f, const std::string& name, std::size_t i, std::size_t k) {
  const FieldDataset* d = f.find(name);
  const std::size_t at = i * f.z.size() + k;
  return d != nullptr && at < d->values.size() ? d->values[at] : 0.0;
}

// Row index nearest half the top edge of the highest row with a valid bin (nz if none).
std::size_t mid_height_row(const FieldsFile& f) {
  const std::size_t nr = f.r.size(), nz = f.z.size();
  std::size_t top_row = nz;
  for (std::size_t k = 0; k < nz; ++k)
    for (std::size_t i = 0; i < nr; ++i)
      if (f.valid[i * nz + k] != 0) top_row = k;
  if (top_row == nz || f.z_edges.size() != nz + 1) return nz;
  const double half = 0.5 * f.z_edges[top_row + 1];
  std::size_t best = 0;
  for (std::size_t k = 1; k < nz; ++k)
    if (std::abs(f.z[k] - half) < std::abs(f.z[best] - half)) best = k;
  return best;
}

}  // namespace

BandCentre band_centre(const FieldsFile& f) {
  BandCentre b;
  const std::size_t nr = f.r.size(), nz = f.z.size();
  if (f.valid.size() != nr * nz || nz == 0) return b;
  const std::size_t k = mid_height_row(f);
  if (k == nz) return b;
  std::size_t best = nr;
  for (std::size_t i = 0; i < nr; ++i)
    if (f.valid[i * nz + k] != 0 &&
        (best == nr || at(f, "gammadot", i, k) > at(f, "gammadot", best, k)))
      best = i;
  if (best == nr) return b;
  b.found = true;
  b.r_m = f.r[best], b.z_m = f.z[k];
  b.mu = at(f, "mu", best, k), b.mu_stderr = at(f, "mu_stderr", best, k);
  b.p_Pa = at(f, "p", best, k), b.p_stderr_Pa = at(f, "p_stderr", best, k);
  b.nu = at(f, "nu", best, k), b.nu_stderr = at(f, "nu_stderr", best, k);
  b.gammadot_1_s = at(f, "gammadot", best, k), b.I = at(f, "I", best, k);
  b.n_particles = at(f, "n_particles", best, k);
  b.mu_neff = at(f, "mu_neff", best, k), b.p_neff = at(f, "p_neff", best, k);
  b.nu_neff = at(f, "nu_neff", best, k);
  // A file holds no verdicts: a finite error was stated, a NaN one was not (no plateau or
  // too few independent samples; add_bin_errors says which for a running averager).
  auto verdict = [](double e) {
    return std::isfinite(e) && e > 0.0 ? BlockingVerdict::stated : BlockingVerdict::no_plateau;
  };
  b.mu_error = verdict(b.mu_stderr), b.p_error = verdict(b.p_stderr_Pa);
  b.nu_error = verdict(b.nu_stderr);
  b.bin = static_cast<int>(best * nz + k);
  for (const auto& [name, value] : f.integer_attrs)
    if (name == "n_blocks") b.blocks = value;
  return b;
}

}  // namespace sbdem
