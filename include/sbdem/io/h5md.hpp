// Particle snapshots in H5MD 1.1 (particles.h5) with an XDMF sidecar (particles.xdmf) for
// ParaView. The file's structure (groups, attributes, empty extendible datasets) is created by
// rank 0 alone, then every rank opens it with parallel HDF5 (MPI-IO driver); every snapshot
// appends one row block along the time axis of the time-dependent elements
//   /particles/all/{position, velocity, angular_velocity}/value  (T, N, 3) float64
//   /particles/all/species/value                                 (T, N)    int8
// with their step (T) int64 and time (T) float64: one pair of datasets, created under
// position/ and hard-linked into the other three, as H5MD allows. species is the motion
// class: 0 free, 1 glued static (or fixed), 2 glued rotating with the drive (it changes when
// the wall shells are glued). Constant per particle, and so written once, at the first
// snapshot of the file:
//   /particles/all/{radius, id}/value                            (1, N)    float64 / int64
// each a time-dependent element sampled once (its own step (1) and time (1)), which keeps the
// SPEC layout NAME/{value, step, time} while storing them once (they were 18 % of the file);
//   /particles/all/mass                                          (N)       float64, kg
// a time-independent H5MD element (a plain dataset). Row n is the particle with global id n.
// Each rank sorts its owned particles by id and sends them to the rank that writes their rows
// (rank r of P writes the contiguous rows [N r / P, N (r+1) / P)), so every collective write
// is one hyperslab per rank, however the ids are scattered over the ranks (a rank with no rows
// takes part with an empty selection).
// Units: /h5md/modules/units (version 1.0, system "SI") and a unit attribute on every value
// and time dataset with a dimension: "m", "m s-1", "rad s-1", "s", "kg". They are
// variable-length strings (h5py reads them as str; MDAnalysis 2.4 cannot read fixed-length
// ones). /parameters holds the caller's strings (the scene as run, the version, the command
// line) as scalar variable-length string datasets; /h5md/author@name is [output] author or
// $USER.
// Outside the H5MD tree, for XDMF readers, each snapshot T also gets one view per
// time-dependent element, /xdmf/NAME_T (N, 3) or (N), and the constant elements one view each,
// /xdmf/radius_0 and /xdmf/id_0: virtual datasets (HDF5 1.10) mapping a row of that element's
// value in the same file, no data copied (a few hundred bytes of metadata per view). The XDMF
// file refers to them (and to /particles/all/mass) with plain HDF DataItems, which ParaView's
// XDMF 2 and XDMF 3 readers both read.
// After each snapshot the file is flushed and rank 0 rewrites the whole XDMF file (through a
// temporary name and a rename), so both files are consistent after every snapshot.
// One series across restarts: a writer opened to append continues an existing file of this
// layout, first dropping its snapshots at and after the continued run's first step (those a
// crashed or stopped run wrote after its last checkpoint), so the file and the XDMF sidecar
// hold one time series; the continued run's parameters go to /parameters/continued_at_STEP.
// Any HDF5 failure becomes a std::runtime_error naming the file and the operation.
#pragma once
#include <mpi.h>

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "sbdem/core/vec3.hpp"
#include "sbdem/particles/particle_store.hpp"

namespace sbdem {

// What a writer records besides the snapshots, and whether it continues a file.
struct SnapshotFileOptions {
  std::string author;  // /h5md/author@name ("": $USER of rank 0)
  // /parameters/NAME: scalar variable-length string datasets (the scene as run, ...).
  std::vector<std::pair<std::string, std::string>> parameters;
  // >= 0: append to the existing file at path (snapshot_append_problem() must have said ""),
  // dropping its snapshots of this step and later; < 0: create (or truncate) the file.
  std::int64_t append_from_step = -1;
};

class ParticleSnapshotWriter {
 public:
  // Collective over comm. Creates (or truncates) the HDF5 file at path and, beside it, the
  // XDMF file xdmf_path_for(path). n_total is the number of particles N of the whole run
  // (ids are 0..N-1). author goes into /h5md/author@name (empty: $USER of rank 0).
  ParticleSnapshotWriter(const std::string& path, MPI_Comm comm, std::int64_t n_total,
                         const std::string& author = "");
  // Collective. The same with parameters, or appending to an existing file.
  ParticleSnapshotWriter(const std::string& path, MPI_Comm comm, std::int64_t n_total,
                         const SnapshotFileOptions& options);
  ~ParticleSnapshotWriter();  // close(), errors swallowed; collective, so before MPI_Finalize
  ParticleSnapshotWriter(const ParticleSnapshotWriter&) = delete;
  ParticleSnapshotWriter& operator=(const ParticleSnapshotWriter&) = delete;

  // Collective. Appends the owned particles [0, store.n_owned) as snapshot number
  // snapshots_written(). Throws on every rank, before writing anything, if the owned ids
  // over all ranks are not each of 0..N-1 exactly once (checked with one all-reduce: count,
  // range, duplicates on a rank, and sums of id and id^2 for an id owned by two ranks).
  void write(const ParticleStore& store, std::int64_t step, double time_s);
  // Collective, idempotent: closes the HDF5 file. The XDMF file is already complete.
  void close();

  std::int64_t snapshots_written() const;
  const std::string& path() const;
  const std::string& xdmf_path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// "DIR/particles.h5" -> "DIR/particles.xdmf" (a path not ending in .h5 gets .xdmf appended).
std::string xdmf_path_for(const std::string& h5_path);

// Serial (one rank): why the file at path cannot be continued by a writer of n_total
// particles ("" if it can: it exists, reads, has this writer's layout and N particles).
std::string snapshot_append_problem(const std::string& path, std::int64_t n_total);

// One snapshot read back, rows in global id order (row n is the particle with id n).
struct ParticleSnapshot {
  std::int64_t step = 0;  // integration step of the snapshot
  double time_s = 0.0;    // s, simulated time of the snapshot
  std::vector<std::int64_t> id;
  std::vector<Vec3> position;          // m
  std::vector<Vec3> velocity;          // m/s
  std::vector<Vec3> angular_velocity;  // rad/s
  std::vector<double> radius;          // m (the constant element, the file's one row)
  std::vector<std::int8_t> species;    // 0 free, 1 glued static / fixed, 2 glued rotating
  std::vector<double> mass;            // kg (time-independent)
};

// The /h5md metadata and the box description of a particles file.
struct H5mdInfo {
  std::array<int, 2> version{};  // H5MD version, {1, 1}
  std::string author;
  std::string creator;
  std::string creator_version;
  int box_dimension = 0;
  std::vector<std::string> box_boundary;
};

// Serial readers (any one rank; the file must not be open for writing). Each throws
// std::runtime_error naming the file and what is wrong (missing dataset, bad shape, index).
std::int64_t count_snapshots(const std::string& path);
std::int64_t count_particles(const std::string& path);
ParticleSnapshot read_snapshot(const std::string& path, std::int64_t snapshot_index);
H5mdInfo read_h5md_info(const std::string& path);

}  // namespace sbdem
