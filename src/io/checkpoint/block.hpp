// What one rank writes into a checkpoint: its block of particle rows and of spring keys.
// Every owned particle (its whole serialised state), every pair spring (by lower id) and
// every wall spring (by id) is sent to the rank whose block of ids holds it (domain/'s
// id-block routing, one exchange each); each rank places its particles by id and checks its
// block is complete, sorts its springs and drops repeated keys (checking they carry the same
// bits). Problems are collected in LocalBlock::error and agreed over the ranks before HDF5 is
// touched. No MPI call of its own: the routing and the agreement are domain/'s.
#pragma once
#include <mpi.h>

#include <cstdint>
#include <string>
#include <vector>

#include "layout.hpp"
#include "sbdem/domain/id_blocks.hpp"

namespace sbdem::checkpoint_io {

struct PairRec {  // one pair spring on the wire (zero-initialised, so padding is defined)
  std::int64_t lo = 0, hi = 0;
  std::int64_t image = 0;
  Vec3 spring;
  Vec3 rolling;  // rad (zero without rolling)
};
struct WallRec {
  std::int64_t wall = 0, id = 0;
  Vec3 spring;
  Vec3 rolling;
};

struct LocalBlock {
  IdBlocks blocks;
  std::int64_t first = 0, count = 0;  // particle rows [first, first + count)
  ParticleStore particles;            // the rows, in id order
  std::vector<PairRec> pairs;         // sorted, unique; global rows from pair_first
  std::int64_t pair_first = 0, pair_total = 0;
  std::vector<std::vector<WallRec>> walls;  // per wall, sorted by id, unique
  std::vector<std::int64_t> wall_first, wall_total;
  bool rolling = false;  // the springs carry rolling angles (ContactHistory::rolling)
  std::string error;     // this rank's complaint, agreed over ranks before writing
};

// Collective: this rank's block of n_total particles and n_walls walls' springs.
LocalBlock gather_block(const ParticleStore& ps, std::int64_t n_total,
                        const ContactHistory& springs, std::size_t n_walls, MPI_Comm comm);
// The block's springs column by column, as the datasets store them.
SpringColumns columns_of(const LocalBlock& b);
// Collective: throws on every rank the message of the lowest rank that has one.
void agree_on_error(const std::string& error, const std::string& path, MPI_Comm comm);
// Collective: named arrays as rank 0 has them, on every rank (names and sizes; the values on
// rank 0, which writes them).
NamedArrays rank0_arrays(const NamedArrays& mine, MPI_Comm comm);

}  // namespace sbdem::checkpoint_io
