// Single-rank decomposition with the periodic seam: ghosts are rotated images of the owned
// particles near theta = 0 (image +1, placed beyond Theta) and near theta = Theta (image -1).
// The ghost stores the source's real state; only its binning position is rotated.
#include "sbdem/domain/domain.hpp"

#include <cmath>
#include <numbers>

#include "sbdem/neighbors/pair_list.hpp"

namespace sbdem {

Domain::Domain(MPI_Comm comm, const WedgeTransform& wedge) : comm_(comm), wedge_(wedge) {
  MPI_Comm_rank(comm_, &rank_);
  MPI_Comm_size(comm_, &size_);
}

namespace {
// Distance from x to the half-plane through the z axis at azimuth alpha (points at most
// 90 degrees away from it; beyond that the axis distance r).
double distance_to_half_plane(Vec3 x, double alpha) {
  const double r = std::sqrt(x.x * x.x + x.y * x.y);
  const double along = std::cos(alpha) * x.x + std::sin(alpha) * x.y;
  if (along <= 0.0) return r;
  return std::fabs(-std::sin(alpha) * x.x + std::cos(alpha) * x.y);
}

void rotate_state(ParticleStore& ps, std::size_t k, const WedgeTransform& w, int img) {
  ps.position[k] = w.apply(img, ps.position[k]);
  ps.velocity[k] = w.apply(img, ps.velocity[k]);
  ps.angular_velocity[k] = w.apply(img, ps.angular_velocity[k]);
  ps.anchor[k] = w.apply(img, ps.anchor[k]);
  ps.accel_prev[k] = w.apply(img, ps.accel_prev[k]);
  ps.ang_accel_prev[k] = w.apply(img, ps.ang_accel_prev[k]);
  ps.position_at_rebuild[k] = ps.position[k];
}
}  // namespace

std::vector<WrapRecord> Domain::rebuild(ParticleStore& ps, double range_m) {
  ps.drop_ghosts();
  std::vector<WrapRecord> wraps;
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    const int img = wedge_.wrap_image(ps.position[k]);
    if (img == 0) continue;
    rotate_state(ps, k, wedge_, img);
    wraps.push_back({ps.id[k], img});
  }
  ps.permute(spatial_order(ps, range_m));
  ghost_source_.clear();
  image_shift_.assign(ps.n_owned, 0);
  if (wedge_.has_seam()) make_seam_ghosts(ps, range_m);
  refresh_bin_positions(ps);
  return wraps;
}

void Domain::make_seam_ghosts(ParticleStore& ps, double range_m) {
  const std::size_t n = ps.n_owned;
  for (std::size_t k = 0; k < n; ++k) {
    const Vec3 x = ps.position[k];
    if (distance_to_half_plane(x, 0.0) < range_m) {  // near theta = 0: image beyond Theta
      ghost_source_.push_back(static_cast<std::uint32_t>(k));
      image_shift_.push_back(+1);
    }
    if (distance_to_half_plane(x, wedge_.sector_rad()) < range_m) {  // near Theta: below 0
      ghost_source_.push_back(static_cast<std::uint32_t>(k));
      image_shift_.push_back(-1);
    }
  }
  ps.resize(n + ghost_source_.size());
  for (std::size_t g = 0; g < ghost_source_.size(); ++g) ps.copy_entry(n + g, ghost_source_[g]);
}

void Domain::refresh_bin_positions(const ParticleStore& ps) {
  image_shift_.resize(ps.size(), 0);
  bin_position_.resize(ps.size());
  for (std::size_t k = 0; k < ps.size(); ++k)
    bin_position_[k] = wedge_.apply(image_shift_[k], ps.position[k]);
}

void Domain::update_ghosts(ParticleStore& ps) const {
  const std::size_t n = ps.n_owned;
  for (std::size_t g = 0; g < ghost_source_.size(); ++g) {
    const std::size_t src = ghost_source_[g];
    ps.position[n + g] = ps.position[src];
    ps.velocity[n + g] = ps.velocity[src];
    ps.angular_velocity[n + g] = ps.angular_velocity[src];
    ps.velocity_pred[n + g] = ps.velocity_pred[src];
    ps.angular_velocity_pred[n + g] = ps.angular_velocity_pred[src];
  }
}

double Domain::sum(double v) const {
  double out = 0.0;
  MPI_Allreduce(&v, &out, 1, MPI_DOUBLE, MPI_SUM, comm_);
  return out;
}
double Domain::max(double v) const {
  double out = 0.0;
  MPI_Allreduce(&v, &out, 1, MPI_DOUBLE, MPI_MAX, comm_);
  return out;
}
std::int64_t Domain::sum(std::int64_t v) const {
  std::int64_t out = 0;
  MPI_Allreduce(&v, &out, 1, MPI_INT64_T, MPI_SUM, comm_);
  return out;
}
bool Domain::any(bool v) const {
  int in = v ? 1 : 0, out = 0;
  MPI_Allreduce(&in, &out, 1, MPI_INT, MPI_LOR, comm_);
  return out != 0;
}

}  // namespace sbdem
