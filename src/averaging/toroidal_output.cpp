// Toroidal averager output: one MPI_Reduce of every sum (all blocks, then all per-sample
// mass and momentum) to rank 0, which derives the fields of the whole window and of each
// complete block, takes block standard errors (Welford's update, one pass over the blocks)
// and fills the FieldsFile written by io/fields_h5.
#include <cmath>
#include <stdexcept>

#include "sbdem/averaging/toroidal.hpp"

namespace sbdem {

namespace {

// Sum over samples [s0, s1) of each bin's (sum m v)(sum m v)/(sum m), n_bins x 9.
std::vector<double> kinetic_mean_flow(const double* samples, std::size_t nb, std::int64_t s0,
                                      std::int64_t s1) {
  std::vector<double> out(nb * 9, 0.0);
  for (std::int64_t s = s0; s < s1; ++s)
    for (std::size_t b = 0; b < nb; ++b) {
      const double* q = samples + (static_cast<std::size_t>(s) * nb + b) * kSampleFields;
      if (!(q[0] > 0.0)) continue;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) out[9 * b + 3 * i + j] += q[1 + i] * q[1 + j] / q[0];
    }
  return out;
}

// Running mean and sum of squared deviations of one field over the blocks, per element.
struct BlockStats {
  std::vector<double> n, mean, m2;
  void add(const std::vector<double>& x, const std::vector<std::uint8_t>& valid) {
    if (n.empty()) n.assign(x.size(), 0.0), mean.assign(x.size(), 0.0), m2.assign(x.size(), 0.0);
    const std::size_t ncomp = x.size() / valid.size();
    for (std::size_t e = 0; e < x.size(); ++e) {
      if (!valid[e / ncomp]) continue;
      n[e] += 1.0;
      const double delta = x[e] - mean[e];
      mean[e] += delta / n[e];
      m2[e] += delta * (x[e] - mean[e]);
    }
  }
  // std / sqrt(n) where the total is valid and at least two blocks were, else 0.
  std::vector<double> stderr_of(std::size_t size, const std::vector<std::uint8_t>& valid) const {
    std::vector<double> out(size, 0.0);
    if (n.empty()) return out;
    const std::size_t ncomp = size / valid.size();
    for (std::size_t e = 0; e < size; ++e)
      if (valid[e / ncomp] && n[e] >= 2.0) out[e] = std::sqrt(m2[e] / (n[e] - 1.0) / n[e]);
    return out;
  }
};

struct AllStats {
#define SBDEM_DECLARE_STATS(name, ncomp, unit, doc) BlockStats name;
  SBDEM_TOROIDAL_FIELDS(SBDEM_DECLARE_STATS)
#undef SBDEM_DECLARE_STATS
  void add(const FieldValues& f) {
#define SBDEM_ADD_STATS(name, ncomp, unit, doc) name.add(f.name, f.valid);
    SBDEM_TOROIDAL_FIELDS(SBDEM_ADD_STATS)
#undef SBDEM_ADD_STATS
  }
};

std::vector<std::size_t> shape_of(const ToroidalGrid& g, int ncomp) {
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

// Every field of the list and its standard error, in list order.
void add_fields(const ToroidalGrid& g, const FieldValues& fv, const AllStats& stats,
                FieldsFile& f) {
#define SBDEM_OUTPUT_FIELD(name, ncomp, unit, doc)                          \
  f.fields.push_back({#name, shape_of(g, ncomp), fv.name, unit, doc});      \
  f.fields.push_back({#name "_stderr", shape_of(g, ncomp),                  \
                      stats.name.stderr_of(fv.name.size(), fv.valid), unit, \
                      "standard error of " #name " from block averages"});
  SBDEM_TOROIDAL_FIELDS(SBDEM_OUTPUT_FIELD)
#undef SBDEM_OUTPUT_FIELD
  f.valid = fv.valid;
}

}  // namespace

FieldsFile ToroidalAverager::assemble(const std::vector<double>& global) const {
  const auto nb = static_cast<std::size_t>(grid_.n_bins());
  const std::size_t block_size = nb * kSumFields;
  const std::size_t n_started = block_sums_.size() / block_size;
  const double* samples = global.data() + block_sums_.size();
  const FieldConstants c{cfg_.diameter_mean_m, cfg_.density_kg_m3, cfg_.stiffness_N_m,
                         cfg_.min_particles};
  std::vector<double> total(block_size, 0.0);
  for (std::size_t b = 0; b < n_started; ++b)
    for (std::size_t e = 0; e < block_size; ++e) total[e] += global[b * block_size + e];
  const FieldValues fv =
      derive_fields(grid_, c, total, kinetic_mean_flow(samples, nb, 0, n_samples_),
                    static_cast<double>(n_samples_));
  const std::int64_t L = cfg_.block_samples, n_complete = n_samples_ / L;
  AllStats stats;
  for (std::int64_t b = 0; b < n_complete; ++b) {
    const auto first =
        global.begin() + static_cast<std::ptrdiff_t>(b) * static_cast<std::ptrdiff_t>(block_size);
    const std::vector<double> sums(first, first + static_cast<std::ptrdiff_t>(block_size));
    stats.add(derive_fields(grid_, c, sums, kinetic_mean_flow(samples, nb, b * L, (b + 1) * L),
                            static_cast<double>(L)));
  }
  FieldsFile f;
  add_grid(grid_, f);
  add_fields(grid_, fv, stats, f);
  add_attributes(n_complete, f);
  return f;
}

void ToroidalAverager::add_attributes(std::int64_t n_blocks, FieldsFile& f) const {
  f.integer_attrs = {{"n_samples", n_samples_},
                     {"n_blocks", n_blocks},
                     {"block_samples", cfg_.block_samples},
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
                    {"min_particles", cfg_.min_particles}};
  f.string_attrs = {{"components",
                     "vectors and tensors in the local cylindrical basis (r, theta, z), "
                     "tensors row-major (nr, nz, 3, 3)"},
                    {"binning",
                     "free particles by centre; contacts (-l F, V_p n n) by contact point, "
                     "wall contacts clamped into the edge bins; glued particles are wall"},
                    {"valid",
                     "valid = 1 where n_samples >= 1, n_particles >= min_particles and p > 0; "
                     "all fields are 0 elsewhere"}};
}

FieldsFile ToroidalAverager::fields(
    MPI_Comm comm, const std::vector<std::pair<std::string, std::string>>& string_attrs,
    const std::vector<std::pair<std::string, double>>& number_attrs) const {
  std::vector<double> local = block_sums_;
  local.insert(local.end(), sample_sums_.begin(), sample_sums_.end());
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  std::vector<double> global(rank == 0 ? local.size() : 0);
  MPI_Reduce(local.data(), global.data(), static_cast<int>(local.size()), MPI_DOUBLE, MPI_SUM, 0,
             comm);
  if (rank != 0) return {};
  FieldsFile f = assemble(global);
  f.string_attrs.insert(f.string_attrs.end(), string_attrs.begin(), string_attrs.end());
  f.number_attrs.insert(f.number_attrs.end(), number_attrs.begin(), number_attrs.end());
  return f;
}

void ToroidalAverager::write(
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
  if (!ok)
    throw std::runtime_error(rank == 0 ? message
                                       : path + ": rank 0 could not write the fields file");
}

}  // namespace sbdem
