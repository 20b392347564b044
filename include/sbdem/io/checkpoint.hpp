// Checkpoints (checkpoint.h5) and prepared packings (prepared.h5): everything a run needs to
// continue bit for bit, in one HDF5 file of format version 1:
//   /@format = "sbdem checkpoint", /@format_version = 1, /@sbdem_version, /@checksum and
//   /@state_checksum (uint64; the second covers only particles, springs and run header)
//   /run                  attributes: phase, step, time_s, phase_start_step,
//                         drive_omega_rad_s, drive_start_time_s, friction (0/1),
//                         n_particles, n_walls, scene_file; dataset /run/scene (the scene text)
//   /particles/NAME       one dataset per field of SBDEM_PARTICLE_STATE_FIELDS, row n = the
//                         particle with global id n: (N) int64/float64/uint8 or (N, 3) float64
//   /springs/pairs/{lo, hi, image, spring}   (M) int64, (M) int64, (M) int8, (M, 3) float64:
//                         the union of every rank's pair springs, sorted by key, no repeats
//   /springs/walls/W/{id, spring}            (K_W) int64, (K_W, 3): wall W's springs by id
//   /springs/pairs/rolling, /springs/walls/W/rolling   (M, 3), (K_W, 3) float64: the rolling
//                         angles beside the springs, only from a run with rolling resistance
//                         (material.rolling_friction > 0; without, the layout is unchanged)
//   /protocol/NAME, /extra/NAME              (L) float64 named arrays: the run driver's
//                         protocol numbers, and the caller's (averaging accumulators)
// Writing is collective with parallel HDF5: each rank sends its owned particles (and its
// springs, by lower id) to the rank whose contiguous block of ids they fall in (rank r of P
// holds ids [N r / P, N (r+1) / P)), so every dataset is written as one hyperslab per rank.
// Named arrays are taken from rank 0. The file is written to PATH.tmp, synced, and renamed
// onto PATH: a crash at any moment (even SIGKILL mid-write) leaves the previous PATH intact.
// The checksum is FNV-1a 64 over the header values plus, per dataset, the sum (mod 2^64) of
// a mixed FNV-1a hash of each row with its index: it does not depend on how many ranks
// wrote the file, and the serial reader recomputes it. The state checksum leaves out the
// scene text, version and named arrays (global sums may differ in the last bit between rank
// counts), so two runs that reached bitwise the same state have the same state checksum. Reading
// validates the format and version, every dataset's presence and shape against N, ids, key order
// and the checksum; anything wrong throws std::runtime_error naming the file and what is wrong.
#pragma once
#include <mpi.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "sbdem/contact/history.hpp"
#include "sbdem/particles/particle_store.hpp"

namespace sbdem {

inline constexpr int kCheckpointFormatVersion = 1;

// Named float64 arrays stored beside the state (averaging accumulators, protocol numbers).
using NamedArrays = std::vector<std::pair<std::string, std::vector<double>>>;

// What a checkpoint says about the run besides particles and springs.
struct CheckpointInfo {
  std::string phase;                  // "settle" | "shear" | "run" | "prepared"
  std::int64_t step = 0;              // steps done since the start of the run
  double time_s = 0.0;                // s, simulated time
  std::int64_t phase_start_step = 0;  // step at which the current phase began
  double drive_omega_rad_s = 0.0;     // rad/s, rotation rate of the drive
  double drive_start_time_s = 0.0;    // s, time at which the drive angle was 0
  bool friction = false;              // tangential springs and sliding on
  std::string scene_text;             // the scene as run (TOML after overrides)
  std::string scene_file;             // the path it was read from
  std::string sbdem_version;          // set by the writer; read back from the file
};

struct CheckpointChecksums {
  std::uint64_t file = 0;   // /@checksum: everything in the file
  std::uint64_t state = 0;  // /@state_checksum: particles, springs and the run header without
                            // the scene text (equal for bitwise-equal states of two runs)
};

struct Checkpoint {
  std::string path;  // file it was read from
  CheckpointInfo info;
  ParticleStore particles;        // the full set, entry n = id n, all owned, no ghosts
  ContactHistory springs;         // the union over the writing ranks (sorted by key)
  NamedArrays protocol;           // the run driver's numbers
  NamedArrays extra;              // the caller's arrays, in the order written
  CheckpointChecksums checksums;  // as stored (and verified)
};

// Collective over comm. ps: this rank's owned particles [0, ps.n_owned) (ghosts ignored);
// springs: this rank's springs (a key held by two ranks must carry the same bits);
// n_total: N, the owned ids over all ranks must be 0..N-1 once each. protocol and extra are
// taken from rank 0. Throws std::runtime_error (on every rank) naming the file on failure;
// PATH is then untouched.
void write_checkpoint(const std::string& path, MPI_Comm comm, const CheckpointInfo& info,
                      const ParticleStore& ps, std::int64_t n_total, const ContactHistory& springs,
                      const NamedArrays& protocol, const NamedArrays& extra);

// Serial (any rank, any number of ranks at once). Validates everything (see above).
Checkpoint read_checkpoint(const std::string& path);

// The array called name, or nullptr.
const std::vector<double>* find_array(const NamedArrays& arrays, const std::string& name);

// The checksums of a checkpoint's content (as write_checkpoint stores them).
CheckpointChecksums checkpoint_checksums(const Checkpoint& c);

}  // namespace sbdem
