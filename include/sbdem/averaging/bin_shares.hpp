// How a sphere's volume and a contact's branch vector are shared among the toroidal (r, z)
// bins of a ToroidalGrid (SPEC section 4: "V_p, the part of particle p's volume that lies
// inside the bin"; "the part of each l F whose branch segment lies in the bin").
//
// Sphere (centre at cylindrical radius R and height z_c, radius a): with G(r_b, z_e) the
// volume of the sphere at r < r_b and z < z_e, the volume in the bin [r_i, r_i+1) x [z_k,
// z_k+1) is G(r_i+1, z_k+1) - G(r_i, z_k+1) - G(r_i+1, z_k) + G(r_i, z_k). G is an integral
// over horizontal slices: the slice at height z is a disk of radius rho = sqrt(a^2 - (z -
// z_c)^2) whose centre lies at distance R from the axis, and its area inside the circle r <
// r_b is the lens area of two circles (closed form). Between the heights where the disk
// touches the circle (rho = |r_b - R| or rho = R + r_b) the slice is either wholly inside,
// wholly outside or enclosing (closed-form integrals), or a lens, integrated by 6-point
// Gauss-Legendre after the substitution z = z_m + h sin(phi), which smooths the (dz)^(3/2)
// behaviour of the lens area at the touching heights: relative error below 1e-4 of the
// sphere volume (tests/test_bin_shares.cpp checks it against 64 points). A sphere inside one
// radial bin is cut by horizontal planes only: spherical caps, exact.
//
// Segment (a contact's branch from the particle centre to the contact point): the parameter
// values where it crosses a radial edge (a quadratic) or a vertical edge (linear) cut it into
// pieces; each piece goes to the bin of its midpoint with its length fraction.
//
// The grid's outermost bins are open-ended here (r below the first edge or above the last,
// z below the bottom or above the top): a particle overlapping a wall, or a wall contact's
// point behind it, is counted in the edge bin, so the shares of every sphere and every
// segment add up to 1 (to round-off).
#pragma once
#include <vector>

#include "sbdem/averaging/toroidal_grid.hpp"
#include "sbdem/core/vec3.hpp"

namespace sbdem {

struct BinShare {
  int bin;        // flat bin index of the grid
  double weight;  // fraction of the sphere's volume (or the segment's length) in that bin
};

// Piece of a segment: its bin, its length fraction and its midpoint (for the local basis).
struct SegmentShare {
  int bin;
  double weight;
  Vec3 midpoint_m;
};

// Volume fractions of the sphere (centre x, radius a) in the bins it touches (out is cleared
// first; weights > 0 only).
void sphere_shares(const ToroidalGrid& g, Vec3 x, double a, std::vector<BinShare>& out);

// Length fractions of the segment from x0 to x1 in the bins it crosses (out cleared first).
void segment_shares(const ToroidalGrid& g, Vec3 x0, Vec3 x1, std::vector<SegmentShare>& out);

// m^3, volume of the sphere (centre at cylindrical radius R_m, height 0, radius a_m) at
// r < r_b_m and z < z_e_m (z measured from the centre); the building block above.
double sphere_volume_below(double R_m, double a_m, double r_b_m, double z_e_m, int gauss_points);

}  // namespace sbdem
