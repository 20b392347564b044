// Toroidal averages against closed forms (SPEC section 4), one rank.
//   static contacts: two free spheres, a glued one and a plane wall, all at rest with fixed
//     overlaps; the forces are k_n delta n, so the contact stress -sum l F / V and the fabric
//     sum V_p n n / V of the bin follow by hand (-l F rotated into the cylindrical basis at
//     the middle of its branch, n n at the particle centre); tight tolerance (1e-10 of the
//     largest component: the overlaps are differences of positions of order 1e-2 m);
//   rigid rotation: particles at the bin-centre radii moving with Omega z x r (plus +-dv along
//     e_r, whose spread gives a known kinetic pressure): v_theta = Omega r, angular velocity
//     Omega, strain rate 0 and p = sum m dv^2 / (3 V), to round-off;
//   prescribed shear: v_theta = c z and v_theta = c z r / r_ref: central and one-sided
//     differences are exact for these (bi)linear fields, so gammadot equals e_dev of the
//     SPEC strain-rate tensor of the analytic field at the bin centres, to round-off;
//   static bed under gravity (frictionless, one radial bin, 40 samples over 4000 steps): the
//     integral of sigma_zz over the grid equals the contact virial sum_p z_p F_pz - sum_walls
//     z_c F_cz exactly (1e-12: every contact side counted once, wall contacts clamped in),
//     and g sum m z for a bed at rest (2e-3: residual vibrations); per bin, sigma_zz is the
//     weight of the material above, bin-averaged (physics: 3 % per bin; measured 0.9 % with
//     volume binning, 0.1 % with branch binning, while centre binning of each branch at its
//     contact point traded up to 12 % between neighbouring bins);
//   static lattices: a simple cubic lattice of equal spheres with equal overlaps in the
//     quarter ring, against nu = V_p / s^3 and sigma = (k_n delta / s^2) 1 in every interior
//     bin for several placements of the grid (see the test);
//   surface layer: the surface profile's angular velocity is that of the top layers only;
//   fields.h5 layout: names, shapes, units, attributes (a 200 kB scene string), uint8 valid
//     flags, no NaN or infinity, zeros in invalid bins, no temporary file left behind.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <string>
#include <variant>
#include <vector>

#include "sbdem/averaging/band_centre.hpp"
#include "sbdem/averaging/toroidal.hpp"
#include "sbdem/io/fields_h5.hpp"
#include "sbdem/particles/sphere.hpp"
#include "support/beds.hpp"

namespace {

using namespace sbdem;
using sbdem::testing::BedSpec;

constexpr double kDensity = 2000.0;   // kg/m^3
constexpr double kStiffness = 100.0;  // N/m

AveragerConfig grid_config(double r0, double r1, double z_top, double dr, double dz,
                           double sector) {
  AveragerConfig a;
  a.r_inner_m = r0, a.r_outer_m = r1, a.z_top_m = z_top, a.dr_m = dr, a.dz_m = dz;
  a.sector_degrees = sector;
  a.diameter_mean_m = 2e-3, a.density_kg_m3 = kDensity, a.stiffness_N_m = kStiffness;
  a.free_surface = false;  // these particle sets have no bed whose surface would mean anything
  return a;
}

EngineConfig quiet_config(double sector) {
  EngineConfig cfg;
  cfg.contact = {kStiffness, 2e-3, 2.0 / 7.0 * kStiffness, 0.5e-3, 0.3};
  cfg.dt_s = 1e-5;
  cfg.skin_m = 0.2e-3;
  cfg.friction = true;
  cfg.sector_degrees = sector;
  return cfg;
}

const FieldDataset& field(const FieldsFile& f, const std::string& name) {
  const FieldDataset* d = f.find(name);
  if (d == nullptr) throw std::runtime_error("no field " + name);
  return *d;
}
double value(const FieldsFile& f, const std::string& name, int bin, int comp = 0) {
  const FieldDataset& d = field(f, name);
  const std::size_t ncomp = d.values.size() / f.valid.size();
  return d.values[static_cast<std::size_t>(bin) * ncomp + static_cast<std::size_t>(comp)];
}

Vec3 unit(Vec3 v) {
  return (1.0 / norm(v)) * v;
}

// Components (r, theta, z) of v in the basis at point c (computed here independently).
Vec3 cyl(Vec3 c, Vec3 v) {
  const double r = std::hypot(c.x, c.y);
  return {(c.x * v.x + c.y * v.y) / r, (-c.y * v.x + c.x * v.y) / r, v.z};
}

// sqrt(D:D/2) of the symmetric part: equals Q_dev of SPEC 4 (J2 of the deviator).
double dev_closed_form(const double* q) {
  double s[9];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) s[3 * i + j] = 0.5 * (q[3 * i + j] + q[3 * j + i]);
  const double m = (s[0] + s[4] + s[8]) / 3.0;
  s[0] -= m, s[4] -= m, s[8] -= m;
  double dd = 0.0;
  for (double x : s) dd += x * x;
  return std::sqrt(0.5 * dd);
}

double sphere_volume(double a) {
  return 4.0 / 3.0 * std::numbers::pi * a * a * a;
}

TEST(Averaging, StaticContactsGiveExactContactStressAndFabric) {
  const double a1 = 1.0e-3, a2 = 1.2e-3, a3 = 0.9e-3;  // m
  const double d12 = 2e-5, d13 = 3e-5, dw = 1.5e-5;    // m, overlaps
  const double th = 0.7;
  const Vec3 x1{0.03 * std::cos(th), 0.03 * std::sin(th), 0.005};
  const Vec3 u = unit({0.3, 0.8, 0.5});
  const Vec3 v = unit(cross(u, {0, 0, 1}));
  const Vec3 x2 = x1 + (a1 + a2 - d12) * u, x3 = x1 + (a1 + a3 - d13) * v;
  const Vec3 wall_point = x2 + (a2 - dw) * u;
  ParticleStore ps;
  ps.push_back(0, x1, {}, {}, a1, sphere_mass(a1, kDensity), Motion::free);
  ps.push_back(1, x2, {}, {}, a2, sphere_mass(a2, kDensity), Motion::free);
  ps.push_back(2, x3, {}, {}, a3, sphere_mass(a3, kDensity), Motion::fixed);  // glued: wall
  Simulation sim(MPI_COMM_WORLD, quiet_config(90.0), std::move(ps),
                 {PlaneWall{wall_point, -1.0 * u, {}}});
  for (const Binning binning : {Binning::volume, Binning::branch}) {
    AveragerConfig config = grid_config(0.02, 0.04, 0.01, 0.02, 0.01, 90.0);
    config.binning = binning;
    ToroidalAverager avg(config);
    ASSERT_EQ(avg.grid().n_bins(), 1);
    avg.sample(sim, MPI_COMM_WORLD);
    const FieldsFile f = avg.fields(MPI_COMM_WORLD, {}, {});

    const double V = 0.25 * std::numbers::pi * (0.04 * 0.04 - 0.02 * 0.02) * 0.01;
    const double V1 = sphere_volume(a1), V2 = sphere_volume(a2);
    struct Side {
      Vec3 x, l, force;
      double vp;
    };
    const Side sides[] = {
        {x1, (a1 - 0.5 * d12) * u, -kStiffness * d12 * u, V1},  // 1 <- 2
        {x2, -(a2 - 0.5 * d12) * u, kStiffness * d12 * u, V2},  // 2 <- 1
        {x1, (a1 - 0.5 * d13) * v, -kStiffness * d13 * v, V1},  // 1 <- glued 3
        {x2, (a2 - 0.5 * dw) * u, -kStiffness * dw * u, V2},    // 2 <- wall
    };
    double sigma[9] = {}, fabric[9] = {};
    for (const Side& s : sides) {
      // -l F in the basis at the centre (volume) or the middle of the branch (branch)
      const Vec3 c = binning == Binning::volume ? s.x : s.x + 0.5 * s.l;
      const Vec3 l = cyl(c, s.l), F = cyl(c, s.force), n = cyl(s.x, unit(s.l));  // n n: at x_p
      const double lv[3] = {l.x, l.y, l.z}, Fv[3] = {F.x, F.y, F.z}, nv[3] = {n.x, n.y, n.z};
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
          sigma[3 * i + j] -= lv[i] * Fv[j] / V;
          fabric[3 * i + j] += s.vp * nv[i] * nv[j] / V;
        }
    }
    double smax = 0.0, fmax = 0.0;
    for (int e = 0; e < 9; ++e)
      smax = std::max(smax, std::fabs(sigma[e])), fmax = std::max(fmax, std::fabs(fabric[e]));
    for (int e = 0; e < 9; ++e) {
      EXPECT_NEAR(value(f, "stress_contact", 0, e), sigma[e], 1e-10 * smax) << "component " << e;
      EXPECT_NEAR(value(f, "stress", 0, e), sigma[e], 1e-10 * smax) << "component " << e;
      EXPECT_EQ(value(f, "stress_kinetic", 0, e), 0.0);
      EXPECT_NEAR(value(f, "fabric", 0, e), fabric[e], 1e-12 * fmax) << "component " << e;
    }
    const double p = (sigma[0] + sigma[4] + sigma[8]) / 3.0, tau = dev_closed_form(sigma);
    const double Fv = (fabric[0] + fabric[4] + fabric[8]) / 3.0;
    EXPECT_EQ(f.valid[0], 1);
    EXPECT_NEAR(value(f, "p", 0), p, 1e-10 * smax);
    EXPECT_NEAR(value(f, "tau", 0), tau, 1e-10 * smax);
    EXPECT_NEAR(value(f, "mu", 0), tau / p, 1e-9);
    EXPECT_NEAR(value(f, "p_star", 0), p * 2e-3 / kStiffness, 1e-10 * smax * 2e-3 / kStiffness);
    EXPECT_NEAR(value(f, "F_v", 0), Fv, 1e-12 * fmax);
    EXPECT_NEAR(value(f, "F_dev", 0), dev_closed_form(fabric), 1e-12 * fmax);
    EXPECT_NEAR(value(f, "contact_number_density", 0), 2.0 * (V1 + V2) / V, 1e-12);
    EXPECT_DOUBLE_EQ(value(f, "coordination", 0), 2.0);  // 4 contacts of 2 free particles
    EXPECT_DOUBLE_EQ(value(f, "n_particles", 0), 2.0);   // the glued one is wall
    EXPECT_NEAR(value(f, "nu", 0), (V1 + V2) / V, 1e-15);
    EXPECT_EQ(value(f, "gammadot", 0), 0.0);
    EXPECT_EQ(value(f, "T_gammadot", 0), 0.0);  // undefined without shear: 0, not infinity
    std::printf("%s binning: ", binning == Binning::volume ? "volume" : "branch");
    std::printf("static contacts: p %.6e Pa, tau %.6e Pa, F_v %.6e, mu %.4f\n", p, tau, Fv,
                tau / p);
  }
}

// Eight particles per bin at the bin-centre radius (4 azimuths x 2 heights, z_c -+ dz/4),
// velocity v_theta(x) e_theta + s dv e_r with s = +1, -1, +1, -1 along theta.
template <class VTheta>
ParticleStore ring_particles(const ToroidalGrid& g, VTheta v_theta, double dv) {
  ParticleStore ps;
  std::int64_t id = 0;
  const double a = 1e-3, m = sphere_mass(a, kDensity);
  for (int i = 0; i < g.nr; ++i)
    for (int k = 0; k < g.nz; ++k)
      for (int j = 0; j < 4; ++j)
        for (int h = 0; h < 2; ++h) {
          const double th = (15.0 + 20.0 * j) * std::numbers::pi / 180.0, r = g.r_centre(i);
          const Vec3 x{r * std::cos(th), r * std::sin(th),
                       g.z_centre(k) + (h == 0 ? -0.25 : 0.25) * g.dz()};
          const Vec3 e_r{std::cos(th), std::sin(th), 0.0}, e_t{-std::sin(th), std::cos(th), 0.0};
          const double s = j % 2 == 0 ? 1.0 : -1.0;
          ps.push_back(id++, x, v_theta(x) * e_t + s * dv * e_r, {}, a, m, Motion::free);
        }
  return ps;
}

TEST(Averaging, RigidRotationHasNoStrainRate) {
  ToroidalAverager avg(grid_config(0.02, 0.05, 0.02, 0.01, 0.01, 90.0));
  const ToroidalGrid& g = avg.grid();
  const double omega = 3.0, dv = 0.01;  // rad/s, m/s
  Simulation sim(MPI_COMM_WORLD, quiet_config(90.0),
                 ring_particles(
                     g, [&](Vec3 x) { return omega * std::hypot(x.x, x.y); }, dv),
                 {});
  avg.sample(sim, MPI_COMM_WORLD);
  const FieldsFile f = avg.fields(MPI_COMM_WORLD, {}, {});
  const double m = sphere_mass(1e-3, kDensity);
  double worst_e = 0.0;
  for (int i = 0; i < g.nr; ++i)
    for (int k = 0; k < g.nz; ++k) {
      const int b = i * g.nz + k;
      const double r = g.r_centre(i), V = g.volume(i);
      ASSERT_EQ(f.valid[b], 1) << "bin " << b;
      EXPECT_NEAR(value(f, "velocity", b, 0), 0.0, 1e-14 * dv);
      EXPECT_NEAR(value(f, "velocity", b, 1), omega * r, 1e-13 * omega * r);
      EXPECT_NEAR(value(f, "velocity", b, 2), 0.0, 1e-15);
      EXPECT_NEAR(value(f, "angular_velocity", b), omega, 1e-13 * omega);
      for (int e = 0; e < 9; ++e)
        worst_e = std::max(worst_e, std::fabs(value(f, "strain_rate", b, e)));
      EXPECT_LT(value(f, "gammadot", b), 1e-12 * omega);
      EXPECT_NEAR(value(f, "stress_kinetic", b, 0), 8.0 * m * dv * dv / V, 1e-12 * m * dv * dv / V);
      EXPECT_NEAR(value(f, "p", b), 8.0 * m * dv * dv / (3.0 * V), 1e-12 * m * dv * dv / V);
      EXPECT_DOUBLE_EQ(value(f, "n_particles", b), 8.0);
      EXPECT_EQ(value(f, "coordination", b), 0.0);
    }
  std::printf("rigid rotation: largest strain-rate component %.2e 1/s (Omega %.1f rad/s)\n",
              worst_e, omega);
  EXPECT_LT(worst_e, 1e-12 * omega);
}

// gammadot = e_dev of the SPEC tensor of an azimuthal flow v_theta(r, z) at the bin centres.
void check_shear(const char* label, double c, double r_ref, bool pure) {
  ToroidalAverager avg(grid_config(0.02, 0.05, 0.03, 0.01, 0.01, 90.0));
  const ToroidalGrid& g = avg.grid();
  auto v_theta = [&](Vec3 x) { return pure ? c * x.z * std::hypot(x.x, x.y) / r_ref : c * x.z; };
  Simulation sim(MPI_COMM_WORLD, quiet_config(90.0), ring_particles(g, v_theta, 0.01), {});
  avg.sample(sim, MPI_COMM_WORLD);
  const FieldsFile f = avg.fields(MPI_COMM_WORLD, {}, {});
  double worst = 0.0;
  for (int i = 0; i < g.nr; ++i)
    for (int k = 0; k < g.nz; ++k) {
      const int b = i * g.nz + k;
      const double r = g.r_centre(i), z = g.z_centre(k);
      // Analytic derivatives of v_theta at the bin centre, into the SPEC formulas.
      const double dvt_dr = pure ? c * z / r_ref : 0.0, dvt_dz = pure ? c * r / r_ref : c;
      const double vt = pure ? c * z * r / r_ref : c * z;
      const double e_rt = 0.5 * (dvt_dr - vt / r), e_tz = 0.5 * dvt_dz;
      const double expected = std::sqrt(e_rt * e_rt + e_tz * e_tz);  // e_dev of that tensor
      ASSERT_EQ(f.valid[b], 1);
      const double got = value(f, "gammadot", b);
      worst = std::max(worst, std::fabs(got - expected) / expected);
      EXPECT_NEAR(value(f, "strain_rate", b, 1), e_rt, 1e-12 * c);
      EXPECT_NEAR(value(f, "strain_rate", b, 5), e_tz, 1e-12 * c);
      EXPECT_NEAR(value(f, "strain_rate", b, 7), e_tz, 1e-12 * c);
      for (int e : {0, 2, 4, 6, 8}) EXPECT_NEAR(value(f, "strain_rate", b, e), 0.0, 1e-12 * c) << e;
      const double p = value(f, "p", b), d = 2e-3;
      EXPECT_NEAR(value(f, "I", b), got * d / std::sqrt(p / kDensity), 1e-12);
      EXPECT_NEAR(value(f, "I_k", b), value(f, "I", b), 1e-12);  // no contacts: p = p_kinetic
      EXPECT_NEAR(value(f, "T_gammadot", b), 1.0 / got, 1e-9 / got);
      EXPECT_NEAR(value(f, "T_p", b), d * std::sqrt(kDensity / p),
                  1e-9 * d * std::sqrt(kDensity / p));
      EXPECT_NEAR(value(f, "mu", b), value(f, "tau", b) / p, 1e-12);
    }
  std::printf("%s: worst relative gammadot error %.2e\n", label, worst);
  EXPECT_LT(worst, 1e-12);
}

TEST(Averaging, PrescribedShearGivesSpecShearRate) {
  check_shear("v_theta = c z", 2.0, 0.0, false);
  check_shear("v_theta = c z r / r_ref", 2.0, 0.03, true);
}

// A frictionless bed settled under gravity in a narrow wedge.
TEST(Averaging, StaticBedCarriesItsWeight) {
  BedSpec b;
  b.layers = 60;
  b.sector_degrees = 30.0;
  b.restitution = 0.2;  // settles in about 40000 steps
  Simulation sim(MPI_COMM_WORLD, sbdem::testing::bed_config(b), sbdem::testing::lattice_bed(b),
                 sbdem::testing::bed_walls(b));
  const std::int64_t n = sim.total_particles();
  const double ke_limit = 1e-5 * sbdem::testing::mean_mass(b) * b.g_m_s2 * 2e-3;
  std::int64_t steps = 0;
  while (steps < 80000 && (steps < 20000 || sim.energies().kinetic_translational / n > ke_limit)) {
    sim.run_steps(1000);
    steps += 1000;
  }
  const double ke = sim.energies().kinetic_translational / n;
  std::printf(
      "bed of %lld particles settled in %lld steps (KE per particle %.2e J, limit %.2e J)\n",
      static_cast<long long>(n), static_cast<long long>(steps), ke, ke_limit);
  ASSERT_LT(ke, ke_limit);
  AveragerConfig ac = grid_config(b.r_inner_m, b.r_outer_m, 0.06, b.r_outer_m - b.r_inner_m, 4e-3,
                                  b.sector_degrees);
  ToroidalAverager avg(ac);
  // Virial of the contacts, exact for any state: sum_(p,c) -l F = sum_p x_p F_p - sum_walls x_c F_c
  // (pair contact points coincide and their forces cancel); its zz part is basis-free.
  const int n_samples = 40;  // over 4000 steps: many periods of the residual vibrations
  double virial_zz = 0.0, g_m_z = 0.0;
  // Weight above each height z, averaged over each bin's heights: g sum_p m_p [z_p > z], i.e.
  // per bin g sum_p m_p clamp(z_p - z_k, 0, dz) / dz (the vertical stress of a static bed on
  // frictionless side walls, per unit horizontal area, averaged over the bin).
  const ToroidalGrid& g = avg.grid();
  std::vector<double> weight(static_cast<std::size_t>(g.nz), 0.0);
  for (int s = 0; s < n_samples; ++s) {
    sim.run_steps(100);
    avg.sample(sim, MPI_COMM_WORLD);
    const ParticleStore& ps = sim.particles();
    for (std::size_t k = 0; k < ps.n_owned; ++k) {
      virial_zz += ps.position[k].z * ps.force[k].z / n_samples;
      g_m_z += b.g_m_s2 * ps.mass[k] * ps.position[k].z / n_samples;
      for (int j = 0; j < g.nz; ++j)
        weight[j] += b.g_m_s2 * ps.mass[k] *
                     std::clamp(ps.position[k].z - g.z_edge(j), 0.0, g.dz()) / g.dz() / n_samples;
    }
    for (std::size_t w = 0; w < sim.walls().size(); ++w)
      for (std::size_t q = 0; q < sim.wall_contacts()[w].particle.size(); ++q) {
        const std::uint32_t k = sim.wall_contacts()[w].particle[q];
        const Vec3 f_w = sim.wall_contacts()[w].force[q];
        const WallHit hit =
            std::visit([&](const auto& wl) { return wl.hit(ps.position[k]); }, sim.walls()[w]);
        const double overlap = ps.radius[k] - hit.gap_m;
        if (overlap > 0.0)
          virial_zz -= (ps.position[k].z - (ps.radius[k] - 0.5 * overlap) * hit.normal.z) * f_w.z /
                       n_samples;
      }
  }
  const FieldsFile f = avg.fields(MPI_COMM_WORLD, {}, {});
  const double area = 0.5 * g.wedge_rad * (b.r_outer_m * b.r_outer_m - b.r_inner_m * b.r_inner_m);
  double integral = 0.0, top = 0.0;
  for (int k = 0; k < g.nz; ++k) {
    integral += value(f, "stress_contact", k, 8) * g.volume(0);
    if (value(f, "n_particles", k) > 0.0) top = g.z_edge(k + 1);
  }
  std::printf(
      "integral of sigma_zz dV %.9e N m, contact virial %.9e N m (relative difference %.1e), "
      "g sum m z %.6e N m (ratio %.5f)\n",
      integral, virial_zz, integral / virial_zz - 1.0, g_m_z, integral / g_m_z);
  EXPECT_NEAR(integral / virial_zz, 1.0, 1e-12);
  EXPECT_NEAR(integral / g_m_z, 1.0, 2e-3);  // static: contact forces carry the weight
  // Interior layers: from the second bin to three bins below the top of the bed. One bin
  // (2 d) resolves the layered packing only roughly: a contact's whole branch vector goes to
  // the bin of its contact point, so neighbouring bins trade several per cent. Summed from a
  // bin up to the surface (the integral of sigma_zz over z), only the one boundary at the
  // bottom of the sum trades, so those sums agree closely.
  const int k_top = static_cast<int>(std::lround(top / g.dz()));
  ASSERT_GE(k_top, 6) << "bed too shallow";
  double worst_bin = 0.0, worst_sum = 0.0;
  for (int k = 1; k <= k_top - 3; ++k) {
    const double w = weight[k] / area;
    const double szz = value(f, "stress", k, 8), p = value(f, "p", k);
    std::printf(
        "  z %.1f mm: nu %.3f sigma_zz %.4f Pa, weight above %.4f Pa (%+.2f%%), p %.4f Pa "
        "(p/sigma_zz %.3f), mu %.3f\n",
        1e3 * g.z_centre(k), value(f, "nu", k), szz, w, 100 * (szz / w - 1), p, p / szz,
        value(f, "mu", k));
    worst_bin = std::max(worst_bin, std::fabs(szz / w - 1.0));
    double upper = 0.0, upper_weight = 0.0;
    for (int j = k; j < g.nz; ++j)
      upper += value(f, "stress", j, 8), upper_weight += weight[j] / area;
    worst_sum = std::max(worst_sum, std::fabs(upper / upper_weight - 1.0));
  }
  std::printf(
      "worst deviation from the weight above: one bin %.2f%%, summed up to the surface %.2f%%\n",
      100 * worst_bin, 100 * worst_sum);
  EXPECT_LT(worst_bin, 0.03);
  EXPECT_LT(worst_sum, 0.03);
}

// A simple cubic lattice of spheres (radius a, spacing s = 2a - delta: every neighbour pair
// overlaps by delta) in the quarter ring r_lo <= r < r_hi, with layers z_0 + k s below z_hi.
// The axis lies at a cell centre, so the lattice maps onto itself under the wedge's
// 90-degree rotation and the seam is seamless.
ParticleStore cubic_lattice(double a, double s, double r_lo, double r_hi, double z_0, double z_hi) {
  ParticleStore ps;
  std::int64_t id = 0;
  const int n = static_cast<int>(r_hi / s) + 1;
  for (double z = z_0; z < z_hi; z += s)
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        const Vec3 x{(i + 0.5) * s, (j + 0.5) * s, z};
        const double r = std::hypot(x.x, x.y);
        if (r >= r_lo && r < r_hi)
          ps.push_back(id++, x, {}, {}, a, sphere_mass(a, kDensity), Motion::free);
      }
  return ps;
}

struct LatticeError {
  double nu = 0.0, p = 0.0, szz = 0.0, fv = 0.0;  // worst relative deviation over interior bins
  void add(double got_nu, double nu_exact, double got_p, double p_exact, double got_szz,
           double got_fv) {
    nu = std::max(nu, std::fabs(got_nu / nu_exact - 1.0));
    p = std::max(p, std::fabs(got_p / p_exact - 1.0));
    szz = std::max(szz, std::fabs(got_szz / p_exact - 1.0));
    fv = std::max(fv, std::fabs(got_fv / (2.0 * nu_exact) - 1.0));
  }
};

// Every interior bin of a static cubic lattice (no bin on the grid's edge, whose open-ended
// shares take the parts beyond it) against nu = V_p / s^3, sigma = (k_n delta / s^2) 1 and
// F_v = 2 nu (two contacts per axis), for grids placed at three radial offsets and lattices
// at three heights, with dz = 2 s (commensurate with the layers) and dz = 2.3 s.
// Volume binning: with dz = 2 s every field is right to 0.2 %, the lattice's own
// incommensurability with annular bins; with dz = 2.3 s a bin holds 2.3 layers of a layered
// solid, whose mean volume fraction really depends on where the bin cuts them (up to 6 %: the
// definition, not an error). Branch binning shares nu and the fabric the same way, but the
// branch vectors of a lattice lie on lines (vertical ones at the columns' radii, horizontal
// ones at the layers' heights), so its stress counts lines: 3-8 % at dz = 2 s. Centre
// binning counts centres: 8 % at dz = 2 s, 38 % at dz = 2.3 s. Volume binning is the
// default; the test fails if it stops being the least biased.
TEST(Averaging, StaticLatticeGivesItsDensityAndStressInEveryInteriorBin) {
  const double a = 1e-3, delta = 2e-5, s = 2.0 * a - delta;
  const double nu = sphere_volume(a) / (s * s * s), p = kStiffness * delta / (s * s);
  LatticeError err[3][2];  // [volume, branch, centre][dz = 2 s, 2.3 s]
  for (const double z_shift : {0.13, 0.37, 0.71}) {
    Simulation sim(MPI_COMM_WORLD, quiet_config(90.0),
                   cubic_lattice(a, s, 0.016, 0.060, -4.0 * s + z_shift * s, 0.024), {});
    for (int bi = 0; bi < 3; ++bi)
      for (int di = 0; di < 2; ++di)
        for (const double r_offset : {0.0, 0.3, 0.71}) {
          const double dz = (di == 0 ? 2.0 : 2.3) * s, dr = 2.0 * s;
          const double r0 = 0.021 + r_offset * s;
          AveragerConfig c = grid_config(r0, r0 + 9 * dr, 5 * dz, dr, dz, 90.0);
          c.binning = bi == 0 ? Binning::volume : bi == 1 ? Binning::branch : Binning::centre;
          ToroidalAverager avg(c);
          avg.sample(sim, MPI_COMM_WORLD);
          const FieldsFile f = avg.fields(MPI_COMM_WORLD, {}, {});
          const ToroidalGrid& g = avg.grid();
          for (int i = 1; i + 1 < g.nr; ++i)
            for (int k = 1; k + 1 < g.nz; ++k) {
              const int b = i * g.nz + k;
              ASSERT_EQ(f.valid[b], 1) << "bin " << i << ", " << k;
              if (std::getenv("SBDEM_DEBUG_LATTICE") && z_shift == 0.13 && r_offset == 0.0)
                std::printf(
                    "bin %d %d binning %d dz %d: nu %.4f p/p0 %.4f szz/p0 %.4f srr/p0 %.4f stt/p0 "
                    "%.4f coord %.3f\n",
                    i, k, bi, di, value(f, "nu", b) / nu, value(f, "p", b) / p,
                    value(f, "stress", b, 8) / p, value(f, "stress", b, 0) / p,
                    value(f, "stress", b, 4) / p, value(f, "coordination", b));
              err[bi][di].add(value(f, "nu", b), nu, value(f, "p", b), p, value(f, "stress", b, 8),
                              value(f, "F_v", b));
            }
        }
  }
  const char* names[3] = {"volume", "branch", "centre"};
  for (int bi = 0; bi < 3; ++bi)
    for (int di = 0; di < 2; ++di)
      std::printf(
          "%s binning, dz = %.1f s: worst nu %.2f%%, p %.2f%%, sigma_zz %.2f%%, F_v %.2f%%\n",
          names[bi], di == 0 ? 2.0 : 2.3, 100 * err[bi][di].nu, 100 * err[bi][di].p,
          100 * err[bi][di].szz, 100 * err[bi][di].fv);
  const LatticeError& v = err[0][0];
  EXPECT_LT(std::max({v.nu, v.p, v.szz, v.fv}), 0.005);
  EXPECT_LT(std::max(err[1][0].nu, err[1][0].fv), 0.005);  // branch: the same particle shares
  EXPECT_GT(err[1][0].szz, 5.0 * v.szz);                   // ... but its stress counts lines
  EXPECT_GT(err[2][0].nu, 10.0 * v.nu);                    // centre: counts centres
  EXPECT_LT(err[0][1].nu, 0.07);                           // 2.3 layers per bin: physics
  EXPECT_GT(err[2][1].nu, 5.0 * err[0][1].nu);
}

TEST(Averaging, FieldsFileLayout) {
  BedSpec b;
  b.layers = 4;
  b.sector_degrees = 90.0;
  b.r_outer_m = 0.025;
  b.friction = 0.3;
  Simulation sim(MPI_COMM_WORLD, sbdem::testing::bed_config(b), sbdem::testing::lattice_bed(b),
                 sbdem::testing::bed_walls(b));
  sim.run_steps(400);
  AveragerConfig ac = grid_config(b.r_inner_m, b.r_outer_m, 0.015, 4e-3, 4e-3, b.sector_degrees);
  ac.free_surface = true;
  ac.wall_margin_m = 0.5e-3;   // four layers: a thin layered zone and a low threshold leave
  ac.min_bulk_fraction = 0.5;  // bulk bins to mark valid
  ToroidalAverager avg(ac);
  avg.set_walls(sim, MPI_COMM_WORLD);
  for (int s = 0; s < 12; ++s) {
    sim.run_steps(20);
    avg.sample(sim, MPI_COMM_WORLD);
  }
  const std::string scene(200000, 'x');
  const std::string path = "layout_fields.h5";
  avg.write(path, MPI_COMM_WORLD, {{"scene", scene}, {"sbdem_version", "test"}}, {{"T_k_s", 1.5}});
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  const FieldsFile f = read_fields_h5(path);
  const ToroidalGrid& g = avg.grid();
  const auto nr = static_cast<std::size_t>(g.nr), nz = static_cast<std::size_t>(g.nz);
  ASSERT_EQ(f.r.size(), nr);
  ASSERT_EQ(f.z.size(), nz);
  ASSERT_EQ(f.r_edges.size(), nr + 1);
  ASSERT_EQ(f.z_edges.size(), nz + 1);
  EXPECT_DOUBLE_EQ(f.r_edges.front(), b.r_inner_m);
  EXPECT_DOUBLE_EQ(f.r_edges.back(), b.r_outer_m);
  EXPECT_DOUBLE_EQ(f.z_edges.front(), 0.0);
  for (std::size_t i = 0; i < nr; ++i)
    EXPECT_DOUBLE_EQ(f.r[i], 0.5 * (f.r_edges[i] + f.r_edges[i + 1]));
  ASSERT_EQ(f.valid.size(), nr * nz);
  const std::vector<std::pair<std::string, std::size_t>> expected = {{"nu", 1},
                                                                     {"density", 1},
                                                                     {"n_particles", 1},
                                                                     {"coordination", 1},
                                                                     {"velocity", 3},
                                                                     {"angular_velocity", 1},
                                                                     {"stress_kinetic", 9},
                                                                     {"stress_contact", 9},
                                                                     {"stress", 9},
                                                                     {"fabric", 9},
                                                                     {"strain_rate", 9},
                                                                     {"p", 1},
                                                                     {"tau", 1},
                                                                     {"mu", 1},
                                                                     {"gammadot", 1},
                                                                     {"I", 1},
                                                                     {"I_k", 1},
                                                                     {"p_star", 1},
                                                                     {"F_v", 1},
                                                                     {"F_dev", 1},
                                                                     {"contact_number_density", 1},
                                                                     {"stress_shape", 1},
                                                                     {"fabric_shape", 1},
                                                                     {"T_gammadot", 1},
                                                                     {"T_p", 1},
                                                                     {"material_fraction", 1},
                                                                     {"open_fraction", 1},
                                                                     {"below_surface_fraction", 1},
                                                                     {"bulk_fraction", 1}};
  for (const auto& [name, ncomp] : expected)
    for (const std::string& n :
         {name, name + "_stderr", name + "_stderr_time", name + "_stderr_space", name + "_neff"}) {
      const FieldDataset* d = f.find(n);
      ASSERT_NE(d, nullptr) << n;
      std::vector<std::size_t> shape{nr, nz};
      if (ncomp == 3) shape.push_back(3);
      if (ncomp == 9) shape.insert(shape.end(), {3, 3});
      EXPECT_EQ(d->shape, shape) << n;
      EXPECT_FALSE(d->unit.empty()) << n;
    }
  EXPECT_EQ(field(f, "p").unit, "Pa");
  int n_valid = 0;
  for (const FieldDataset& d : f.fields) {
    const std::size_t ncomp = d.values.size() / f.valid.size();
    const bool error = d.name.find("_stderr") != std::string::npos || d.name.ends_with("_neff");
    for (std::size_t e = 0; e < d.values.size(); ++e) {
      // An error that cannot be stated is NaN (blocking.hpp), never 0; only in valid bins.
      if (error && f.valid[e / ncomp] && std::isnan(d.values[e])) continue;
      ASSERT_TRUE(std::isfinite(d.values[e])) << d.name << " element " << e;
      if (error && f.valid[e / ncomp] && d.name.find("_stderr") != std::string::npos) {
        ASSERT_GT(d.values[e], 0.0) << d.name << " element " << e << ": a stated error of 0";
      }
      const bool kept = d.name.find("fraction") != std::string::npos;
      if (!f.valid[e / ncomp] && !kept) {
        ASSERT_EQ(d.values[e], 0.0) << d.name << " in an invalid bin";
      }
    }
  }
  for (std::uint8_t v : f.valid) {
    ASSERT_LE(v, 1);
    n_valid += v;
  }
  EXPECT_GT(n_valid, 0);
  EXPECT_LT(n_valid, static_cast<int>(nr * nz)) << "the top bins are empty";
  // 12 samples: too few independent samples for any error to be stated; NaN, not a small one.
  for (std::size_t bin = 0; bin < f.valid.size(); ++bin) {
    if (!f.valid[bin]) continue;
    EXPECT_TRUE(std::isnan(field(f, "p_stderr").values[bin])) << "bin " << bin;
  }
  auto string_attr = [&](const std::string& name) {
    for (const auto& [n, v] : f.string_attrs)
      if (n == name) return v;
    return std::string("(missing)");
  };
  auto int_attr = [&](const std::string& name) {
    for (const auto& [n, v] : f.integer_attrs)
      if (n == name) return v;
    return std::int64_t{-1};
  };
  auto number_attr = [&](const std::string& name) {
    for (const auto& [n, v] : f.number_attrs)
      if (n == name) return v;
    return std::nan("");
  };
  EXPECT_EQ(string_attr("scene"), scene);
  EXPECT_EQ(string_attr("sbdem_version"), "test");
  EXPECT_EQ(int_attr("n_samples"), 12);
  EXPECT_EQ(int_attr("n_blocks"), 12);  // blocks of one sample until kMaxBlocks
  EXPECT_EQ(int_attr("block_samples"), 1);
  ASSERT_EQ(f.surface_r.size(), static_cast<std::size_t>(g.nr * kSurfaceBinsPerBin));
  ASSERT_EQ(f.surface_r_edges.size(), f.surface_r.size() + 1);
  for (const char* n :
       {"angular_velocity", "angular_velocity_stderr", "angular_velocity_neff", "mass", "valid"}) {
    bool found = false;
    for (const FieldDataset& d : f.surface) found = found || d.name == n;
    EXPECT_TRUE(found) << "/surface/" << n;
  }
  EXPECT_EQ(number_attr("T_k_s"), 1.5);
  EXPECT_NEAR(number_attr("window_end_s") - number_attr("window_start_s"),
              11 * 20 * sim.config().dt_s, 1e-12);
  std::printf("fields.h5: %zu datasets, %d of %zu bins valid\n", f.fields.size() + 1, n_valid,
              nr * nz);
}

TEST(Averaging, RestoreChecksTheGridAndKeepsTheTop) {
  ToroidalAverager a(grid_config(0.02, 0.05, 0.02, 0.01, 0.01, 90.0));
  ToroidalAverager finer(grid_config(0.02, 0.05, 0.02, 0.005, 0.01, 90.0));
  EXPECT_THROW(finer.restore(a.checkpoint_arrays(MPI_COMM_WORLD), MPI_COMM_WORLD),
               std::runtime_error);
  EXPECT_THROW(a.restore({}, MPI_COMM_WORLD), std::runtime_error);
  ToroidalAverager taller(grid_config(0.02, 0.05, 0.031, 0.01, 0.01, 90.0));
  ASSERT_EQ(taller.grid().nz, 3);
  EXPECT_NO_THROW(taller.restore(a.checkpoint_arrays(MPI_COMM_WORLD), MPI_COMM_WORLD));
  EXPECT_EQ(taller.grid().nz, 2);  // the checkpoint's top: 0.02 m
  EXPECT_EQ(taller.grid().z_max_m, 0.02);
}

TEST(Averaging, NoSamplesGiveZerosNotNaN) {
  ToroidalAverager a(grid_config(0.02, 0.05, 0.02, 0.01, 0.01, 90.0));
  const FieldsFile f = a.fields(MPI_COMM_WORLD, {}, {});
  for (const FieldDataset& d : f.fields)
    for (double x : d.values) ASSERT_EQ(x, 0.0) << d.name;
  for (std::uint8_t v : f.valid) EXPECT_EQ(v, 0);
}

// The band centre of the progress line and run.json: the mid-height row of the valid region,
// its valid bin of largest gammadot (as tools/fields.py picks it), with the standard errors.
TEST(BandCentre, PicksLargestShearRateAtMidHeight) {
  FieldsFile f;
  f.r = {0.01, 0.02, 0.03, 0.04};
  f.r_edges = {0.005, 0.015, 0.025, 0.035, 0.045};
  f.z = {0.001, 0.003, 0.005, 0.007, 0.009};
  f.z_edges = {0.0, 0.002, 0.004, 0.006, 0.008, 0.010};
  const std::size_t nr = 4, nz = 5;
  // All rows valid: top edge 10 mm, mid-height 5 mm, row 2.
  f.valid.assign(nr * nz, 1);
  f.valid[3 * nz + 2] = 0;  // the bin of largest gammadot in row 2 is invalid: not taken
  auto field = [&](const std::string& name, auto value) {
    FieldDataset d{name, {nr, nz}, std::vector<double>(nr * nz), "1", ""};
    for (std::size_t i = 0; i < nr; ++i)
      for (std::size_t k = 0; k < nz; ++k) d.values[i * nz + k] = value(i, k);
    f.fields.push_back(d);
  };
  field("gammadot", [](std::size_t i, std::size_t k) { return i == 3 ? 9.0 : 1.0 + i + 0.1 * k; });
  field("mu", [](std::size_t i, std::size_t k) { return 0.1 * i + 0.01 * k; });
  field("mu_stderr", [](std::size_t i, std::size_t) { return 0.001 * i; });
  field("p", [](std::size_t, std::size_t k) { return 100.0 - 10.0 * k; });
  field("p_stderr", [](std::size_t, std::size_t) { return 2.0; });
  field("nu", [](std::size_t, std::size_t) { return 0.6; });
  field("nu_stderr", [](std::size_t, std::size_t) { return 0.004; });
  f.integer_attrs = {{"n_samples", 40}, {"n_blocks", 4}};
  const BandCentre b = band_centre(f);
  ASSERT_TRUE(b.found);
  EXPECT_EQ(b.r_m, 0.03);  // bin 2: gammadot 3.2, the largest valid one in row 2
  EXPECT_EQ(b.z_m, 0.005);
  EXPECT_DOUBLE_EQ(b.mu, 0.22);
  EXPECT_DOUBLE_EQ(b.mu_stderr, 0.002);
  EXPECT_DOUBLE_EQ(b.p_Pa, 80.0);
  EXPECT_DOUBLE_EQ(b.p_stderr_Pa, 2.0);
  EXPECT_DOUBLE_EQ(b.nu_stderr, 0.004);
  EXPECT_EQ(b.blocks, 4);
  f.valid.assign(nr * nz, 0);
  EXPECT_FALSE(band_centre(f).found);
}

}  // namespace
