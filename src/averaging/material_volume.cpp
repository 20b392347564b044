// Open volume and free surface on the ray grid (see the header for the definitions).
#include "sbdem/averaging/material_volume.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace sbdem {

namespace {

constexpr double kNone = 1e300;  // envelope value where no sphere reaches

bool is_free(const ParticleStore& ps, std::size_t k) {
  return ps.motion[k] == static_cast<std::uint8_t>(Motion::free);
}

Vec3 rotate_z(Vec3 x, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return {c * x.x - s * x.y, s * x.x + c * x.y, x.z};
}

}  // namespace

MaterialVolume::MaterialVolume(const ToroidalGrid& g, double spacing_m, double margin_m)
    : grid_(g), margin_m_(margin_m) {
  if (!(spacing_m > 0.0)) throw std::invalid_argument("material volume: spacing must be > 0");
  sub_r_ = std::max(2, static_cast<int>(std::ceil(g.dr() / spacing_m)));
  sub_z_ = std::max(2, static_cast<int>(std::ceil(g.dz() / spacing_m)));
  n_r_ = g.nr * sub_r_;
  n_z_ = g.nz * sub_z_;
  if (n_z_ >= 65535) throw std::invalid_argument("material volume: too many heights per column");
  n_theta_ = std::max(8, static_cast<int>(std::ceil(g.wedge_rad * g.r_max_m / spacing_m)));
  bottom_.assign(static_cast<std::size_t>(n_r_) * n_theta_, -kNone);
  inner_.assign(static_cast<std::size_t>(n_theta_) * n_z_, -kNone);
  outer_.assign(static_cast<std::size_t>(n_theta_) * n_z_, kNone);
  surface_.assign(bottom_.size(), kNone);
  cos_theta_.resize(static_cast<std::size_t>(n_theta_));
  sin_theta_.resize(static_cast<std::size_t>(n_theta_));
  for (int i = 0; i < n_theta_; ++i) {
    cos_theta_[static_cast<std::size_t>(i)] = std::cos(column_theta(i));
    sin_theta_[static_cast<std::size_t>(i)] = std::sin(column_theta(i));
  }
  build_open_prefix();
}

double MaterialVolume::column_r(int j) const {
  return grid_.r_min_m + (j + 0.5) * (grid_.dr() / sub_r_);
}
double MaterialVolume::column_theta(int i) const {
  return (i + 0.5) * grid_.wedge_rad / n_theta_;
}
double MaterialVolume::height(int l) const {
  return grid_.z_min_m + (l + 0.5) * (grid_.dz() / sub_z_);
}

// Calls visit(x rotated into the wedge's frame, first ray, last ray) for the sphere and its
// images one wedge angle away, whenever its angular footprint meets rays of the wedge.
template <class Visit>
void MaterialVolume::for_each_image(Vec3 x, double a, Visit visit) const {
  const double R = std::hypot(x.x, x.y), dtheta = grid_.wedge_rad / n_theta_;
  const double half = R > a ? std::asin(a / R) : std::numbers::pi;
  const double theta = std::atan2(x.y, x.x);
  for (int m = -2; m <= 2; ++m) {
    const double t = theta + m * grid_.wedge_rad;
    const int first = std::max(0, static_cast<int>(std::ceil((t - half) / dtheta - 0.5)));
    const int last =
        std::min(n_theta_ - 1, static_cast<int>(std::floor((t + half) / dtheta - 0.5)));
    if (first <= last) visit(m == 0 ? x : rotate_z(x, m * grid_.wedge_rad), first, last);
  }
}

// Tops of the sphere over the columns it covers, into env (max), lowered by offset.
void MaterialVolume::add_bottom_envelope(Vec3 x, double a, std::vector<double>& env,
                                         double offset) const {
  const double R = std::hypot(x.x, x.y), h_r = grid_.dr() / sub_r_;
  const int j0 = std::max(0, static_cast<int>(std::ceil((R - a - grid_.r_min_m) / h_r - 0.5)));
  const int j1 =
      std::min(n_r_ - 1, static_cast<int>(std::floor((R + a - grid_.r_min_m) / h_r - 0.5)));
  for_each_image(x, a, [&](Vec3 c, int i0, int i1) {
    for (int j = j0; j <= j1; ++j) {
      const double r = column_r(j);
      for (int i = i0; i <= i1; ++i) {
        const auto t = static_cast<std::size_t>(i);
        const double dx = r * cos_theta_[t] - c.x, dy = r * sin_theta_[t] - c.y;
        const double d2 = dx * dx + dy * dy;
        if (d2 >= a * a) continue;
        double& e = env[column(j, i)];
        e = std::max(e, c.z + std::sqrt(a * a - d2) + offset);
      }
    }
  });
}

// Farthest (inner wall: largest radius; outer: smallest) reach of the sphere along the
// horizontal rays (theta_i, z_l) it crosses, into env.
void MaterialVolume::add_cylinder_envelope(Vec3 x, double a, bool inner,
                                           std::vector<double>& env) const {
  const double h_z = grid_.dz() / sub_z_;
  const int l0 = std::max(0, static_cast<int>(std::ceil((x.z - a - grid_.z_min_m) / h_z - 0.5)));
  const int l1 =
      std::min(n_z_ - 1, static_cast<int>(std::floor((x.z + a - grid_.z_min_m) / h_z - 0.5)));
  for_each_image(x, a, [&](Vec3 c, int i0, int i1) {
    const double R2 = c.x * c.x + c.y * c.y;
    for (int l = l0; l <= l1; ++l) {
      const double dz = height(l) - c.z, rho2 = a * a - dz * dz;
      if (rho2 <= 0.0) continue;
      for (int i = i0; i <= i1; ++i) {
        const auto t = static_cast<std::size_t>(i);
        const double b = c.x * cos_theta_[t] + c.y * sin_theta_[t];
        const double disc = b * b - (R2 - rho2);
        if (disc <= 0.0) continue;
        double& e = env[static_cast<std::size_t>(i) * n_z_ + l];
        e = inner ? std::max(e, b + std::sqrt(disc)) : std::min(e, b - std::sqrt(disc));
      }
    }
  });
}

namespace {

// Grey-scale closing of the height field h by a ball of radius probe: over each point the
// height at which a ball placed there rests on the field (its centre), then over each point
// the lowest point of the balls placed around it. neighbours(p, visit) calls visit(q, d2) for
// the points q within reach of p (p itself included), d2 their squared distance.
template <class Neighbours>
std::vector<double> ball_closing(const std::vector<double>& h, double probe, Neighbours neighbours,
                                 const std::function<void()>& poll) {
  const double p2 = probe * probe;
  constexpr std::size_t kPollCells = 4096;  // cells between two polls of the stop request
  std::vector<double> centre(h.size()), out(h.size());
  for (std::size_t p = 0; p < h.size(); ++p) {
    if (p % kPollCells == 0) poll();
    double c = -kNone;
    neighbours(p, [&](std::size_t q, double d2) {
      if (d2 < p2) c = std::max(c, h[q] + std::sqrt(p2 - d2));
    });
    centre[p] = c;
  }
  for (std::size_t p = 0; p < h.size(); ++p) {
    if (p % kPollCells == 0) poll();
    double low = kNone;
    neighbours(p, [&](std::size_t q, double d2) {
      if (d2 < p2) low = std::min(low, centre[q] - std::sqrt(p2 - d2));
    });
    out[p] = low;
  }
  return out;
}

}  // namespace

// The bottom envelope over the (r, theta) columns, closed (the smooth bottom where no glued
// sphere is).
void MaterialVolume::close_bottom(double probe, const std::function<void()>& poll) {
  const double dth = grid_.wedge_rad / n_theta_, h_r = grid_.dr() / sub_r_;
  const int wj = static_cast<int>(std::ceil(probe / h_r));
  std::vector<double> h(bottom_.size());
  for (std::size_t c = 0; c < h.size(); ++c)
    h[c] = bottom_[c] > -0.5 * kNone ? bottom_[c] : grid_.z_min_m;
  bottom_ = ball_closing(
      h, probe,
      [&](std::size_t p, auto visit) {
        const int j = static_cast<int>(p) / n_theta_, i = static_cast<int>(p) % n_theta_;
        const double r = column_r(j);
        const int wi = std::min(n_theta_ / 2, static_cast<int>(std::ceil(probe / (r * dth))) + 1);
        for (int j2 = std::max(0, j - wj); j2 <= std::min(n_r_ - 1, j + wj); ++j2) {
          const double r2 = column_r(j2);
          for (int di = -wi; di <= wi; ++di) {
            const int i2 = ((i + di) % n_theta_ + n_theta_) % n_theta_;
            visit(column(j2, i2), r * r + r2 * r2 - 2.0 * r * r2 * std::cos(di * dth));
          }
        }
      },
      poll);
}

// A cylinder envelope over the (theta, z) rays, closed; sign +1 inner (largest radius), -1
// outer (smallest radius, closed as the negated field); wall_m where no glued sphere is.
void MaterialVolume::close_cylinder(std::vector<double>& env, double sign, double wall_m,
                                    double probe, const std::function<void()>& poll) {
  const double dth = grid_.wedge_rad / n_theta_, h_z = grid_.dz() / sub_z_;
  const double arc = 2.0 * wall_m * std::sin(0.5 * dth);
  const int wl = static_cast<int>(std::ceil(probe / h_z));
  const int wi = arc > 0.0 ? std::min(n_theta_ / 2, static_cast<int>(std::ceil(probe / arc)) + 1)
                           : n_theta_ / 2;
  std::vector<double> h(env.size());
  for (std::size_t c = 0; c < h.size(); ++c)
    h[c] = std::fabs(env[c]) < 0.5 * kNone ? sign * env[c] : sign * wall_m;
  const std::vector<double> closed = ball_closing(
      h, probe,
      [&](std::size_t p, auto visit) {
        const int i = static_cast<int>(p) / n_z_, l = static_cast<int>(p) % n_z_;
        for (int di = -wi; di <= wi; ++di) {
          const int i2 = ((i + di) % n_theta_ + n_theta_) % n_theta_;
          const double s = 2.0 * wall_m * std::sin(0.5 * di * dth);
          for (int l2 = std::max(0, l - wl); l2 <= std::min(n_z_ - 1, l + wl); ++l2) {
            const double dz = (l2 - l) * h_z;
            visit(static_cast<std::size_t>(i2) * n_z_ + l2, s * s + dz * dz);
          }
        }
      },
      poll);
  for (std::size_t c = 0; c < env.size(); ++c) env[c] = sign * closed[c];
}

void MaterialVolume::set_walls(const ParticleStore& ps, double probe, MPI_Comm comm,
                               const std::function<bool()>& stop_requested) {
  std::fill(bottom_.begin(), bottom_.end(), -kNone);
  std::fill(inner_.begin(), inner_.end(), -kNone);
  std::fill(outer_.begin(), outer_.end(), kNone);
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    if (is_free(ps, k)) continue;
    const Vec3 x = ps.position[k];
    const double R = std::hypot(x.x, x.y), a = ps.radius[k];
    const double to_bottom = x.z - grid_.z_min_m, to_inner = R - grid_.r_min_m,
                 to_outer = grid_.r_max_m - R;
    if (to_bottom <= to_inner && to_bottom <= to_outer)
      add_bottom_envelope(x, a, bottom_, 0.0);
    else if (to_inner <= to_outer)
      add_cylinder_envelope(x, a, true, inner_);
    else
      add_cylinder_envelope(x, a, false, outer_);
  }
  auto reduce = [&](std::vector<double>& v, MPI_Op op) {
    MPI_Allreduce(MPI_IN_PLACE, v.data(), static_cast<int>(v.size()), MPI_DOUBLE, op, comm);
  };
  reduce(bottom_, MPI_MAX);
  reduce(inner_, MPI_MAX);
  reduce(outer_, MPI_MIN);
  // Collective: every rank runs the same closing loops, so the polls line up.
  const std::function<void()> poll = [&] {
    int stop = stop_requested && stop_requested() ? 1 : 0;
    MPI_Allreduce(MPI_IN_PLACE, &stop, 1, MPI_INT, MPI_MAX, comm);
    if (stop != 0) throw WallsStopped("a stop was requested while the glued shells were closed");
  };
  close_bottom(probe, poll);
  close_cylinder(inner_, 1.0, grid_.r_min_m, probe, poll);
  close_cylinder(outer_, -1.0, grid_.r_max_m, probe, poll);
  build_open_prefix();
}

std::vector<double> MaterialVolume::wall_envelopes() const {
  std::vector<double> v = bottom_;
  v.insert(v.end(), inner_.begin(), inner_.end());
  v.insert(v.end(), outer_.begin(), outer_.end());
  return v;
}

void MaterialVolume::restore_walls(const std::vector<double>& v) {
  if (v.size() != bottom_.size() + inner_.size() + outer_.size())
    throw std::runtime_error(
        "checkpoint: the wall envelopes of the toroidal averages do not fit this grid");
  const auto b = static_cast<std::ptrdiff_t>(bottom_.size()),
             c = static_cast<std::ptrdiff_t>(inner_.size());
  std::copy(v.begin(), v.begin() + b, bottom_.begin());
  std::copy(v.begin() + b, v.begin() + b + c, inner_.begin());
  std::copy(v.begin() + b + c, v.end(), outer_.begin());
  build_open_prefix();
}

// Per column the count of open heights below each height; per bin the open fraction.
void MaterialVolume::build_open_prefix() {
  const auto stride = static_cast<std::size_t>(n_z_ + 1);
  open_prefix_.assign(bottom_.size() * stride, 0);
  bulk_prefix_.assign(bottom_.size() * stride, 0);
  const double m = margin_m_;
  const auto nb = static_cast<std::size_t>(grid_.n_bins());
  std::vector<double> open(nb, 0.0);
  bin_weight_.assign(nb, 0.0);
  for (int j = 0; j < n_r_; ++j) {
    const double r = column_r(j);
    const int ib = j / sub_r_;
    for (int i = 0; i < n_theta_; ++i) {
      std::uint16_t* p = open_prefix_.data() + column(j, i) * stride;
      std::uint16_t* q = bulk_prefix_.data() + column(j, i) * stride;
      const double bottom = bottom_[column(j, i)];
      std::uint16_t count = 0, bulk = 0;
      for (int l = 0; l < n_z_; ++l) {
        p[l] = count, q[l] = bulk;
        const std::size_t ray = static_cast<std::size_t>(i) * n_z_ + l;
        const double z = height(l);
        if (!(z < bottom || r < inner_[ray] || r > outer_[ray])) ++count;
        if (!(z < bottom + m || r < inner_[ray] + m || r > outer_[ray] - m)) ++bulk;
      }
      p[n_z_] = count, q[n_z_] = bulk;
      for (int kb = 0; kb < grid_.nz; ++kb) {
        const std::size_t b = static_cast<std::size_t>(ib) * grid_.nz + kb;
        open[b] += r * (p[(kb + 1) * sub_z_] - p[kb * sub_z_]);
        bin_weight_[b] += r * sub_z_;
      }
    }
  }
  open_fraction_.resize(nb);
  for (std::size_t b = 0; b < nb; ++b) open_fraction_[b] = open[b] / bin_weight_[b];
}

// The bottom of a probe ball lowered along each column onto the free spheres: over a sphere
// of radius a at horizontal distance d the ball's centre stops at z_c + sqrt((a + rho)^2 -
// d^2), its bottom rho lower. Spheres whose top lies more than two largest diameters below
// the lowest column of the last surface are skipped (most of a deep bed): that is exact as
// long as every column that had a surface still lies at least a largest radius above that
// cut-off (then no skipped sphere can reach it), which is checked, with a full pass if not.
// (A column first reached by a skipped sphere, in a wall zone where no free sphere ever was
// above, would be missed: deep below the surface, it is no surface.)
void MaterialVolume::find_surface(const ParticleStore& ps, double probe, MPI_Comm comm) {
  if (radius_max_m_ == 0.0) {
    for (std::size_t k = 0; k < ps.n_owned; ++k)
      if (is_free(ps, k)) radius_max_m_ = std::max(radius_max_m_, ps.radius[k]);
    MPI_Allreduce(MPI_IN_PLACE, &radius_max_m_, 1, MPI_DOUBLE, MPI_MAX, comm);
  }
  const double cutoff =
      surface_min_m_ > -0.5 * kNone ? surface_min_m_ - 4.0 * radius_max_m_ : -kNone;
  for (int pass = 0; pass < 2; ++pass) {
    const double cut = pass == 0 ? cutoff : -kNone;
    std::fill(surface_.begin(), surface_.end(), -kNone);
    for (std::size_t k = 0; k < ps.n_owned; ++k)
      if (is_free(ps, k) && ps.position[k].z + ps.radius[k] >= cut)
        add_bottom_envelope(ps.position[k], ps.radius[k] + probe, surface_, -probe);
    MPI_Allreduce(MPI_IN_PLACE, surface_.data(), static_cast<int>(surface_.size()), MPI_DOUBLE,
                  MPI_MAX, comm);
    bool exact = cut <= -0.5 * kNone;
    if (!exact) {
      exact = true;
      for (std::size_t c = 0; c < surface_.size() && exact; ++c)
        if (had_surface_[c] && surface_[c] < cut + radius_max_m_) exact = false;
    }
    if (exact) break;
  }
  had_surface_.resize(surface_.size());
  surface_min_m_ = kNone;
  for (std::size_t c = 0; c < surface_.size(); ++c) {
    had_surface_[c] = surface_[c] > -0.5 * kNone;
    if (had_surface_[c]) surface_min_m_ = std::min(surface_min_m_, surface_[c]);
  }
  if (surface_min_m_ >= 0.5 * kNone) surface_min_m_ = -kNone;
}

// Heights l with z_l below top (0 .. n_z).
int MaterialVolume::heights_below(double top) const {
  const double h_z = grid_.dz() / sub_z_;
  const double t = std::clamp((top - grid_.z_min_m) / h_z - 0.5, -1.0, double(n_z_));
  return std::clamp(static_cast<int>(std::ceil(t)), 0, n_z_);
}

double MaterialVolume::surface_height(Vec3 x) const {
  const double R = std::hypot(x.x, x.y), h_r = grid_.dr() / sub_r_;
  const int j = std::clamp(static_cast<int>(std::floor((R - grid_.r_min_m) / h_r)), 0, n_r_ - 1);
  double theta = std::fmod(std::atan2(x.y, x.x), grid_.wedge_rad);
  if (theta < 0.0) theta += grid_.wedge_rad;
  const int i = std::clamp(static_cast<int>(theta / grid_.wedge_rad * n_theta_), 0, n_theta_ - 1);
  return surface_[column(j, i)];
}

void MaterialVolume::add_sample_fractions(double* material, double* below, double* bulk,
                                          std::size_t stride) const {
  const auto nb = static_cast<std::size_t>(grid_.n_bins());
  std::vector<double> m(nb, 0.0), s(nb, 0.0), u(nb, 0.0);
  const auto pstride = static_cast<std::size_t>(n_z_ + 1);
  for (int j = 0; j < n_r_; ++j) {
    const double r = column_r(j);
    const std::size_t row0 = static_cast<std::size_t>(j / sub_r_) * grid_.nz;
    for (int i = 0; i < n_theta_; ++i) {
      const double top = surface_[column(j, i)];
      const int below_count = heights_below(top), bulk_count = heights_below(top - margin_m_);
      const std::uint16_t* p = open_prefix_.data() + column(j, i) * pstride;
      const std::uint16_t* q = bulk_prefix_.data() + column(j, i) * pstride;
      for (int kb = 0; kb * sub_z_ < below_count; ++kb) {
        const int lo = kb * sub_z_, hi = std::min(below_count, lo + sub_z_);
        m[row0 + kb] += r * (p[hi] - p[lo]);
        s[row0 + kb] += r * (hi - lo);
        const int hb = std::min(bulk_count, lo + sub_z_);
        if (hb > lo) u[row0 + kb] += r * (q[hb] - q[lo]);
      }
    }
  }
  for (std::size_t b = 0; b < nb; ++b) {
    material[b * stride] += m[b] / bin_weight_[b];
    below[b * stride] += s[b] / bin_weight_[b];
    bulk[b * stride] += u[b] / bin_weight_[b];
  }
}

}  // namespace sbdem
