// Toroidal averages (SPEC section 4): per (r, z) bin of the wedge, sums over samples of the
// particle and contact quantities, reduced once and turned into the fields of fields.h5.
//
// What a sample adds, from the owned particles of this rank (each particle and each of its
// contacts is seen by exactly one rank, so the ranks' sums add up to the whole):
//   * free particles only are material; glued (fixed, rotating) particles are wall and add
//     nothing of their own, but a free particle's contact with one counts like any contact;
//   * binning "volume" (the default): a particle's count, volume, mass, momentum, m v v, m
//     v_theta / r, contacts, fabric V_p sum_c n_c n_c and stress moment sum_c -l F (l from
//     the particle's centre to the contact point x_p - (a - delta/2) n, F the force on the
//     particle) are shared among the bins by the part of its sphere inside each
//     (bin_shares.hpp). Binning "branch": the same, but each contact's -l F shared along its
//     branch segment instead. Both keep the integrals exact (the sum over bins of V sigma is
//     sum -l F). Binning "centre": everything of a particle in the bin of its centre and each
//     -l F in the bin of its contact point (clamped into the grid), the plain estimator;
//   * vectors and tensors are expressed in the cylindrical basis at the particle centre
//     (velocities, fabric, the stress moment) or at the middle of each piece of a branch;
//   * a contact is a listed pair or wall contact with overlap > 0 (the kernel's criterion).
// Collective per sample (one MPI_Reduce, one MPI_Allreduce): each bin's mass and momentum, so
// that the kinetic stress is taken about that sample's bin mean over all ranks, and the free
// surface (material_volume.hpp), so that each bin's material fraction (open to free
// particles and below the surface) normalises its densities, and the surface layer (free
// particles within kSurfaceDepthDiameters mean diameters of the surface over them) adds to
// the surface profile of angular velocity. Rank 0 books the terms that come from the reduced
// sums (the ranks' sums are added together later).
// Sums are kept per block of block_samples() samples (1 until more than kMaxBlocks blocks
// would be kept, then neighbouring blocks merge and the length doubles); the fields come from
// all samples, and each field's standard error from blocking with the level chosen from the
// data (blocking.hpp), with its effective number of independent samples NAME_neff.
// With error_subsectors = K >= 4 the particle and contact sums (and each sample's mean flow)
// are also kept per azimuthal sub-sector over the whole window (a particle and all it books in
// the sub-sector of its centre); the jackknife over them is the spatial error
// (subsectors.hpp), and NAME_stderr is the larger of the two where both are stated.
#pragma once
#include <mpi.h>

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "sbdem/averaging/band_centre.hpp"
#include "sbdem/averaging/bin_shares.hpp"
#include "sbdem/averaging/material_volume.hpp"
#include "sbdem/averaging/toroidal_fields.hpp"
#include "sbdem/averaging/toroidal_grid.hpp"
#include "sbdem/engine/simulation.hpp"
#include "sbdem/io/fields_h5.hpp"

namespace sbdem {

enum class Binning { volume = 0, centre = 1, branch = 2 };

inline constexpr std::size_t kMaxBlocks = 1024;        // blocks kept before two merge into one
inline constexpr double kSurfaceDepthDiameters = 1.5;  // surface layer: centres this deep
inline constexpr int kSurfaceBinsPerBin = 4;           // surface profile: dr / 4 wide bins

struct AveragerConfig {
  double r_inner_m = 0.0, r_outer_m = 0.0;  // radial extent of the grid
  double z_top_m = 0.0;                     // the grid covers 0 <= z < z_top
  double dr_m = 0.0, dz_m = 0.0;            // bin sizes asked for (rounded to tile the extent)
  double sector_degrees = 90.0;             // wedge angle Theta
  double diameter_mean_m = 0.0;             // d (I, p*, T_p)
  double density_kg_m3 = 0.0;               // particle material density rho (I, T_p)
  double stiffness_N_m = 0.0;               // k_n (p*)
  double min_particles = 1.0;               // valid bins: mean particle count at least this
  double min_bulk_fraction = 0.9;           // valid bins: bulk fraction at least this
  double gravity_z_m_s2 = 0.0;  // g along -z (valid bins carry a tenth of their weight; 0: off)
  double wall_margin_m = 0.0;   // the layered zone next to walls and surface (0: one mean d)
  bool free_surface = true;     // find the free surface (off: every bin counts as below it)
  Binning binning = Binning::volume;
  double ray_spacing_m = 0.0;   // material-volume rays (0: a quarter of d, at most dr/4, dz/4)
  double probe_radius_m = 0.0;  // ball that finds the space open to free particles (0: d/2)
  int error_subsectors = 0;     // sub-sectors of the spatial error (subsectors.hpp; 0, 1: off)
};

// The samples the averages of a checkpoint's arrays (ToroidalAverager::checkpoint_arrays)
// hold: 0 when there are none or the arrays hold no averages.
std::int64_t samples_averaged(
    const std::vector<std::pair<std::string, std::vector<double>>>& extra);

class ToroidalAverager {
 public:
  using Arrays = std::vector<std::pair<std::string, std::vector<double>>>;

  // Throws std::invalid_argument naming the bad setting.
  explicit ToroidalAverager(const AveragerConfig& cfg);

  // Collective: the glued shells of the current state (MaterialVolume::set_walls). Call once
  // before the first sample (a restore brings them back instead).
  void set_walls(const Simulation& sim, MPI_Comm comm,
                 const std::function<bool()>& stop_requested = {});
  // Collective: adds one snapshot of the simulation's current state. Every rank must call it
  // at the same steps.
  void sample(const Simulation& sim, MPI_Comm comm);

  // Collective over comm: one MPI_Reduce of all sums to rank 0, which derives the fields.
  // Rank 0 gets the complete file contents, the other ranks an empty FieldsFile.
  FieldsFile fields(MPI_Comm comm,
                    const std::vector<std::pair<std::string, std::string>>& string_attrs,
                    const std::vector<std::pair<std::string, double>>& number_attrs) const;
  // Collective: fields(), then rank 0 writes path (through path.tmp and a rename); returns the
  // number of valid bins. A failure on rank 0 throws RunFailure on every rank (its status is
  // broadcast).
  std::int64_t write(const std::string& path, MPI_Comm comm,
                     const std::vector<std::pair<std::string, std::string>>& string_attrs,
                     const std::vector<std::pair<std::string, double>>& number_attrs) const;
  // Collective and cheap (a reduction of the totals, a broadcast, a reduction of one bin's
  // blocks): the band centre of the fields so far with the errors of its mu, p and nu, on
  // rank 0 (empty elsewhere). For the progress line and run.json.
  BandCentre band_centre(MPI_Comm comm) const;

  // Collective (one MPI_Allreduce): the accumulators summed over the ranks, identical on
  // every rank, for a checkpoint.
  Arrays checkpoint_arrays(MPI_Comm comm) const;
  // Every rank passes the same arrays (as read from the checkpoint); rank 0 of comm takes the
  // sums, the others start from zero, so later samples continue the same totals. The grid's
  // top (z_top) is taken from the checkpoint, so a restart may construct the averager with any
  // z_top; everything else must give the same bins. Throws std::runtime_error if the arrays
  // are missing or were made with another grid (dr, dz, radii, sector) or binning, or, when
  // they hold samples, lack a raw sum (naming it). Reads the named arrays of
  // toroidal_checkpoint.cpp and the positional ones of format 3. Returns false when the
  // checkpoint's averages had no sample yet and are of an earlier format or lack a sum: the
  // grid's top is taken, nothing else, and the caller sets the walls (set_walls).
  bool restore(const Arrays& arrays, MPI_Comm comm);
  // A note for fields.h5 (attribute "window") on how the window began, e.g. that a restart
  // discarded the checkpoint's averages and started this window (--new-window).
  void set_window_note(const std::string& note) { window_note_ = note; }

  const ToroidalGrid& grid() const { return grid_; }
  std::int64_t samples() const { return n_samples_; }
  std::int64_t block_samples() const { return block_length_; }
  int error_subsectors() const { return n_sectors_; }

 private:
  std::size_t block_size() const;
  double* open_block();
  void merge_blocks();
  template <Binning B>
  void add_sums(const Simulation& sim, double* block, double* per_sample);
  template <Binning B>
  void add_particles(const Simulation& sim, double* block, double* per_sample);
  template <Binning B>
  void add_pair_contacts(const Simulation& sim, double* block);
  template <Binning B>
  void add_wall_contacts(const Simulation& sim, double* block);
  template <Binning B>
  void add_contact(Vec3 x, double branch, Vec3 n, Vec3 f, std::size_t k, double* block);
  void add_particle_tensors(const Simulation& sim, double* block);
  void add_collective_terms(const Simulation& sim, double* block, std::vector<double>& per_sample,
                            MPI_Comm comm);
  FieldsFile assemble(const double* global_blocks, const std::vector<double>& block_counts,
                      bool with_errors, const double* sectors = nullptr) const;
  void add_bin_errors(std::vector<double>& bin_block_sums, int bin, BandCentre& bc) const;
  void add_attributes(FieldsFile& f) const;
  FieldConstants constants() const;
  void restore_subsectors(const Arrays& arrays, double samples, int rank);
  double* sector_record(Vec3 x);  // the sub-sector sums of the sub-sector of x (null: off)
  double* sector_sample(Vec3 x);  // its per-sample sums (mass, momentum)

  AveragerConfig cfg_;
  ToroidalGrid grid_;
  std::unique_ptr<MaterialVolume> material_;
  int n_surface_ = 0;                 // surface profile bins (radial)
  std::vector<double> blocks_;        // per block: bins x kSumFields, then surface bins
  std::vector<double> block_counts_;  // samples in each block
  std::int64_t block_length_ = 1;     // samples per complete block
  std::int64_t n_samples_ = 0;
  int n_sectors_ = 0;                        // sub-sectors of the spatial error (0: off)
  std::vector<double> sectors_;              // sub-sectors x bins x kSumFields, the whole window
  std::vector<double> sector_sample_;        // per sample: sub-sectors x bins x kSampleFields
  double t_first_s_ = 0.0, t_last_s_ = 0.0;  // simulated times of the first and last sample
  std::string window_note_;                  // how the window began ("" : with the run)
  // Per-sample scratch: each owned free particle's bin shares (CSR) and contact sums.
  std::vector<std::uint32_t> share_begin_;
  std::vector<BinShare> shares_;
  std::vector<double> particle_fabric_;    // per owned particle: sum n n (Cartesian, 9)
  std::vector<double> particle_stress_;    // per owned particle: sum -l F (volume binning)
  std::vector<double> particle_contacts_;  // per owned particle: contacts
  std::vector<BinShare> sphere_scratch_;
  std::vector<SegmentShare> segment_scratch_;
};

}  // namespace sbdem
