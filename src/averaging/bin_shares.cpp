// Sphere and segment shares of the toroidal bins (see the header for the method).
#include "sbdem/averaging/bin_shares.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numbers>

namespace sbdem {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kGaussPoints = 6;  // per lens piece; see the header for the accuracy
constexpr double kHuge = 1e300;

struct GaussRule {
  std::vector<double> x, w;                            // nodes and weights on [-1, 1]
  std::vector<double> sin_half_pi_x, w_cos_half_pi_x;  // sin(pi x / 2), w cos(pi x / 2)
};

// Gauss-Legendre nodes by Newton's iteration on P_n (Abramowitz-Stegun starting guesses).
GaussRule make_gauss_rule(int n) {
  GaussRule g;
  g.x.resize(static_cast<std::size_t>(n));
  g.w.resize(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    double x = std::cos(kPi * (i + 0.75) / (n + 0.5)), dp = 1.0;
    for (int it = 0; it < 100; ++it) {
      double p0 = 1.0, p1 = x;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
        p0 = p1, p1 = p2;
      }
      dp = n * (x * p1 - p0) / (x * x - 1.0);
      const double step = p1 / dp;
      x -= step;
      if (std::fabs(step) < 1e-16) break;
    }
    g.x[static_cast<std::size_t>(i)] = x;
    g.w[static_cast<std::size_t>(i)] = 2.0 / ((1.0 - x * x) * dp * dp);
  }
  for (std::size_t i = 0; i < g.x.size(); ++i) {
    g.sin_half_pi_x.push_back(std::sin(0.5 * kPi * g.x[i]));
    g.w_cos_half_pi_x.push_back(g.w[i] * std::cos(0.5 * kPi * g.x[i]));
  }
  return g;
}

const GaussRule& gauss_rule(int n) {
  static const GaussRule six = make_gauss_rule(kGaussPoints);
  if (n == kGaussPoints) return six;
  static std::map<int, GaussRule> others;
  auto it = others.find(n);
  if (it == others.end()) it = others.emplace(n, make_gauss_rule(n)).first;
  return it->second;
}

// arccos to 2e-8 (Abramowitz and Stegun 4.4.46), a few times cheaper than std::acos.
double acos_fast(double x) {
  const bool negative = x < 0.0;
  const double y = std::fabs(x);
  double p = -0.0012624911;
  p = p * y + 0.0066700901;
  p = p * y - 0.0170881256;
  p = p * y + 0.0308918810;
  p = p * y - 0.0501743046;
  p = p * y + 0.0889789874;
  p = p * y - 0.2145988016;
  p = p * y + 1.5707963050;
  const double r = std::sqrt(std::max(0.0, 1.0 - y)) * p;
  return negative ? kPi - r : r;
}

// m^2, area of the disk (radius rho, centre at distance d from the origin) inside the circle
// of radius r about the origin.
double lens_area(double rho, double d, double r) {
  if (rho <= 0.0 || r <= 0.0 || d >= rho + r) return 0.0;
  if (d <= std::fabs(r - rho)) return kPi * std::min(rho, r) * std::min(rho, r);
  const double c1 = std::clamp((d * d + rho * rho - r * r) / (2.0 * d * rho), -1.0, 1.0);
  const double c2 = std::clamp((d * d + r * r - rho * rho) / (2.0 * d * r), -1.0, 1.0);
  const double k = (-d + rho + r) * (d + rho - r) * (d - rho + r) * (d + rho + r);
  return rho * rho * acos_fast(c1) + r * r * acos_fast(c2) - 0.5 * std::sqrt(std::max(0.0, k));
}

// Insertion sort of a few values (the cut lists hold at most a few dozen).
void sort_small(double* v, std::size_t n) {
  for (std::size_t i = 1; i < n; ++i)
    for (std::size_t j = i; j > 0 && v[j] < v[j - 1]; --j) std::swap(v[j], v[j - 1]);
}

// m^3, sphere volume (radius a, centre at z = 0) below z = u.
double cap_below(double a, double u) {
  const double h = std::clamp(u + a, 0.0, 2.0 * a);
  return kPi * h * h * (3.0 * a - h) / 3.0;
}

// Integral of the lens area over heights [u0, u1] (one lens piece), Gauss after z = u_m + h sin.
double lens_piece(double R, double a, double r_b, double u0, double u1, const GaussRule& rule) {
  const double um = 0.5 * (u0 + u1), h = 0.5 * (u1 - u0);
  double sum = 0.0;
  for (std::size_t q = 0; q < rule.x.size(); ++q) {
    const double u = um + h * rule.sin_half_pi_x[q];
    const double rho = std::sqrt(std::max(0.0, a * a - u * u));
    sum += rule.w_cos_half_pi_x[q] * lens_area(rho, R, r_b);
  }
  return 0.5 * kPi * h * sum;
}

}  // namespace

double sphere_volume_below(double R, double a, double r_b, double u_e, int gauss_points) {
  const double hi = std::min(u_e, a);
  if (hi <= -a || r_b <= 0.0) return 0.0;
  if (r_b >= R + a) return cap_below(a, hi);
  if (r_b <= R - a) return 0.0;
  // Heights where the slice disk touches the circle r = r_b (from inside or around it).
  std::array<double, 6> cuts{};
  std::size_t n = 0;
  cuts[n++] = -a;
  for (double c : {std::fabs(r_b - R), R + r_b}) {
    if (c >= a) continue;
    const double w = std::sqrt(a * a - c * c);
    if (-w > -a && -w < hi) cuts[n++] = -w;
    if (w > -a && w < hi) cuts[n++] = w;
  }
  cuts[n++] = hi;
  sort_small(cuts.data(), n);
  const GaussRule& rule = gauss_rule(gauss_points);
  double volume = 0.0;
  for (std::size_t s = 0; s + 1 < n; ++s) {
    const double u0 = cuts[s], u1 = cuts[s + 1];
    if (!(u1 > u0)) continue;
    const double um = 0.5 * (u0 + u1), rho = std::sqrt(std::max(0.0, a * a - um * um));
    if (rho <= r_b - R) {  // slices wholly inside the circle
      volume += kPi * (a * a * (u1 - u0) - (u1 * u1 * u1 - u0 * u0 * u0) / 3.0);
    } else if (rho >= R + r_b) {  // slices enclosing the circle
      volume += kPi * r_b * r_b * (u1 - u0);
    } else if (rho > R - r_b) {  // lens
      volume += lens_piece(R, a, r_b, u0, u1, rule);
    }
  }
  return volume;
}

void sphere_shares(const ToroidalGrid& g, Vec3 x, double a, std::vector<BinShare>& out) {
  out.clear();
  const double R = std::sqrt(x.x * x.x + x.y * x.y);
  auto r_index = [&](double r) {
    return std::clamp(static_cast<int>(std::floor((r - g.r_min_m) / g.dr())), 0, g.nr - 1);
  };
  auto z_index = [&](double z) {
    return std::clamp(static_cast<int>(std::floor((z - g.z_min_m) / g.dz())), 0, g.nz - 1);
  };
  const int i0 = r_index(R - a), i1 = r_index(R + a), k0 = z_index(x.z - a), k1 = z_index(x.z + a);
  const double volume = 4.0 / 3.0 * kPi * a * a * a;
  // Cut values: cut 0 is -infinity, cut n is +infinity, the edges between bins in between.
  auto r_cut = [&](int c) { return c == 0 ? -kHuge : (i0 + c > i1 ? kHuge : g.r_edge(i0 + c)); };
  auto z_cut = [&](int c) {
    return c == 0 ? -kHuge : (k0 + c > k1 ? kHuge : g.z_edge(k0 + c) - x.z);
  };
  const int nr = i1 - i0 + 1, nz = k1 - k0 + 1;
  if (nr == 1) {  // horizontal cuts only: caps
    double below = 0.0;
    for (int c = 1; c <= nz; ++c) {
      const double next = c == nz ? volume : cap_below(a, z_cut(c));
      if (next > below) out.push_back({i0 * g.nz + k0 + c - 1, (next - below) / volume});
      below = next;
    }
    return;
  }
  // G at every (r cut, z cut), then each bin by inclusion-exclusion.
  std::array<double, 64> table{};
  std::vector<double> big;
  double* G = table.data();
  const auto cells = static_cast<std::size_t>((nr + 1) * (nz + 1));
  if (cells > table.size()) big.assign(cells, 0.0), G = big.data();
  for (int cr = 0; cr <= nr; ++cr)
    for (int cz = 0; cz <= nz; ++cz) {
      double v = 0.0;
      if (cr > 0 && cz > 0) {
        const double rb = r_cut(cr), ze = z_cut(cz);
        v = rb >= kHuge ? cap_below(a, ze) : sphere_volume_below(R, a, rb, ze, kGaussPoints);
      }
      G[cr * (nz + 1) + cz] = v;
    }
  for (int cr = 0; cr < nr; ++cr)
    for (int cz = 0; cz < nz; ++cz) {
      const double v = G[(cr + 1) * (nz + 1) + cz + 1] - G[cr * (nz + 1) + cz + 1] -
                       G[(cr + 1) * (nz + 1) + cz] + G[cr * (nz + 1) + cz];
      if (v > 0.0) out.push_back({(i0 + cr) * g.nz + k0 + cz, v / volume});
    }
}

void segment_shares(const ToroidalGrid& g, Vec3 x0, Vec3 x1, std::vector<SegmentShare>& out) {
  out.clear();
  const Vec3 d = x1 - x0;
  std::array<double, 32> t{};
  std::size_t n = 0;
  t[n++] = 0.0;
  auto add = [&](double s) {
    if (s > 0.0 && s < 1.0 && n + 1 < t.size()) t[n++] = s;
  };
  // Vertical edges: z0 + s dz = z_e.
  if (d.z != 0.0)
    for (int k = 1; k < g.nz; ++k) add((g.z_edge(k) - x0.z) / d.z);
  // Radial edges: |h0 + s dh|^2 = r_e^2, A s^2 + 2 B s + C = 0.
  const double A = d.x * d.x + d.y * d.y, B = x0.x * d.x + x0.y * d.y;
  const double r2_0 = x0.x * x0.x + x0.y * x0.y, r2_1 = x1.x * x1.x + x1.y * x1.y;
  if (A > 0.0) {
    const double s_min = std::clamp(-B / A, 0.0, 1.0);
    const double r2_min = r2_0 + s_min * (2.0 * B + s_min * A);
    const double r_lo = std::sqrt(std::max(0.0, r2_min)), r_hi = std::sqrt(std::max(r2_0, r2_1));
    for (int i = 1; i < g.nr; ++i) {
      const double re = g.r_edge(i);
      if (re < r_lo || re > r_hi) continue;
      const double disc = B * B - A * (r2_0 - re * re);
      if (disc < 0.0) continue;
      const double root = std::sqrt(disc);
      add((-B - root) / A);
      add((-B + root) / A);
    }
  }
  t[n++] = 1.0;
  sort_small(t.data(), n);
  for (std::size_t s = 0; s + 1 < n; ++s) {
    const double w = t[s + 1] - t[s];
    if (!(w > 0.0)) continue;
    const Vec3 mid = x0 + (0.5 * (t[s] + t[s + 1])) * d;
    const int bin = g.bin_of(mid, true);
    if (!out.empty() && out.back().bin == bin) {
      out.back().weight += w;  // a cut that does not change the bin (a grazing root)
      continue;
    }
    out.push_back({bin, w, mid});
  }
}

}  // namespace sbdem
