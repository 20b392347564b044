// How a sphere's volume and a branch segment are shared among toroidal bins (bin_shares.hpp).
//   * the slice integral G(r_b, z_e) with its 6-point rule against the same with 64 points
//     (convergence: below 1e-4 of the sphere volume over 2000 random cuts of spheres off the
//     axis, 5e-4 with the axis inside the sphere; a tight regression bound on the method) and
//     against an independent brute-force count on a 160^3 lattice of points inside the sphere
//     (physics of the definition: 2e-3, the lattice's own error);
//   * shares of a sphere add up to 1 (round-off), a sphere inside one bin has one share of 1,
//     a sphere cut only by a horizontal edge through its centre splits 1/2 : 1/2 exactly;
//   * a segment's pieces add up to 1, cross a radial edge where |x| = r_e and a vertical edge
//     where z = z_e (to round-off), and the pieces lie in the bins of their midpoints.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "sbdem/averaging/bin_shares.hpp"

namespace {

using namespace sbdem;

constexpr double kPi = std::numbers::pi;

double sphere_volume(double a) {
  return 4.0 / 3.0 * kPi * a * a * a;
}

TEST(BinShares, SliceIntegralConvergesWithSixPoints) {
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double a = 1e-3;
  double worst = 0.0, worst_axis = 0.0, sum = 0.0;
  for (int t = 0; t < 2000; ++t) {
    const double R = a * (0.2 + 20.0 * u(rng)), rb = R + a * (2.4 * u(rng) - 1.2);
    const double ze = a * (2.4 * u(rng) - 1.2);
    const double coarse = sphere_volume_below(R, a, rb, ze, 6);
    const double fine = sphere_volume_below(R, a, rb, ze, 64);
    const double err = std::fabs(coarse - fine) / sphere_volume(a);
    (R > a ? worst : worst_axis) = std::max(R > a ? worst : worst_axis, err);
    sum += err;
  }
  std::printf(
      "6 against 64 Gauss points: worst %.2e (%.2e with the axis inside the sphere), "
      "mean %.2e of the sphere volume\n",
      worst, worst_axis, sum / 2000);
  EXPECT_LT(worst, 1e-4);       // spheres off the axis: every split-bottom grid
  EXPECT_LT(worst_axis, 5e-4);  // the axis inside the sphere: only particles scenes
}

TEST(BinShares, SliceIntegralMatchesABruteForceCount) {
  const double a = 1e-3;
  const int n = 160;
  struct Case {
    double R, rb, ze;
  };
  for (const Case c : {Case{5e-3, 5.3e-3, 0.4e-3}, Case{2e-3, 1.5e-3, -0.3e-3},
                       Case{0.6e-3, 0.9e-3, 2e-3}, Case{12e-3, 11.2e-3, 0.0}}) {
    double inside = 0.0;
    const double h = 2.0 * a / n;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        for (int k = 0; k < n; ++k) {
          const double x = -a + (i + 0.5) * h, y = -a + (j + 0.5) * h, z = -a + (k + 0.5) * h;
          if (x * x + y * y + z * z >= a * a) continue;
          if (z < c.ze && std::hypot(c.R + x, y) < c.rb) inside += h * h * h;
        }
    const double got = sphere_volume_below(c.R, a, c.rb, c.ze, 6);
    std::printf("R %.1f mm, r_b %.1f mm, z_e %+.1f mm: %.6e vs lattice %.6e m^3\n", 1e3 * c.R,
                1e3 * c.rb, 1e3 * c.ze, got, inside);
    EXPECT_NEAR(got, inside, 2e-3 * sphere_volume(a));
  }
}

ToroidalGrid grid() {
  return ToroidalGrid::from_spacing(0.010, 0.030, 0.0, 0.012, 0.004, 0.003, kPi / 2.0);
}

TEST(BinShares, SphereSharesAddUpAndAreExactWhereClosedForm) {
  const ToroidalGrid g = grid();
  std::vector<BinShare> s;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int t = 0; t < 500; ++t) {
    const double r = 0.009 + 0.022 * u(rng), th = 0.5 * kPi * u(rng), z = -0.001 + 0.014 * u(rng);
    sphere_shares(g, {r * std::cos(th), r * std::sin(th), z}, 0.5e-3 + 1.5e-3 * u(rng), s);
    double total = 0.0;
    for (const BinShare& b : s) {
      ASSERT_GE(b.bin, 0);
      ASSERT_LT(b.bin, g.n_bins());
      ASSERT_GT(b.weight, 0.0);
      total += b.weight;
    }
    EXPECT_NEAR(total, 1.0, 1e-12);
  }
  // Inside one bin: r in [14, 18) mm, z in [3, 6) mm.
  sphere_shares(g, {0.016, 0.0, 0.0045}, 1e-3, s);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0].bin, 1 * g.nz + 1);
  EXPECT_EQ(s[0].weight, 1.0);
  // Cut by the edge z = 6 mm through its centre only.
  sphere_shares(g, {0.0, 0.016, 0.006}, 1e-3, s);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_NEAR(s[0].weight, 0.5, 1e-15);
  EXPECT_NEAR(s[1].weight, 0.5, 1e-15);
  // Cut by the radial edge r = 18 mm through its centre: the edge curves around the axis, so
  // the inner part is less than half, by 3 a / (32 R) to leading order in a / R.
  sphere_shares(g, {0.018, 0.0, 0.0045}, 1e-3, s);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_LT(s[0].weight, 0.5);
  EXPECT_NEAR(s[0].weight, 0.5 - 3.0 / 32.0 * 1e-3 / 0.018, 3e-4);
}

TEST(BinShares, SegmentPiecesCrossTheEdgesWhereTheyAre) {
  const ToroidalGrid g = grid();
  std::vector<SegmentShare> s;
  // Along the x axis from r = 17 to 19 mm at z = 2 mm: crosses r = 18 mm at the middle.
  segment_shares(g, {0.017, 0.0, 0.002}, {0.019, 0.0, 0.002}, s);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_NEAR(s[0].weight, 0.5, 1e-12);
  EXPECT_EQ(s[0].bin, 1 * g.nz + 0);
  EXPECT_EQ(s[1].bin, 2 * g.nz + 0);
  // Oblique: crosses z = 3 mm and z = 6 mm and the radial edge r = 14 mm.
  const Vec3 a{0.013, 0.002, 0.002}, b{0.015, 0.004, 0.0065};
  segment_shares(g, a, b, s);
  double total = 0.0;
  for (const SegmentShare& p : s) {
    total += p.weight;
    EXPECT_EQ(g.bin_of(p.midpoint_m, true), p.bin);
  }
  EXPECT_NEAR(total, 1.0, 1e-15);
  ASSERT_EQ(s.size(), 4u);
  auto at = [&](double t) { return a + t * (b - a); };
  double t = s[0].weight;
  for (std::size_t q = 1; q < s.size(); ++q) {
    const Vec3 x = at(t);
    const bool on_z_edge = std::fabs(x.z - 0.003) < 1e-12 || std::fabs(x.z - 0.006) < 1e-12;
    const bool on_r_edge = std::fabs(std::hypot(x.x, x.y) - 0.014) < 1e-12;
    EXPECT_TRUE(on_z_edge || on_r_edge) << "cut " << q << " at t = " << t;
    t += s[q].weight;
  }
}

}  // namespace
