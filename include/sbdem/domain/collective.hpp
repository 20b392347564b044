// Agreement over the ranks, written once: every rank learns the same verdict, so every rank
// throws the same error or takes the same branch at the same point (a collective that only
// some ranks left would hang the others). Also the few collectives io/ needs for its file
// layouts (offsets of a distributed dataset, sums of checksums, rank 0's values everywhere),
// so that io/ itself makes no MPI call beyond handing the communicator to parallel HDF5.
#pragma once
#include <mpi.h>

#include <cstdint>
#include <exception>
#include <string>
#include <utility>
#include <vector>

#include "sbdem/core/exact_sum.hpp"

namespace sbdem {

int rank_of(MPI_Comm comm);
int size_of(MPI_Comm comm);

// A message and the rank it came from (rank -1: no rank had one).
struct RankMessage {
  int rank = -1;
  std::string text;
  bool empty() const { return rank < 0; }
};

// Collective: the message of the lowest rank whose own is not empty, on every rank.
RankMessage first_message(MPI_Comm comm, const std::string& mine);

// Collective: throws E(first message) on every rank when any rank has a message.
template <class E>
void agree_on_error(MPI_Comm comm, const std::string& mine) {
  const RankMessage m = first_message(comm, mine);
  if (!m.empty()) throw E(m.text);
}

// Collective: text as root has it, on every rank.
void broadcast(std::string& text, int root, MPI_Comm comm);

// Collective: runs f() on rank 0 only and throws E(its error's what()) on every rank when it
// threw (rank 0 alone writes a file, every rank learns whether it worked).
template <class E, class F>
void on_rank0(MPI_Comm comm, F&& f) {
  std::string error;
  if (rank_of(comm) == 0) {
    try {
      f();
    } catch (const std::exception& e) {
      error = e.what();
    }
  }
  broadcast(error, 0, comm);
  if (!error.empty()) throw E(error);
}

// Collective: the element-wise sums of v over the ranks, in place (unsigned: modulo 2^64).
void sum_in_place(MPI_Comm comm, std::vector<std::uint64_t>& v);
void sum_in_place(MPI_Comm comm, std::vector<double>& v);
// Collective: the exact sums over the ranks, in place: the same bits on any number of ranks.
void sum_in_place(MPI_Comm comm, std::vector<ExactSum>& v);
// Collective: where this rank's rows of a dataset distributed by rank order start, and how
// many rows all ranks hold: {sum of `mine` over the lower ranks, sum over all}.
std::pair<std::int64_t, std::int64_t> row_offsets(MPI_Comm comm, std::int64_t mine);
// Collective: rank 0's value on every rank.
std::uint64_t from_rank0(MPI_Comm comm, std::uint64_t value);

}  // namespace sbdem
