// Where the material of a toroidal bin is (SPEC section 4: "a bin's densities are normalised
// by the volume open to free particles ... bins cut by the free surface are normalised by the
// part below the surface").
//
// Both are found along rays on a fine grid of the wedge, spacing h (about half a mean radius):
//   * columns (r_j, theta_i) for vertical rays, r_j the centres of n_sub equal parts of each
//     radial bin, theta_i uniform over the wedge; heights z_l the centres of n_sub equal parts
//     of each vertical bin;
//   * the glued shells: every glued particle belongs to the nearest of the bottom, the inner
//     and the outer boundary of the grid; each of the three has an envelope, the farthest
//     reach of its glued spheres from the wall along the ray (bottom: the top of the glued
//     spheres over column (r_j, theta_i); inner and outer: the largest and smallest radius of
//     their spheres along the horizontal ray (theta_i, z_l)), closed by a probe ball (the
//     lower surface of a ball of radius probe_radius rolled over the envelope: a grey-scale
//     morphological closing). A point is open to free particles when it lies beyond all three
//     closed envelopes: the space a free sphere of the probe's size can reach is open; the
//     narrow valleys between glued spheres and the pockets under them are not. The glued
//     particles do not move against their walls, so this is found once, when averaging starts
//     (rotating shells are taken at that angle: a toroidal average does not see the rotation);
//   * the free surface of a sample: over each column, where the bottom of the probe ball stops
//     when lowered onto the free spheres (over a sphere's top, its top; gaps narrower than the
//     ball are bridged, as between the glued spheres).
// Per bin: open_fraction = the open part of its volume; per sample, the part both open and
// below that sample's surface (the material fraction, the normaliser of the densities), the
// part below the surface alone, and the bulk part: material at least margin_m away from the
// closed glued envelopes and from the surface (the layered zone next to a wall or the surface
// left out: a bin that is bulk has the structure of the bulk). Volumes weigh each point by its
// radius (r dr dtheta dz). Envelopes are maxima (minima) over spheres, reduced over the ranks with
// MPI_MAX (MIN): the same on any decomposition, bit for bit.
#pragma once
#include <mpi.h>

#include <cstdint>
#include <functional>
#include <stdexcept>
#include <vector>

#include "sbdem/averaging/toroidal_grid.hpp"
#include "sbdem/particles/particle_store.hpp"

namespace sbdem {

// Thrown on every rank by set_walls when a stop was requested on any rank while it closed the
// shells (polled collectively every few thousand ray cells: every rank runs the same loops).
class WallsStopped : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class MaterialVolume {
 public:
  // Ray grid over g with spacing of about spacing_m (at least 2 parts per bin each way).
  MaterialVolume(const ToroidalGrid& g, double spacing_m, double margin_m);

  // Collective: the envelopes of the glued shells from every rank's owned glued particles
  // (wedge images across the seam included), closed by the probe ball, then the open part of
  // every column and bin.
  // stop_requested: this rank's stop flag (a signal), polled while the shells are closed.
  void set_walls(const ParticleStore& ps, double probe_radius_m, MPI_Comm comm,
                 const std::function<bool()>& stop_requested = {});
  // The envelopes as stored in a checkpoint (set_walls' result), and their restore.
  std::vector<double> wall_envelopes() const;
  void restore_walls(const std::vector<double>& envelopes);  // throws if of another size

  // Collective: the free surface of the current state (every rank gets it), as the probe
  // ball of radius probe_m finds it.
  void find_surface(const ParticleStore& ps, double probe_m, MPI_Comm comm);
  // m, height of the surface over the column of x (-1e300 where no free sphere is).
  double surface_height(Vec3 x) const;
  // Adds to each bin b: material[b * stride] += part of the bin open and below the surface,
  // below[b * stride] += part below the surface (of the last find_surface).
  void add_sample_fractions(double* material, double* below, double* bulk,
                            std::size_t stride) const;

  const std::vector<double>& open_fraction() const { return open_fraction_; }  // per bin

 private:
  std::size_t column(int j, int i) const { return static_cast<std::size_t>(j) * n_theta_ + i; }
  double column_r(int j) const;
  double column_theta(int i) const;
  double height(int l) const;
  void add_bottom_envelope(Vec3 x, double a, std::vector<double>& env, double offset) const;
  void add_cylinder_envelope(Vec3 x, double a, bool inner, std::vector<double>& env) const;
  template <class Visit>
  void for_each_image(Vec3 x, double a, Visit visit) const;
  void build_open_prefix();
  int heights_below(double top_m) const;
  void close_bottom(double probe_m, const std::function<void()>& poll);
  void close_cylinder(std::vector<double>& env, double sign, double wall_m, double probe_m,
                      const std::function<void()>& poll);

  ToroidalGrid grid_;
  double margin_m_ = 0.0;      // m, the layered zone at walls and surface left out of the bulk
  int sub_r_ = 2, sub_z_ = 2;  // ray parts per bin, radially and vertically
  int n_r_ = 0, n_z_ = 0, n_theta_ = 0;         // columns along r, heights, rays along theta
  std::vector<double> bottom_, inner_, outer_;  // m: envelopes (columns; theta x heights)
  std::vector<std::uint16_t> open_prefix_;      // per column, open heights below l, l = 0..n_z
  std::vector<std::uint16_t> bulk_prefix_;      // the same for open and margin_ beyond walls
  std::vector<double> open_fraction_;           // per bin
  std::vector<double> bin_weight_;              // per bin: sum of column radii x rays x heights
  std::vector<double> cos_theta_, sin_theta_;   // of each ray's angle
  std::vector<std::uint8_t> had_surface_;       // per column: reached at the last surface
  double surface_min_m_ = -1e300;               // lowest reached column of the last surface
  double radius_max_m_ = 0.0;                   // largest free radius (at the first surface)
  std::vector<double> surface_;                 // m, per column, of the last find_surface
                                                // (+1e300 until the first: all below it)
};

}  // namespace sbdem
