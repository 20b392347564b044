// Derived toroidal fields (see toroidal_fields.hpp): densities and stresses per bin, validity,
// the strain rate from gradients of the mean velocity, then the invariants; invalid bins are
// cleared last so no field holds anything but 0 there.
#include "sbdem/averaging/toroidal_fields.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace sbdem {

TensorInvariants tensor_invariants(const double* q) {
  Eigen::Matrix3d m;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) m(a, b) = 0.5 * (q[3 * a + b] + q[3 * b + a]);
  const double mean = m.trace() / 3.0;
  m -= mean * Eigen::Matrix3d::Identity();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(m, Eigen::EigenvaluesOnly);
  const Eigen::Vector3d ev = es.eigenvalues();  // ascending
  const double q1 = ev(2), q2 = ev(1), q3 = ev(0);
  const double dev =
      std::sqrt(((q1 - q2) * (q1 - q2) + (q2 - q3) * (q2 - q3) + (q3 - q1) * (q3 - q1)) / 6.0);
  return {mean, dev, q1 > 0.0 ? q2 / q1 : 0.0};
}

namespace {

void size_fields(FieldValues& f, int n_bins) {
#define SBDEM_SIZE_FIELD(name, ncomp, unit, doc) \
  f.name.assign(static_cast<std::size_t>(n_bins) * (ncomp), 0.0);
  SBDEM_TOROIDAL_FIELDS(SBDEM_SIZE_FIELD)
#undef SBDEM_SIZE_FIELD
  f.valid.assign(static_cast<std::size_t>(n_bins), 0);
}

// Densities, mean velocity and stress tensors of bin b (radial index i), and its validity.
void fill_bin(const ToroidalGrid& g, const FieldConstants& c, const double* s, double open,
              double n_samples, int i, std::size_t b, FieldValues& f) {
  const double material = s[kSumMaterial] / n_samples;
  f.material_fraction[b] = material;
  f.open_fraction[b] = open;
  f.below_surface_fraction[b] = s[kSumBelow] / n_samples;
  f.bulk_fraction[b] = s[kSumBulk] / n_samples;
  const double nv = s[kSumMaterial] * g.volume(i);  // samples x material volume
  const double mass = s[kSumMass];
  f.n_particles[b] = s[kSumCount] / n_samples;
  f.coordination[b] = s[kSumCount] > 0.0 ? s[kSumContacts] / s[kSumCount] : 0.0;
  if (mass > 0.0) {
    for (int a = 0; a < 3; ++a) f.velocity[3 * b + a] = s[kSumMomentum + a] / mass;
    f.angular_velocity[b] = s[kSumOmega] / mass;
  }
  if (!(nv > 0.0)) return;  // no material: invalid
  f.nu[b] = s[kSumVolume] / nv;
  f.density[b] = mass / nv;
  for (int a = 0; a < 9; ++a) {
    f.stress_kinetic[9 * b + a] = (s[kSumMvv + a] - s[kSumMeanFlow + a]) / nv;
    f.stress_contact[9 * b + a] = s[kSumContact + a] / nv;
    f.stress[9 * b + a] = f.stress_kinetic[9 * b + a] + f.stress_contact[9 * b + a];
    f.fabric[9 * b + a] = s[kSumFabric + a] / nv;
  }
  const double p = (f.stress[9 * b] + f.stress[9 * b + 4] + f.stress[9 * b + 8]) / 3.0;
  f.valid[b] = n_samples >= 1.0 && mass > 0.0 && f.n_particles[b] >= c.min_particles &&
               f.bulk_fraction[b] >= c.min_bulk_fraction && p > 0.0;
}

// Under gravity, bins whose pressure is far below the weight they carry are not valid: per
// column from the top, the weight per area of the free mass above each bin's centre (half its
// own), g sum m / (V / dz), against p = tr(sigma)/3.
void drop_weightless_bins(const ToroidalGrid& g, const FieldConstants& c, const double* sums,
                          double n_samples, FieldValues& f) {
  if (!(c.gravity_z_m_s2 > 0.0)) return;
  const int nz = g.nz;
  for (int i = 0; i < g.nr; ++i) {
    const double area_m2 = g.volume(i) / g.dz();
    double mass_above_kg = 0.0;
    for (int k = nz - 1; k >= 0; --k) {
      const auto b = static_cast<std::size_t>(i * nz + k);
      const double mass_kg = sums[b * kSumFields + kSumMass] / n_samples;
      const double weight_Pa = c.gravity_z_m_s2 * (mass_above_kg + 0.5 * mass_kg) / area_m2;
      mass_above_kg += mass_kg;
      if (!f.valid[b]) continue;
      const double p = (f.stress[9 * b] + f.stress[9 * b + 4] + f.stress[9 * b + 8]) / 3.0;
      if (p < kMinWeightShare * weight_Pa) f.valid[b] = 0;
    }
  }
}

// Derivative at index j of a field along one grid axis of n points, from valid neighbours:
// central when both are valid, one-sided when one is, 0 when none is.
template <class Value, class Ok, class Coord>
double derivative(int n, int j, Value v, Ok ok, Coord x) {
  const bool lo = j > 0 && ok(j - 1), hi = j + 1 < n && ok(j + 1);
  if (lo && hi) return (v(j + 1) - v(j - 1)) / (x(j + 1) - x(j - 1));
  if (hi) return (v(j + 1) - v(j)) / (x(j + 1) - x(j));
  if (lo) return (v(j) - v(j - 1)) / (x(j) - x(j - 1));
  return 0.0;
}

// SPEC section 4: e_rr = dv_r/dr, e_tt = v_r/r, e_zz = dv_z/dz, e_rt = (dv_t/dr - v_t/r)/2,
// e_rz = (dv_r/dz + dv_z/dr)/2, e_tz = (dv_t/dz)/2, at the bin centre radius r.
void fill_strain_rate(const ToroidalGrid& g, FieldValues& f) {
  const int nz = g.nz;
  auto ok_r = [&](int k) { return [&, k](int i) { return f.valid[i * nz + k] != 0; }; };
  auto ok_z = [&](int i) { return [&, i](int k) { return f.valid[i * nz + k] != 0; }; };
  auto rc = [&](int i) { return g.r_centre(i); };
  auto zc = [&](int k) { return g.z_centre(k); };
  for (int i = 0; i < g.nr; ++i)
    for (int k = 0; k < nz; ++k) {
      const std::size_t b = static_cast<std::size_t>(i * nz + k);
      if (!f.valid[b]) continue;
      double dr[3], dz[3];
      for (int a = 0; a < 3; ++a) {
        dr[a] = derivative(
            g.nr, i, [&](int ii) { return f.velocity[3 * (ii * nz + k) + a]; }, ok_r(k), rc);
        dz[a] = derivative(
            nz, k, [&](int kk) { return f.velocity[3 * (i * nz + kk) + a]; }, ok_z(i), zc);
      }
      const double r = g.r_centre(i);
      const double vr = f.velocity[3 * b], vt = f.velocity[3 * b + 1];
      const double e_rt = 0.5 * (dr[1] - vt / r), e_rz = 0.5 * (dz[0] + dr[2]), e_tz = 0.5 * dz[1];
      const double e[9] = {dr[0], e_rt, e_rz, e_rt, vr / r, e_tz, e_rz, e_tz, dz[2]};
      std::copy(e, e + 9, f.strain_rate.begin() + static_cast<std::ptrdiff_t>(9 * b));
    }
}

// Scalar invariants and derived numbers of a valid bin b.
void fill_invariants(const FieldConstants& c, std::size_t b, FieldValues& f) {
  const TensorInvariants s = tensor_invariants(&f.stress[9 * b]);
  const TensorInvariants e = tensor_invariants(&f.strain_rate[9 * b]);
  const TensorInvariants fab = tensor_invariants(&f.fabric[9 * b]);
  const double* k = &f.stress_kinetic[9 * b];
  const double d = c.diameter_m, rho = c.density_kg_m3;
  f.p[b] = s.mean;
  f.tau[b] = s.dev;
  f.mu[b] = s.dev / s.mean;
  f.stress_shape[b] = s.shape;
  f.p_kinetic[b] = (k[0] + k[4] + k[8]) / 3.0;
  f.gammadot[b] = e.dev;
  f.I[b] = e.dev * d / std::sqrt(s.mean / rho);
  f.I_k[b] = f.p_kinetic[b] > 0.0 ? e.dev * d / std::sqrt(f.p_kinetic[b] / rho) : 0.0;
  f.p_star[b] = s.mean * d / c.stiffness_N_m;
  f.F_v[b] = fab.mean;
  f.F_dev[b] = fab.dev;
  f.fabric_shape[b] = fab.shape;
  f.contact_number_density[b] = 3.0 * fab.mean;
  f.T_gammadot[b] = e.dev > 0.0 ? 1.0 / e.dev : 0.0;
  f.T_p[b] = d * std::sqrt(rho / s.mean);
}

void clear_invalid(FieldValues& f) {
  const std::size_t n = f.valid.size();
  for (std::size_t b = 0; b < n; ++b) {
    if (f.valid[b]) continue;
#define SBDEM_CLEAR_FIELD(name, ncomp, unit, doc)                        \
  if (!kept_in_invalid_bins(#name))                                      \
    std::fill(f.name.begin() + static_cast<std::ptrdiff_t>(b * (ncomp)), \
              f.name.begin() + static_cast<std::ptrdiff_t>((b + 1) * (ncomp)), 0.0);
    SBDEM_TOROIDAL_FIELDS(SBDEM_CLEAR_FIELD)
#undef SBDEM_CLEAR_FIELD
  }
}

}  // namespace

FieldValues derive_fields(const ToroidalGrid& grid, const FieldConstants& c, const double* sums,
                          const std::vector<double>& open_fraction, double n_samples) {
  FieldValues f;
  size_fields(f, grid.n_bins());
  if (n_samples < 1.0) return f;
  for (int i = 0; i < grid.nr; ++i)
    for (int k = 0; k < grid.nz; ++k) {
      const auto b = static_cast<std::size_t>(i * grid.nz + k);
      fill_bin(grid, c, sums + b * kSumFields, open_fraction[b], n_samples, i, b, f);
    }
  drop_weightless_bins(grid, c, sums, n_samples, f);
  fill_strain_rate(grid, f);
  for (std::size_t b = 0; b < f.valid.size(); ++b)
    if (f.valid[b]) fill_invariants(c, b, f);
  clear_invalid(f);
  return f;
}

void flatten_fields(const FieldValues& f, std::vector<double>& out) {
  out.clear();
#define SBDEM_FLATTEN_FIELD(name, nc, unit, doc) \
  out.insert(out.end(), f.name.begin(), f.name.end());
  SBDEM_TOROIDAL_FIELDS(SBDEM_FLATTEN_FIELD)
#undef SBDEM_FLATTEN_FIELD
}

}  // namespace sbdem
