// Toroidal averager: sampling (particle and contact sums per bin, see toroidal.hpp) and the
// blocks that hold them. Their checkpoint is in toroidal_checkpoint.cpp; the reduction, the
// error analysis and the fields file are in toroidal_output.cpp.
#include "sbdem/averaging/toroidal.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <variant>

#include "sbdem/averaging/subsectors.hpp"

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

// dst += w Q t Q^T: the Cartesian row-major tensor t in the cylindrical basis e (Q's rows
// e_r, e_theta, e_z).
void add_rotated(double* dst, const double* t, const CylindricalBasis& e, double w) {
  const double q[3][3] = {{e.e_r.x, e.e_r.y, 0.0}, {e.e_t.x, e.e_t.y, 0.0}, {0.0, 0.0, 1.0}};
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      double s = 0.0;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) s += q[a][i] * t[3 * i + j] * q[b][j];
      dst[3 * a + b] += w * s;
    }
}

// Whether the sphere lies wholly outside the grid's extent (then it is not sampled).
bool outside_grid(const ToroidalGrid& g, Vec3 x, double a) {
  const double r = std::hypot(x.x, x.y);
  return r + a < g.r_min_m || r - a >= g.r_max_m || x.z + a < g.z_min_m || x.z - a >= g.z_max_m;
}

}  // namespace

ToroidalGrid ToroidalGrid::from_spacing(double r_min, double r_max, double z_min, double z_max,
                                        double dr_m, double dz_m, double wedge) {
  ToroidalGrid g;
  g.r_min_m = r_min, g.r_max_m = r_max, g.z_min_m = z_min, g.z_max_m = z_max;
  g.nr = std::max(1, static_cast<int>(std::lround((r_max - r_min) / dr_m)));
  g.nz = std::max(1, static_cast<int>(std::lround((z_max - z_min) / dz_m)));
  g.wedge_rad = wedge;
  return g;
}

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
  require(cfg.min_bulk_fraction > 0.0 && cfg.min_bulk_fraction <= 1.0,
          "min_bulk_fraction must be in (0, 1]");
  require(cfg.wall_margin_m >= 0.0, "wall_margin must not be negative");
  require(cfg.error_subsectors <= 1 ||
              (cfg.error_subsectors >= kMinErrorSubsectors && cfg.error_subsectors <= 64),
          "error_subsectors must be 0 or 1 (off) or 4 to 64");
  grid_ = ToroidalGrid::from_spacing(cfg.r_inner_m, cfg.r_outer_m, 0.0, cfg.z_top_m, cfg.dr_m,
                                     cfg.dz_m, cfg.sector_degrees * std::numbers::pi / 180.0);
  if (cfg_.ray_spacing_m <= 0.0)
    cfg_.ray_spacing_m =
        std::min({0.25 * cfg.diameter_mean_m, 0.25 * grid_.dr(), 0.25 * grid_.dz()});
  if (cfg_.probe_radius_m <= 0.0) cfg_.probe_radius_m = 0.5 * cfg.diameter_mean_m;
  if (cfg_.wall_margin_m <= 0.0) cfg_.wall_margin_m = cfg.diameter_mean_m;
  material_ = std::make_unique<MaterialVolume>(grid_, cfg_.ray_spacing_m, cfg_.wall_margin_m);
  n_surface_ = grid_.nr * kSurfaceBinsPerBin;
  n_sectors_ = cfg.error_subsectors >= kMinErrorSubsectors ? cfg.error_subsectors : 0;
  sectors_.assign(static_cast<std::size_t>(n_sectors_) * grid_.n_bins() * kSumFields, 0.0);
}

double* ToroidalAverager::sector_record(Vec3 x) {
  if (n_sectors_ == 0) return nullptr;
  const auto s = static_cast<std::size_t>(subsector_of(x, grid_.wedge_rad, n_sectors_));
  return sectors_.data() + s * static_cast<std::size_t>(grid_.n_bins()) * kSumFields;
}

double* ToroidalAverager::sector_sample(Vec3 x) {
  if (n_sectors_ == 0) return nullptr;
  const auto s = static_cast<std::size_t>(subsector_of(x, grid_.wedge_rad, n_sectors_));
  return sector_sample_.data() + s * static_cast<std::size_t>(grid_.n_bins()) * kSampleFields;
}

std::size_t ToroidalAverager::block_size() const {
  return static_cast<std::size_t>(grid_.n_bins()) * kSumFields +
         static_cast<std::size_t>(n_surface_) * kSurfaceFields;
}

// Neighbouring blocks summed pairwise (every block is complete when this runs).
void ToroidalAverager::merge_blocks() {
  const std::size_t bs = block_size(), n = block_counts_.size() / 2;
  for (std::size_t j = 0; j < n; ++j) {
    for (std::size_t e = 0; e < bs; ++e)
      blocks_[j * bs + e] = blocks_[2 * j * bs + e] + blocks_[(2 * j + 1) * bs + e];
    block_counts_[j] = block_counts_[2 * j] + block_counts_[2 * j + 1];
  }
  blocks_.resize(n * bs);
  block_counts_.resize(n);
  block_length_ *= 2;
}

// The block the next sample goes into (a new one when the last is complete).
double* ToroidalAverager::open_block() {
  if (block_counts_.empty() || block_counts_.back() >= static_cast<double>(block_length_)) {
    if (block_counts_.size() >= kMaxBlocks) merge_blocks();
    blocks_.resize(blocks_.size() + block_size(), 0.0);
    block_counts_.push_back(0.0);
  }
  return blocks_.data() + (blocks_.size() - block_size());
}

void ToroidalAverager::set_walls(const Simulation& sim, MPI_Comm comm,
                                 const std::function<bool()>& stop_requested) {
  material_->set_walls(sim.particles(), cfg_.probe_radius_m, comm, stop_requested);
}

void ToroidalAverager::sample(const Simulation& sim, MPI_Comm comm) {
  double* block = open_block();
  std::vector<double> per_sample(static_cast<std::size_t>(grid_.n_bins()) * kSampleFields, 0.0);
  sector_sample_.assign(static_cast<std::size_t>(n_sectors_) * per_sample.size(), 0.0);
  switch (cfg_.binning) {
    case Binning::volume:
      add_sums<Binning::volume>(sim, block, per_sample.data());
      break;
    case Binning::branch:
      add_sums<Binning::branch>(sim, block, per_sample.data());
      break;
    case Binning::centre:
      add_sums<Binning::centre>(sim, block, per_sample.data());
      break;
  }
  add_collective_terms(sim, block, per_sample, comm);
  block_counts_.back() += 1.0;
  if (n_samples_ == 0) t_first_s_ = sim.time();
  t_last_s_ = sim.time();
  ++n_samples_;
}

template <Binning B>
void ToroidalAverager::add_sums(const Simulation& sim, double* block, double* per_sample) {
  add_particles<B>(sim, block, per_sample);
  add_pair_contacts<B>(sim, block);
  add_wall_contacts<B>(sim, block);
  add_particle_tensors(sim, block);
}

// Each owned free particle's shares (kept for its contacts), and its own sums through them.
template <Binning B>
void ToroidalAverager::add_particles(const Simulation& sim, double* block, double* per_sample) {
  const ParticleStore& ps = sim.particles();
  share_begin_.assign(ps.n_owned + 1, 0);
  shares_.clear();
  particle_fabric_.assign(ps.n_owned * 9, 0.0);
  particle_stress_.assign(B == Binning::volume ? ps.n_owned * 9 : 0, 0.0);
  particle_contacts_.assign(ps.n_owned, 0.0);
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    share_begin_[k] = static_cast<std::uint32_t>(shares_.size());
    if (!is_free(ps, k)) continue;
    const Vec3 x = ps.position[k];
    const double a = ps.radius[k], m = ps.mass[k];
    if constexpr (B != Binning::centre) {
      if (outside_grid(grid_, x, a)) continue;
      sphere_shares(grid_, x, a, sphere_scratch_);
      shares_.insert(shares_.end(), sphere_scratch_.begin(), sphere_scratch_.end());
    } else {
      const int b = grid_.bin_of(x, false);
      if (b < 0) continue;
      shares_.push_back({b, 1.0});
    }
    const double r = std::hypot(x.x, x.y);
    const Vec3 v = CylindricalBasis(x).components(ps.velocity[k]);
    const double omega = r > 0.0 ? v.y / r : 0.0, vp = sphere_volume(a);
    auto book = [&](double* s, double* q, double w) {
      s[kSumCount] += w;
      s[kSumVolume] += w * vp;
      s[kSumMass] += w * m;
      add_vec(s + kSumMomentum, v, w * m);
      add_outer(s + kSumMvv, v, v, w * m);
      s[kSumOmega] += w * m * omega;
      q[0] += w * m;
      add_vec(q + 1, v, w * m);
    };
    double *sector = sector_record(x), *sector_q = sector_sample(x);
    for (std::size_t e = share_begin_[k]; e < shares_.size(); ++e) {
      const auto bin = static_cast<std::ptrdiff_t>(shares_[e].bin);
      book(block + bin * kSumFields, per_sample + bin * kSampleFields, shares_[e].weight);
      if (sector != nullptr)
        book(sector + bin * kSumFields, sector_q + bin * kSampleFields, shares_[e].weight);
    }
  }
  share_begin_[ps.n_owned] = static_cast<std::uint32_t>(shares_.size());
}

// One contact of owned particle k at x: branch length along -n (n: unit normal from the
// partner or wall towards the particle), force f on the particle. -l F goes to the
// particle's own sum (volume), the branch's bins (branch) or the contact point's (centre);
// n_c n_c and the count to the particle's fabric sums.
template <Binning B>
void ToroidalAverager::add_contact(Vec3 x, double branch, Vec3 n, Vec3 f, std::size_t k,
                                   double* block) {
  const Vec3 l = -branch * n, c = x + l;
  if constexpr (B == Binning::volume) {
    add_outer(&particle_stress_[9 * k], l, f, -1.0);
  } else if constexpr (B == Binning::branch) {
    double t[9] = {};
    add_outer(t, l, f, -1.0);
    segment_shares(grid_, x, c, segment_scratch_);
    double* sector = sector_record(x);
    for (const SegmentShare& p : segment_scratch_)
      for (double* to : {block, sector})
        if (to != nullptr)
          add_rotated(to + static_cast<std::ptrdiff_t>(p.bin) * kSumFields + kSumContact, t,
                      CylindricalBasis(p.midpoint_m), p.weight);
  } else {
    double t[9] = {};
    add_outer(t, l, f, -1.0);
    const auto bin = static_cast<std::ptrdiff_t>(grid_.bin_of(c, true));
    for (double* to : {block, sector_record(x)})
      if (to != nullptr)
        add_rotated(to + bin * kSumFields + kSumContact, t, CylindricalBasis(c), 1.0);
  }
  add_outer(&particle_fabric_[9 * k], n, n, 1.0);
  particle_contacts_[k] += 1.0;
}

// Each owned free particle's incidence row: side s of pair s/2; the partner is second for an
// even side (brought into our frame by image), first for an odd one (by -image).
template <Binning B>
void ToroidalAverager::add_pair_contacts(const Simulation& sim, double* block) {
  const ParticleStore& ps = sim.particles();
  const PairList& pl = sim.pairs();
  const IncidenceRows& rows = sim.incidence_rows();
  const WedgeTransform& wedge = sim.wedge();
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    if (share_begin_[k] == share_begin_[k + 1]) continue;  // glued or not sampled
    const double a = ps.radius[k];
    for (std::uint32_t e = rows.begin[k]; e < rows.begin[k + 1]; ++e) {
      const std::uint32_t s = rows.side[e], q = s / 2;
      const bool first_side = s % 2 == 0;
      const std::uint32_t j = first_side ? pl.second[q] : pl.first[q];
      const int image = first_side ? pl.image[q] : -pl.image[q];
      const Vec3 d = ps.position[k] - wedge.apply(image, ps.position[j]);
      const double reach = a + ps.radius[j], r2 = norm2(d);
      if (r2 >= reach * reach) continue;
      const double dist = std::sqrt(r2);
      add_contact<B>(ps.position[k], a - 0.5 * (reach - dist), (1.0 / dist) * d, pl.side_force[s],
                     k, block);
    }
  }
}

template <Binning B>
void ToroidalAverager::add_wall_contacts(const Simulation& sim, double* block) {
  const ParticleStore& ps = sim.particles();
  for (std::size_t w = 0; w < sim.walls().size(); ++w) {
    const WallContacts& wc = sim.wall_contacts()[w];
    for (std::size_t q = 0; q < wc.particle.size(); ++q) {
      const std::uint32_t k = wc.particle[q];
      if (share_begin_[k] == share_begin_[k + 1]) continue;
      const WallHit hit =
          std::visit([&](const auto& wl) { return wl.hit(ps.position[k]); }, sim.walls()[w]);
      const double a = ps.radius[k], overlap = a - hit.gap_m;
      if (overlap <= 0.0) continue;
      add_contact<B>(ps.position[k], a - 0.5 * overlap, hit.normal, wc.force[q], k, block);
    }
  }
}

// Through the particle's shares: V_p sum_c n_c n_c and the contact count, and with volume
// binning its stress moment sum_c -l F (both in the basis at the centre).
void ToroidalAverager::add_particle_tensors(const Simulation& sim, double* block) {
  const ParticleStore& ps = sim.particles();
  const bool stress = !particle_stress_.empty();
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    if (share_begin_[k] == share_begin_[k + 1] || particle_contacts_[k] == 0.0) continue;
    const CylindricalBasis e(ps.position[k]);
    double nn[9] = {}, lf[9] = {};
    add_rotated(nn, &particle_fabric_[9 * k], e, 1.0);
    if (stress) add_rotated(lf, &particle_stress_[9 * k], e, 1.0);
    const double vp = sphere_volume(ps.radius[k]);
    double* sector = sector_record(ps.position[k]);
    for (std::uint32_t q = share_begin_[k]; q < share_begin_[k + 1]; ++q) {
      const double w = shares_[q].weight;
      for (double* to : {block, sector}) {
        if (to == nullptr) continue;
        double* s = to + static_cast<std::ptrdiff_t>(shares_[q].bin) * kSumFields;
        for (int c = 0; c < 9; ++c) s[kSumFabric + c] += w * vp * nn[c];
        if (stress)
          for (int c = 0; c < 9; ++c) s[kSumContact + c] += w * lf[c];
        s[kSumContacts] += w * particle_contacts_[k];
      }
    }
  }
}

// The terms that need this sample's sums over all ranks: the bins' mean flow, the material
// fractions (both booked by rank 0) and the surface layer (each rank its own particles).
void ToroidalAverager::add_collective_terms(const Simulation& sim, double* block,
                                            std::vector<double>& per_sample, MPI_Comm comm) {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  const auto nb = static_cast<std::size_t>(grid_.n_bins());
  std::vector<double> global(rank == 0 ? per_sample.size() : 0);
  MPI_Reduce(per_sample.data(), global.data(), static_cast<int>(per_sample.size()), MPI_DOUBLE,
             MPI_SUM, 0, comm);
  auto add_mean_flow = [nb](const double* sample, double* sums) {
    for (std::size_t b = 0; b < nb; ++b) {
      const double* q = &sample[b * kSampleFields];
      if (!(q[0] > 0.0)) continue;
      double* s = sums + b * kSumFields + kSumMeanFlow;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) s[3 * i + j] += q[1 + i] * q[1 + j] / q[0];
    }
  };
  if (rank == 0) add_mean_flow(global.data(), block);
  if (n_sectors_ > 0) {  // each sub-sector's own mean flow
    std::vector<double> sectors(rank == 0 ? sector_sample_.size() : 0);
    MPI_Reduce(sector_sample_.data(), sectors.data(), static_cast<int>(sector_sample_.size()),
               MPI_DOUBLE, MPI_SUM, 0, comm);
    if (rank == 0)
      for (std::size_t k = 0; k < static_cast<std::size_t>(n_sectors_); ++k)
        add_mean_flow(&sectors[k * nb * kSampleFields], &sectors_[k * nb * kSumFields]);
  }
  const ParticleStore& ps = sim.particles();
  if (cfg_.free_surface) material_->find_surface(ps, cfg_.probe_radius_m, comm);
  if (rank == 0)
    material_->add_sample_fractions(block + kSumMaterial, block + kSumBelow, block + kSumBulk,
                                    kSumFields);
  if (!cfg_.free_surface) return;
  double* surface = block + nb * kSumFields;
  const double depth = kSurfaceDepthDiameters * cfg_.diameter_mean_m;
  const double ds = (grid_.r_max_m - grid_.r_min_m) / n_surface_;
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    if (!is_free(ps, k)) continue;
    const Vec3 x = ps.position[k];
    if (x.z < material_->surface_height(x) - depth) continue;
    const double r = std::hypot(x.x, x.y);
    const int s = static_cast<int>(std::floor((r - grid_.r_min_m) / ds));
    if (s < 0 || s >= n_surface_ || r <= 0.0) continue;
    const double v_theta = CylindricalBasis(x).components(ps.velocity[k]).y;
    surface[s * kSurfaceFields + kSurfaceMass] += ps.mass[k];
    surface[s * kSurfaceFields + kSurfaceOmega] += ps.mass[k] * v_theta / r;
  }
}

}  // namespace sbdem
