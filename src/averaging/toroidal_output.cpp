// Toroidal averager output: one MPI_Reduce of every block to rank 0, which derives the fields
// Over 400 lines: the fields.h5 and checkpoint layouts of the averager, one per dataset.
// of the whole window and their errors by blocking (blocking.hpp): level 0 is the kept blocks,
// each next level merges neighbouring pairs of raw sums, and at every level each block's
// fields are derived from its sums (the right estimator of a ratio such as mu = tau / p). Per
// element (bin and component) one pass per level gathers the shifted sums that give the
// variance and the lag-1 autocovariance of the block values (shifted by the whole window's
// value, so that nothing cancels); then the level is chosen per element. A bin's levels count
// only where the bin was valid in every block of the level; its errors start at the lowest
// level from which all are. The surface profile of angular velocity is analysed the same way.
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "sbdem/averaging/blocking.hpp"
#include "sbdem/averaging/subsectors.hpp"
#include "sbdem/averaging/toroidal.hpp"
#include "sbdem/core/error.hpp"

namespace sbdem {

namespace {

constexpr const char* kErrorNote =
    "time standard error by blocking, the block length chosen from the data (Jonsson's M-test, "
    "corrected for the correlation left at that block length and for few blocks); NaN where it "
    "cannot be trusted, never a small number: no plateau (no block length past the correlation "
    "time with at least 16 blocks, or the errors of the next two block lengths still rise above "
    "it), fewer than 32 effective independent samples in the window (NAME_neff < 32: the errors "
    "that pass the test there come out too small), or a series that does not vary; a time "
    "average does not see the quenched disorder of one packing (static bins): compare "
    "independent seeds for that";

constexpr const char* kCombinedNote =
    "the larger of the time error (NAME_stderr_time: blocking of the time series) and the "
    "spatial error (NAME_stderr_space: delete-one jackknife over the error_subsectors azimuthal "
    "sub-sectors of the wedge, which also sees the quenched structure of the packing) where "
    "both are stated, the one stated where only one is, NaN where neither is (without "
    "sub-sectors, error_subsectors = 0, the time error alone); neither sees a global property "
    "of one packing such as its bed height: compare independent seeds for that";

constexpr const char* kSpaceNote =
    "spatial standard error: delete-one jackknife over the error_subsectors equal azimuthal "
    "sub-sectors of the wedge (each particle with all it books in the sub-sector of its centre; "
    "each leave-one-out field derived from the other sub-sectors' sums over the whole window, "
    "the material fractions the full wedge's): sqrt((K-1)/K sum (f_(k) - mean)^2); NaN where "
    "the bin is invalid in a leave-one-out sum, where it does not vary, with no sub-sectors, "
    "and for the fields of the mean flow (velocity, angular_velocity, strain_rate, gammadot, "
    "I, I_k, T_gammadot), which fluctuates coherently over the wedge: their error is the time "
    "one";

constexpr const char* kNeffNote =
    "effective number of independent samples behind the standard error (the window's variance "
    "of one block over the squared error; in samples when block_samples = 1 and the bin was "
    "valid in every block, else in blocks of the shortest usable length): an estimate also "
    "where the error is NaN; below 32 no error is stated; NaN for a series that does not vary";

// Every field's values in list order, and where each field starts.
struct Layout {
  std::vector<std::size_t> offset, ncomp;
  std::size_t size = 0;
};

Layout field_layout(std::size_t nb) {
  Layout l;
#define SBDEM_LAYOUT_FIELD(name, nc, unit, doc) \
  l.offset.push_back(l.size), l.ncomp.push_back(nc), l.size += nb * (nc);
  SBDEM_TOROIDAL_FIELDS(SBDEM_LAYOUT_FIELD)
#undef SBDEM_LAYOUT_FIELD
  return l;
}

// Surface profile of one block (or the total): angular velocity and whether it has mass.
void surface_values(const double* s, int n, std::vector<double>& omega,
                    std::vector<std::uint8_t>& ok) {
  omega.assign(static_cast<std::size_t>(n), 0.0);
  ok.assign(static_cast<std::size_t>(n), 0);
  for (int b = 0; b < n; ++b) {
    const double m = s[b * kSurfaceFields + kSurfaceMass];
    if (!(m > 0.0)) continue;
    omega[static_cast<std::size_t>(b)] = s[b * kSurfaceFields + kSurfaceOmega] / m;
    ok[static_cast<std::size_t>(b)] = 1;
  }
}

// Streaming sums of one level: per element, of y = x - shift.
struct LevelAccumulator {
  std::vector<double> s, s2, lag, first, last;
  std::vector<std::uint8_t> usable;  // per group (bin): valid in every block so far
  double n = 0.0;
  LevelAccumulator(std::size_t elements, std::size_t groups)
      : s(elements),
        s2(elements),
        lag(elements),
        first(elements),
        last(elements),
        usable(groups, 1) {}
  void add(const std::vector<double>& x, const std::vector<double>& shift,
           const std::vector<std::size_t>& group_of, const std::vector<std::uint8_t>& ok) {
    for (std::size_t g = 0; g < usable.size(); ++g) usable[g] &= ok[g];
    for (std::size_t e = 0; e < x.size(); ++e) {
      const double y = x[e] - shift[e];
      s[e] += y, s2[e] += y * y;
      if (n > 0.0)
        lag[e] += last[e] * y;
      else
        first[e] = y;
      last[e] = y;
    }
    (void)group_of;
    n += 1.0;
  }
  BlockLevel level(std::size_t e) const {
    BlockLevel l;
    l.n = n;
    if (n < 1.0) return l;
    const double m = s[e] / n;
    l.var = std::max(0.0, s2[e] / n - m * m);
    l.lag1_cov = (lag[e] - m * (2.0 * s[e] - first[e] - last[e]) + (n - 1.0) * m * m) / n;
    return l;
  }
};

// Sums of the next level: neighbouring pairs, the oldest block of an odd level dropped.
void merge_level(std::vector<double>& sums, std::vector<double>& counts, std::size_t bs) {
  const std::size_t n = counts.size(), skip = n % 2, m = (n - skip) / 2;
  std::vector<double> next(m * bs), next_counts(m);
  for (std::size_t j = 0; j < m; ++j) {
    const std::size_t a = skip + 2 * j, b = a + 1;
    for (std::size_t e = 0; e < bs; ++e) next[j * bs + e] = sums[a * bs + e] + sums[b * bs + e];
    next_counts[j] = counts[a] + counts[b];
  }
  sums.swap(next);
  counts.swap(next_counts);
}

struct ErrorResult {
  std::vector<double> stderr_of, n_eff;  // NaN where no error is stated (blocking.hpp)
  std::vector<BlockingVerdict> verdict;
};

// Per element: the levels from the lowest from which its group stayed usable, and the choice
// (value: the element's value over the whole window, the scale below which its variation is
// rounding).
ErrorResult choose_levels(const std::vector<LevelAccumulator>& levels,
                          const std::vector<std::size_t>& group_of,
                          const std::vector<double>& value, std::size_t elements) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  ErrorResult r{std::vector<double>(elements, nan), std::vector<double>(elements, nan),
                std::vector<BlockingVerdict>(elements, BlockingVerdict::too_short)};
  std::vector<BlockLevel> series;
  for (std::size_t e = 0; e < elements; ++e) {
    const std::size_t g = group_of[e];
    std::size_t first = levels.size();
    while (first > 0 && levels[first - 1].usable[g]) --first;
    series.clear();
    for (std::size_t k = first; k < levels.size(); ++k) series.push_back(levels[k].level(e));
    const BlockingResult b = choose_block_level(series, value[e]);
    r.stderr_of[e] = b.stderr_of_mean;
    r.n_eff[e] = b.n_eff;
    r.verdict[e] = b.verdict;
  }
  return r;
}

// The errors of elements whose group (bin) is invalid are 0, as the fields there are.
void clear_where_invalid(ErrorResult& r, const std::vector<std::size_t>& group_of,
                         const std::vector<std::uint8_t>& valid) {
  for (std::size_t e = 0; e < r.stderr_of.size(); ++e)
    if (!valid[group_of[e]]) r.stderr_of[e] = r.n_eff[e] = 0.0;
}

std::vector<std::size_t> shape_of(const ToroidalGrid& g, std::size_t ncomp) {
  std::vector<std::size_t> shape{static_cast<std::size_t>(g.nr), static_cast<std::size_t>(g.nz)};
  if (ncomp == 3) shape.push_back(3);
  if (ncomp == 9) shape.insert(shape.end(), {3, 3});
  return shape;
}

void add_grid(const ToroidalGrid& g, FieldsFile& f) {
  for (int i = 0; i < g.nr; ++i) f.r.push_back(g.r_centre(i));
  for (int k = 0; k < g.nz; ++k) f.z.push_back(g.z_centre(k));
  for (int i = 0; i <= g.nr; ++i) f.r_edges.push_back(g.r_edge(i));
  for (int k = 0; k <= g.nz; ++k) f.z_edges.push_back(g.z_edge(k));
}

std::vector<double> slice(const std::vector<double>& v, std::size_t at, std::size_t n) {
  return {v.begin() + static_cast<std::ptrdiff_t>(at),
          v.begin() + static_cast<std::ptrdiff_t>(at + n)};
}

}  // namespace

FieldConstants ToroidalAverager::constants() const {
  return {cfg_.diameter_mean_m, cfg_.density_kg_m3,     cfg_.stiffness_N_m,
          cfg_.min_particles,   cfg_.min_bulk_fraction, cfg_.gravity_z_m_s2};
}

// From global blocks (laid out as blocks_, with their sample counts): the fields of the whole
// window and, with_errors, their standard errors, effective sample numbers and the surface
// profile's.
FieldsFile ToroidalAverager::assemble(const double* global, const std::vector<double>& block_counts,
                                      bool with_errors, const double* sectors) const {
  const auto nb = static_cast<std::size_t>(grid_.n_bins());
  const std::size_t bs = block_size(), nblocks = block_counts.size();
  const auto ns = static_cast<std::size_t>(n_surface_);
  const FieldConstants c = constants();
  std::vector<double> total(bs, 0.0);
  for (std::size_t j = 0; j < nblocks; ++j)
    for (std::size_t e = 0; e < bs; ++e) total[e] += global[j * bs + e];
  const double n = static_cast<double>(n_samples_);
  const FieldValues fv = derive_fields(grid_, c, total.data(), material_->open_fraction(), n);
  const Layout layout = field_layout(nb);
  std::vector<double> x0, x;
  flatten_fields(fv, x0);
  std::vector<double> omega0;
  std::vector<std::uint8_t> surface_ok0;
  surface_values(total.data() + nb * kSumFields, n_surface_, omega0, surface_ok0);

  // Blocking: level 0 = the complete blocks.
  std::vector<LevelAccumulator> levels, surface_levels;
  std::vector<std::size_t> group_of(layout.size), surface_group(ns);
  for (std::size_t f = 0; f < layout.offset.size(); ++f)
    for (std::size_t e = 0; e < nb * layout.ncomp[f]; ++e)
      group_of[layout.offset[f] + e] = e / layout.ncomp[f];
  for (std::size_t s = 0; s < ns; ++s) surface_group[s] = s;
  std::size_t complete = 0;
  while (complete < nblocks && block_counts[complete] == static_cast<double>(block_length_))
    ++complete;
  std::vector<double> sums, counts;
  if (with_errors && complete >= kMinBlocks) {
    sums.assign(global, global + complete * bs);
    counts.assign(block_counts.begin(),
                  block_counts.begin() + static_cast<std::ptrdiff_t>(complete));
  }
  std::vector<double> omega;
  std::vector<std::uint8_t> sok;
  while (counts.size() >= kMinBlocks) {
    LevelAccumulator acc(layout.size, nb), sacc(ns, ns);
    for (std::size_t j = 0; j < counts.size(); ++j) {
      const FieldValues b =
          derive_fields(grid_, c, &sums[j * bs], material_->open_fraction(), counts[j]);
      flatten_fields(b, x);
      acc.add(x, x0, group_of, b.valid);
      surface_values(&sums[j * bs + nb * kSumFields], n_surface_, omega, sok);
      sacc.add(omega, omega0, surface_group, sok);
    }
    levels.push_back(std::move(acc));
    surface_levels.push_back(std::move(sacc));
    merge_level(sums, counts, bs);
  }
  ErrorResult err = choose_levels(levels, group_of, x0, layout.size);
  ErrorResult serr = choose_levels(surface_levels, surface_group, omega0, ns);
  std::vector<double> err_time = err.stderr_of;
  std::vector<double> space_err(layout.size, std::numeric_limits<double>::quiet_NaN());
  if (with_errors && sectors != nullptr && n_sectors_ > 0)
    space_err = subsector_errors(grid_, c, sectors, n_sectors_, total.data(),
                                 material_->open_fraction(), n);
  for (std::size_t e = 0; e < layout.size; ++e)  // the larger where both are stated
    if (std::isfinite(space_err[e]) && !(err.stderr_of[e] >= space_err[e]))
      err.stderr_of[e] = space_err[e];
  clear_where_invalid(err, group_of, fv.valid);  // 0 there like every field (NaN in the file)
  clear_where_invalid(serr, surface_group, surface_ok0);
  for (std::size_t e = 0; e < layout.size; ++e)
    if (!fv.valid[group_of[e]]) space_err[e] = err_time[e] = 0.0;

  FieldsFile f;
  add_grid(grid_, f);
  std::size_t fi = 0;
  std::vector<double> converged(nb, levels.empty() ? 0.0 : 1.0);
#define SBDEM_OUTPUT_FIELD(name, nc, unit, doc)                                                    \
  {                                                                                                \
    const std::size_t at = layout.offset[fi++], size = nb * (nc);                                  \
    f.fields.push_back(                                                                            \
        {#name, shape_of(grid_, nc), fv.name, unit, doc, !kept_in_invalid_bins(#name)});           \
    f.fields.push_back({#name "_stderr", shape_of(grid_, nc), slice(err.stderr_of, at, size),      \
                        unit, std::string("standard error of " #name ": ") + kCombinedNote});      \
    f.fields.push_back({#name "_stderr_time", shape_of(grid_, nc), slice(err_time, at, size),      \
                        unit, std::string("time standard error of " #name ": ") + kErrorNote});    \
    f.fields.push_back({#name "_stderr_space", shape_of(grid_, nc), slice(space_err, at, size),    \
                        unit, std::string("spatial standard error of " #name ": ") + kSpaceNote}); \
    f.fields.push_back({#name "_neff", shape_of(grid_, nc), slice(err.n_eff, at, size), "1",       \
                        std::string(#name "_stderr: ") + kNeffNote});                              \
    const std::string_view nm(#name);                                                              \
    if (nm == "nu" || nm == "p" || nm == "mu" || nm == "angular_velocity" || nm == "gammadot")     \
      for (std::size_t b = 0; b < nb; ++b)                                                         \
        if (!std::isfinite(err.stderr_of[at + b])) converged[b] = 0.0;                             \
  }
  SBDEM_TOROIDAL_FIELDS(SBDEM_OUTPUT_FIELD)
#undef SBDEM_OUTPUT_FIELD
  for (std::size_t b = 0; b < nb; ++b)
    if (!fv.valid[b]) converged[b] = 0.0;
  f.fields.push_back({"stderr_converged", shape_of(grid_, 1), converged, "1",
                      "1 where the errors (NAME_stderr) of nu, p, mu, angular_velocity and "
                      "gammadot are all stated (a time error by blocking with a plateau and at "
                      "least 32 independent samples, or a spatial error over the sub-sectors); "
                      "0 where any of them is NaN and in invalid bins"});
  f.valid = fv.valid;

  // Surface profile.
  const double ds = (grid_.r_max_m - grid_.r_min_m) / n_surface_;
  for (int s = 0; s < n_surface_; ++s) f.surface_r.push_back(grid_.r_min_m + (s + 0.5) * ds);
  for (int s = 0; s <= n_surface_; ++s) f.surface_r_edges.push_back(grid_.r_min_m + s * ds);
  std::vector<double> mass(ns), valid(ns);
  for (std::size_t s = 0; s < ns; ++s) {
    mass[s] = n > 0.0 ? total[nb * kSumFields + s * kSurfaceFields + kSurfaceMass] / n : 0.0;
    valid[s] = surface_ok0[s];
  }
  f.surface.push_back({"angular_velocity",
                       {ns},
                       omega0,
                       "rad/s",
                       "mass-weighted mean v_theta / r of the free particles whose centre lies "
                       "within 1.5 mean diameters of the free surface above them"});
  f.surface.push_back({"angular_velocity_stderr",
                       {ns},
                       serr.stderr_of,
                       "rad/s",
                       std::string("standard error of angular_velocity: ") + kErrorNote});
  f.surface.push_back({"angular_velocity_neff",
                       {ns},
                       serr.n_eff,
                       "1",
                       std::string("angular_velocity_stderr: ") + kNeffNote});
  f.surface.push_back({"mass", {ns}, mass, "kg", "mean mass of the surface layer per sample"});
  f.surface.push_back({"valid", {ns}, valid, "1", "1 where the surface layer had mass"});
  add_attributes(f);
  f.integer_attrs.push_back({"n_error_levels", static_cast<std::int64_t>(levels.size())});
  f.integer_attrs.push_back({"n_blocks", static_cast<std::int64_t>(complete)});
  f.integer_attrs.push_back({"error_subsectors", static_cast<std::int64_t>(n_sectors_)});
  return f;
}

void ToroidalAverager::add_attributes(FieldsFile& f) const {
  f.integer_attrs = {{"n_samples", n_samples_},
                     {"block_samples", block_length_},
                     {"nr", grid_.nr},
                     {"nz", grid_.nz}};
  f.number_attrs = {{"window_start_s", t_first_s_},
                    {"window_end_s", t_last_s_},
                    {"sector_degrees", cfg_.sector_degrees},
                    {"dr_m", grid_.dr()},
                    {"dz_m", grid_.dz()},
                    {"diameter_mean_m", cfg_.diameter_mean_m},
                    {"density_kg_m3", cfg_.density_kg_m3},
                    {"stiffness_N_m", cfg_.stiffness_N_m},
                    {"min_particles", cfg_.min_particles},
                    {"min_bulk_fraction", cfg_.min_bulk_fraction},
                    {"gravity_z_m_s2", cfg_.gravity_z_m_s2},
                    {"wall_margin_m", cfg_.wall_margin_m},
                    {"probe_radius_m", cfg_.probe_radius_m},
                    {"ray_spacing_m", cfg_.ray_spacing_m}};
  const char* binning =
      cfg_.binning == Binning::volume
          ? "volume: each free particle's count, volume, mass, momentum, fabric and stress "
            "moment sum -l F shared among the bins by the part of its sphere in each; glued "
            "particles are wall"
      : cfg_.binning == Binning::branch
          ? "branch: each free particle shared among the bins by the part of its sphere in "
            "each, each contact's -l F along its branch vector; glued particles are wall"
          : "centre: free particles by centre, contacts (-l F) by contact point, wall contacts "
            "clamped into the edge bins; glued particles are wall";
  f.string_attrs = {
      {"components",
       "vectors and tensors in the local cylindrical basis (r, theta, z), tensors row-major "
       "(nr, nz, 3, 3)"},
      {"binning", binning},
      {"window", window_note_.empty() ? "the samples of this run from averaging.start_degrees on"
                                      : window_note_},
      {"normalisation",
       "densities, stresses and fabric divide by the material volume: the bin volume times its "
       "mean material_fraction (open to free particles, beyond the glued shells, and below the "
       "free surface)"},
      {"valid",
       "valid = 1 where every field of the bin means what its name says: n_samples >= 1, "
       "bulk_fraction >= min_bulk_fraction (the bin is material, beyond the glued shells and "
       "below the free surface, and out of the layered zone wall_margin_m wide next to both), "
       "n_particles >= min_particles, p > 0 and, under gravity, p at least a tenth of the "
       "weight per area of the free material above the bin's centre (gravity_z_m_s2); elsewhere "
       "all fields but the four volume "
       "fractions are 0 (NaN in the file)"},
      {"errors", std::string("NAME_stderr: ") + kCombinedNote +
                     "; NAME_stderr_time: " + kErrorNote + "; NAME_stderr_space: " + kSpaceNote +
                     "; NAME_neff: " + kNeffNote +
                     "; stderr_converged: 1 where the errors of nu, p, mu, angular_velocity and "
                     "gammadot are all stated"}};
}

FieldsFile ToroidalAverager::fields(
    MPI_Comm comm, const std::vector<std::pair<std::string, std::string>>& string_attrs,
    const std::vector<std::pair<std::string, double>>& number_attrs) const {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  std::vector<double> global(rank == 0 ? blocks_.size() : 0);
  MPI_Reduce(blocks_.data(), global.data(), static_cast<int>(blocks_.size()), MPI_DOUBLE, MPI_SUM,
             0, comm);
  std::vector<double> sectors(rank == 0 ? sectors_.size() : 0);
  if (n_sectors_ > 0)
    MPI_Reduce(sectors_.data(), sectors.data(), static_cast<int>(sectors_.size()), MPI_DOUBLE,
               MPI_SUM, 0, comm);
  if (rank != 0) return {};
  FieldsFile f =
      assemble(global.data(), block_counts_, true, n_sectors_ > 0 ? sectors.data() : nullptr);
  f.string_attrs.insert(f.string_attrs.end(), string_attrs.begin(), string_attrs.end());
  f.number_attrs.insert(f.number_attrs.end(), number_attrs.begin(), number_attrs.end());
  return f;
}

// The band centre from the totals, then the errors of its mu, p and nu from its blocks alone.
BandCentre ToroidalAverager::band_centre(MPI_Comm comm) const {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  const std::size_t bs = block_size(), nblocks = block_counts_.size();
  std::vector<double> local(bs, 0.0), total(rank == 0 ? bs : 0);
  for (std::size_t j = 0; j < nblocks; ++j)
    for (std::size_t e = 0; e < bs; ++e) local[e] += blocks_[j * bs + e];
  MPI_Reduce(local.data(), total.data(), static_cast<int>(bs), MPI_DOUBLE, MPI_SUM, 0, comm);
  BandCentre bc;
  if (rank == 0)
    bc = sbdem::band_centre(assemble(total.data(), {static_cast<double>(n_samples_)}, false));
  int bin = bc.found ? bc.bin : -1;
  MPI_Bcast(&bin, 1, MPI_INT, 0, comm);
  if (bin < 0) return bc;
  std::vector<double> mine(nblocks * kSumFields), series(rank == 0 ? mine.size() : 0);
  for (std::size_t j = 0; j < nblocks; ++j)
    std::copy_n(&blocks_[j * bs + static_cast<std::size_t>(bin) * kSumFields], kSumFields,
                &mine[j * kSumFields]);
  MPI_Reduce(mine.data(), series.data(), static_cast<int>(mine.size()), MPI_DOUBLE, MPI_SUM, 0,
             comm);
  if (rank == 0) add_bin_errors(series, bin, bc);
  return bc;
}

// The blocking errors of mu, p and nu of one bin from its block sums (as band_centre gives).
void ToroidalAverager::add_bin_errors(std::vector<double>& sums, int bin, BandCentre& bc) const {
  const int i = bin / grid_.nz, k = bin % grid_.nz;
  ToroidalGrid one = grid_;
  one.r_min_m = grid_.r_edge(i), one.r_max_m = grid_.r_edge(i + 1);
  one.z_min_m = grid_.z_edge(k), one.z_max_m = grid_.z_edge(k + 1);
  one.nr = one.nz = 1;
  const std::vector<double> open{material_->open_fraction()[static_cast<std::size_t>(bin)]};
  const FieldConstants c = constants();
  std::size_t complete = 0;
  while (complete < block_counts_.size() &&
         block_counts_[complete] == static_cast<double>(block_length_))
    ++complete;
  std::vector<double> counts(block_counts_.begin(),
                             block_counts_.begin() + static_cast<std::ptrdiff_t>(complete));
  sums.resize(complete * kSumFields);
  const std::vector<double> x0{bc.mu, bc.p_Pa, bc.nu};
  const std::vector<std::size_t> group{0, 0, 0};
  std::vector<LevelAccumulator> levels;
  while (counts.size() >= kMinBlocks) {
    LevelAccumulator acc(3, 1);
    for (std::size_t j = 0; j < counts.size(); ++j) {
      const FieldValues f = derive_fields(one, c, &sums[j * kSumFields], open, counts[j]);
      acc.add({f.mu[0], f.p[0], f.nu[0]}, x0, group, f.valid);
    }
    levels.push_back(std::move(acc));
    merge_level(sums, counts, kSumFields);
  }
  const ErrorResult e = choose_levels(levels, group, x0, 3);
  bc.mu_stderr = e.stderr_of[0], bc.p_stderr_Pa = e.stderr_of[1], bc.nu_stderr = e.stderr_of[2];
  bc.mu_neff = e.n_eff[0], bc.p_neff = e.n_eff[1], bc.nu_neff = e.n_eff[2];
  bc.mu_error = e.verdict[0], bc.p_error = e.verdict[1], bc.nu_error = e.verdict[2];
  bc.blocks = static_cast<std::int64_t>(complete);
}

std::int64_t ToroidalAverager::write(
    const std::string& path, MPI_Comm comm,
    const std::vector<std::pair<std::string, std::string>>& string_attrs,
    const std::vector<std::pair<std::string, double>>& number_attrs) const {
  const FieldsFile f = fields(comm, string_attrs, number_attrs);
  int rank = 0, ok = 1;
  MPI_Comm_rank(comm, &rank);
  std::string message;
  if (rank == 0) {
    try {
      write_fields_h5(path, f);
    } catch (const std::exception& e) {
      ok = 0;
      message = e.what();
    }
  }
  MPI_Bcast(&ok, 1, MPI_INT, 0, comm);
  if (!ok)  // every rank: a failure of the run (run.json says why), not of one rank
    throw RunFailure(rank == 0 ? message : path + ": rank 0 could not write the fields file");
  std::int64_t n_valid = 0;  // rank 0 (the others hold an empty file)
  for (const std::uint8_t v : f.valid) n_valid += v != 0;
  return n_valid;
}

}  // namespace sbdem
