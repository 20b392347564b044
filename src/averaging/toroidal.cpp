// Toroidal averager: sampling (particle and contact sums per bin, see toroidal.hpp) and the
// checkpoint of the accumulators. The reduction and the fields file are in
// toroidal_output.cpp.
#include "sbdem/averaging/toroidal.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <variant>

namespace sbdem {

namespace {

bool is_free(const ParticleStore& ps, std::size_t k) {
  return ps.motion[k] == static_cast<std::uint8_t>(Motion::free);
}

double sphere_volume(double a) {
  return 4.0 / 3.0 * std::numbers::pi * a * a * a;
}

// dst (row-major 3x3) += w a b^T
void add_outer(double* dst, Vec3 a, Vec3 b, double w) {
  const double av[3] = {a.x, a.y, a.z}, bv[3] = {b.x, b.y, b.z};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) dst[3 * i + j] += w * av[i] * bv[j];
}

void add_vec(double* dst, Vec3 v, double w) {
  dst[0] += w * v.x;
  dst[1] += w * v.y;
  dst[2] += w * v.z;
}

// One contact seen from a particle at x of volume vp: branch length a - delta/2 along -n
// (n: unit normal from the partner or wall towards the particle), force on the particle f.
// Adds -l F and vp n_c n_c to the bin of the contact point (clamped into the grid).
void add_contact(const ToroidalGrid& g, Vec3 x, double branch, Vec3 n, Vec3 f, double vp,
                 double* block) {
  const Vec3 l = -branch * n;
  const Vec3 c = x + l;
  const CylindricalBasis e(c);
  const Vec3 lc = e.components(l), fc = e.components(f), nc = e.components(-n);
  double* s = block + static_cast<std::ptrdiff_t>(g.bin_of(c, true)) * kSumFields;
  add_outer(s + kSumContact, lc, fc, -1.0);
  add_outer(s + kSumFabric, nc, nc, vp);
}

}  // namespace

ToroidalAverager::ToroidalAverager(const AveragerConfig& cfg) : cfg_(cfg) {
  auto require = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("toroidal averages: ") + what);
  };
  require(cfg.r_outer_m > cfg.r_inner_m && cfg.r_inner_m >= 0.0, "need 0 <= r_inner < r_outer");
  require(cfg.z_top_m > 0.0, "the top of the grid must be above z = 0");
  require(cfg.dr_m > 0.0 && cfg.dz_m > 0.0, "dr and dz must be positive");
  require(cfg.sector_degrees > 0.0 && cfg.sector_degrees <= 360.0,
          "sector_degrees must be in (0, 360]");
  require(cfg.diameter_mean_m > 0.0 && cfg.density_kg_m3 > 0.0 && cfg.stiffness_N_m > 0.0,
          "diameter, density and stiffness must be positive");
  require(cfg.block_samples >= 1, "block_samples must be at least 1");
  grid_ = ToroidalGrid::from_spacing(cfg.r_inner_m, cfg.r_outer_m, 0.0, cfg.z_top_m, cfg.dr_m,
                                     cfg.dz_m, cfg.sector_degrees * std::numbers::pi / 180.0);
}

ToroidalGrid ToroidalGrid::from_spacing(double r_min, double r_max, double z_min, double z_max,
                                        double dr_m, double dz_m, double wedge) {
  ToroidalGrid g;
  g.r_min_m = r_min, g.r_max_m = r_max, g.z_min_m = z_min, g.z_max_m = z_max;
  g.nr = std::max(1, static_cast<int>(std::lround((r_max - r_min) / dr_m)));
  g.nz = std::max(1, static_cast<int>(std::lround((z_max - z_min) / dz_m)));
  g.wedge_rad = wedge;
  return g;
}

void ToroidalAverager::sample(const Simulation& sim) {
  const auto nb = static_cast<std::size_t>(grid_.n_bins());
  if (n_samples_ % cfg_.block_samples == 0)
    block_sums_.resize(block_sums_.size() + nb * kSumFields, 0.0);
  sample_sums_.resize(sample_sums_.size() + nb * kSampleFields, 0.0);
  double* block = block_sums_.data() + (block_sums_.size() - nb * kSumFields);
  double* per_sample = sample_sums_.data() + (sample_sums_.size() - nb * kSampleFields);
  add_particles(sim, block, per_sample);
  add_pair_contacts(sim, block);
  add_wall_contacts(sim, block);
  if (n_samples_ == 0) t_first_s_ = sim.time();
  t_last_s_ = sim.time();
  ++n_samples_;
}

void ToroidalAverager::add_particles(const Simulation& sim, double* block,
                                     double* per_sample) const {
  const ParticleStore& ps = sim.particles();
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    if (!is_free(ps, k)) continue;
    const int b = grid_.bin_of(ps.position[k], false);
    if (b < 0) continue;
    const double m = ps.mass[k];
    const Vec3 v = CylindricalBasis(ps.position[k]).components(ps.velocity[k]);
    double* s = block + static_cast<std::ptrdiff_t>(b) * kSumFields;
    s[kSumCount] += 1.0;
    s[kSumVolume] += sphere_volume(ps.radius[k]);
    s[kSumMass] += m;
    add_vec(s + kSumMomentum, v, m);
    add_outer(s + kSumMvv, v, v, m);
    double* q = per_sample + static_cast<std::ptrdiff_t>(b) * kSampleFields;
    q[0] += m;
    add_vec(q + 1, v, m);
  }
}

// Each owned free particle's incidence row: side s of pair s/2; the partner is second for an
// even side (brought into our frame by image), first for an odd one (by -image).
void ToroidalAverager::add_pair_contacts(const Simulation& sim, double* block) const {
  const ParticleStore& ps = sim.particles();
  const PairList& pl = sim.pairs();
  const IncidenceRows& rows = sim.incidence_rows();
  const WedgeTransform& wedge = sim.wedge();
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    if (!is_free(ps, k)) continue;
    const int bc = grid_.bin_of(ps.position[k], false);
    if (bc < 0) continue;
    const double a = ps.radius[k], vp = sphere_volume(a);
    for (std::uint32_t e = rows.begin[k]; e < rows.begin[k + 1]; ++e) {
      const std::uint32_t s = rows.side[e], q = s / 2;
      const bool first_side = s % 2 == 0;
      const std::uint32_t j = first_side ? pl.second[q] : pl.first[q];
      const int image = first_side ? pl.image[q] : -pl.image[q];
      const Vec3 d = ps.position[k] - wedge.apply(image, ps.position[j]);
      const double reach = a + ps.radius[j], r2 = norm2(d);
      if (r2 >= reach * reach) continue;
      const double dist = std::sqrt(r2);
      add_contact(grid_, ps.position[k], a - 0.5 * (reach - dist), (1.0 / dist) * d,
                  pl.side_force[s], vp, block);
      block[static_cast<std::ptrdiff_t>(bc) * kSumFields + kSumContacts] += 1.0;
    }
  }
}

void ToroidalAverager::add_wall_contacts(const Simulation& sim, double* block) const {
  const ParticleStore& ps = sim.particles();
  for (std::size_t w = 0; w < sim.walls().size(); ++w) {
    const WallContacts& wc = sim.wall_contacts()[w];
    for (std::size_t q = 0; q < wc.particle.size(); ++q) {
      const std::uint32_t k = wc.particle[q];
      if (!is_free(ps, k)) continue;
      const int bc = grid_.bin_of(ps.position[k], false);
      if (bc < 0) continue;
      const WallHit hit =
          std::visit([&](const auto& wl) { return wl.hit(ps.position[k]); }, sim.walls()[w]);
      const double a = ps.radius[k], overlap = a - hit.gap_m;
      if (overlap <= 0.0) continue;
      add_contact(grid_, ps.position[k], a - 0.5 * overlap, hit.normal, wc.force[q],
                  sphere_volume(a), block);
      block[static_cast<std::ptrdiff_t>(bc) * kSumFields + kSumContacts] += 1.0;
    }
  }
}

// ---------------------------------------------------------------- checkpoint

namespace {
constexpr double kStateFormat = 1.0;
const char* const kStateName = "averaging_state";
const char* const kBlocksName = "averaging_block_sums";
const char* const kSamplesName = "averaging_sample_sums";

const std::vector<double>& find_array(const ToroidalAverager::Arrays& arrays,
                                      const std::string& name) {
  for (const auto& [n, v] : arrays)
    if (n == name) return v;
  throw std::runtime_error("checkpoint: the toroidal averages have no array " + name);
}
}  // namespace

// format, nr, nz, r_min, r_max, z_max, wedge, block_samples, n_samples, t_first, t_last
std::vector<double> ToroidalAverager::state_array() const {
  return {kStateFormat,
          static_cast<double>(grid_.nr),
          static_cast<double>(grid_.nz),
          grid_.r_min_m,
          grid_.r_max_m,
          grid_.z_max_m,
          grid_.wedge_rad,
          static_cast<double>(cfg_.block_samples),
          static_cast<double>(n_samples_),
          t_first_s_,
          t_last_s_};
}

ToroidalAverager::Arrays ToroidalAverager::checkpoint_arrays(MPI_Comm comm) const {
  std::vector<double> local = block_sums_;
  local.insert(local.end(), sample_sums_.begin(), sample_sums_.end());
  std::vector<double> global(local.size());
  MPI_Allreduce(local.data(), global.data(), static_cast<int>(local.size()), MPI_DOUBLE, MPI_SUM,
                comm);
  const auto split = global.begin() + static_cast<std::ptrdiff_t>(block_sums_.size());
  return {{kStateName, state_array()},
          {kBlocksName, std::vector<double>(global.begin(), split)},
          {kSamplesName, std::vector<double>(split, global.end())}};
}

// The checkpoint's grid top (state[5]) is adopted: it was chosen from the fill when the
// averages began, and the same [averaging] settings must give the same bins with it.
void ToroidalAverager::restore(const Arrays& arrays, MPI_Comm comm) {
  const std::vector<double>& state = find_array(arrays, kStateName);
  if (state.size() != state_array().size() || state[0] != kStateFormat)
    throw std::runtime_error("checkpoint: the toroidal averages are of an unknown format");
  const ToroidalGrid g = ToroidalGrid::from_spacing(cfg_.r_inner_m, cfg_.r_outer_m, 0.0, state[5],
                                                    cfg_.dr_m, cfg_.dz_m, grid_.wedge_rad);
  const std::vector<double> mine = {kStateFormat,
                                    static_cast<double>(g.nr),
                                    static_cast<double>(g.nz),
                                    g.r_min_m,
                                    g.r_max_m,
                                    g.z_max_m,
                                    g.wedge_rad,
                                    static_cast<double>(cfg_.block_samples)};
  for (std::size_t e = 1; e < mine.size(); ++e)
    if (state[e] != mine[e])
      throw std::runtime_error(
          "checkpoint: the toroidal averages were taken on another grid or block length than "
          "the scene's [averaging] settings give (dr, dz, sector or radii changed?)");
  const auto n = static_cast<std::int64_t>(state[8]);
  const auto nb = static_cast<std::size_t>(g.n_bins()),
             L = static_cast<std::size_t>(cfg_.block_samples);
  const std::vector<double>& blocks = find_array(arrays, kBlocksName);
  const std::vector<double>& samples = find_array(arrays, kSamplesName);
  const auto n_blocks = (static_cast<std::size_t>(n) + L - 1) / L;
  if (blocks.size() != n_blocks * nb * kSumFields ||
      samples.size() != static_cast<std::size_t>(n) * nb * kSampleFields)
    throw std::runtime_error(
        "checkpoint: the toroidal average arrays do not match their sample count");
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  grid_ = g;
  block_sums_ = rank == 0 ? blocks : std::vector<double>(blocks.size(), 0.0);
  sample_sums_ = rank == 0 ? samples : std::vector<double>(samples.size(), 0.0);
  n_samples_ = n;
  t_first_s_ = state[9];
  t_last_s_ = state[10];
}

}  // namespace sbdem
