// Toroidal averages (SPEC section 4): per (r, z) bin of the wedge, sums over snapshots of the
// particle and contact quantities, reduced once and turned into the fields of fields.h5.
//
// What a sample adds, from the owned particles of this rank (each particle and each of its
// contacts is seen by exactly one rank, so the ranks' sums add up to the whole):
//   * free particles only are material; glued (fixed, rotating) particles are wall and add
//     nothing of their own, but a free particle's contact with one counts like any contact;
//   * a particle belongs to the bin of its centre (count, solid volume, mass, momentum, m v v
//     and its number of contacts; particles outside the grid are skipped);
//   * a contact belongs to the bin of its contact point x_p + l, l = -(a - delta/2) n, with n
//     the unit normal towards the particle (partner or wall): it adds -l F (F the force on
//     the particle) and V_p n_c n_c (n_c = l / |l|), each counted from the particle side, so a
//     pair of free particles adds both sides and a wall contact one. The contact point of a
//     wall contact lies delta/2 behind the wall, outside the grid at r_inner, r_outer and
//     z = 0: a contact of a particle inside the grid is put into the nearest bin (clamped);
//   * vectors and tensors are expressed in the cylindrical basis at the particle centre
//     (velocities) or at the contact point (l, F, n_c);
//   * a contact is a listed pair or wall contact with overlap > 0 (the kernel's criterion).
// Per sample and bin the mass and momentum are also kept, so the kinetic stress of every
// sample is taken about that sample's bin mean over all ranks (computed at write time).
// Sums are kept per block of block_samples samples; the fields come from all samples, their
// standard errors NAME_stderr = std(block values) / sqrt(n_blocks) from the complete blocks
// (bins where a block is invalid are left out of that bin's statistics; fewer than two
// blocks: 0). Memory: (34 per block + 4 per sample) doubles per bin.
#pragma once
#include <mpi.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "sbdem/app/simulation.hpp"
#include "sbdem/averaging/toroidal_fields.hpp"
#include "sbdem/averaging/toroidal_grid.hpp"
#include "sbdem/io/fields_h5.hpp"

namespace sbdem {

struct AveragerConfig {
  double r_inner_m = 0.0, r_outer_m = 0.0;  // radial extent of the grid
  double z_top_m = 0.0;                     // the grid covers 0 <= z < z_top
  double dr_m = 0.0, dz_m = 0.0;            // bin sizes asked for (rounded to tile the extent)
  double sector_degrees = 90.0;             // wedge angle Theta
  double diameter_mean_m = 0.0;             // d (I, p*, T_p)
  double density_kg_m3 = 0.0;               // particle material density rho (I, T_p)
  double stiffness_N_m = 0.0;               // k_n (p*)
  int block_samples = 10;                   // samples per block of the standard errors
  double min_particles = 1.0;               // valid bins: mean particle count at least this
};

class ToroidalAverager {
 public:
  using Arrays = std::vector<std::pair<std::string, std::vector<double>>>;

  // Throws std::invalid_argument naming the bad setting.
  explicit ToroidalAverager(const AveragerConfig& cfg);

  // Adds one snapshot of the simulation's current state (local work only, no communication).
  // Every rank must call it at the same steps.
  void sample(const Simulation& sim);

  // Collective over comm: one MPI_Reduce of all sums to rank 0, which derives the fields.
  // Rank 0 gets the complete file contents, the other ranks an empty FieldsFile.
  FieldsFile fields(MPI_Comm comm,
                    const std::vector<std::pair<std::string, std::string>>& string_attrs,
                    const std::vector<std::pair<std::string, double>>& number_attrs) const;
  // Collective: fields(), then rank 0 writes path (through path.tmp and a rename). A failure
  // on rank 0 throws std::runtime_error on every rank (its status is broadcast).
  void write(const std::string& path, MPI_Comm comm,
             const std::vector<std::pair<std::string, std::string>>& string_attrs,
             const std::vector<std::pair<std::string, double>>& number_attrs) const;

  // Collective (one MPI_Allreduce): the accumulators summed over the ranks, identical on
  // every rank, for a checkpoint.
  Arrays checkpoint_arrays(MPI_Comm comm) const;
  // Every rank passes the same arrays (as read from the checkpoint); rank 0 of comm takes the
  // sums, the others start from zero, so later samples continue the same totals. The grid's
  // top (z_top) is taken from the checkpoint, so a restart may construct the averager with any
  // z_top; everything else must give the same bins. Throws std::runtime_error if the arrays
  // are missing or were made with another grid (dr, dz, radii, sector) or block length.
  void restore(const Arrays& arrays, MPI_Comm comm);

  const ToroidalGrid& grid() const { return grid_; }
  std::int64_t samples() const { return n_samples_; }

 private:
  void add_particles(const Simulation& sim, double* block, double* per_sample) const;
  void add_pair_contacts(const Simulation& sim, double* block) const;
  void add_wall_contacts(const Simulation& sim, double* block) const;
  std::vector<double> state_array() const;
  FieldsFile assemble(const std::vector<double>& global_sums) const;
  void add_attributes(std::int64_t n_blocks, FieldsFile& f) const;

  AveragerConfig cfg_;
  ToroidalGrid grid_;
  std::vector<double> block_sums_;   // per block: n_bins x kSumFields
  std::vector<double> sample_sums_;  // per sample: n_bins x kSampleFields
  std::int64_t n_samples_ = 0;
  double t_first_s_ = 0.0, t_last_s_ = 0.0;  // simulated times of the first and last sample
};

}  // namespace sbdem
