// Global ids in blocks, one per rank, for writing files that store row n = particle id n:
// rank r of P holds the ids [N r / P, N (r+1) / P). Writers send each owned particle (or
// spring, by its lower id) to the rank whose block holds it, so every rank writes one
// contiguous hyperslab however the ids are scattered over the ranks (after migration they
// always are). Also the ownership check every such file (and every rebuild) relies on: the
// owned ids over all ranks are each of 0..N-1 exactly once.
#pragma once
#include <mpi.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

#include "sbdem/core/bytes.hpp"

namespace sbdem {

struct IdBlocks {
  std::int64_t n = 0;  // N, ids 0..N-1
  int ranks = 1;       // P
  std::int64_t first(int r) const { return n * r / ranks; }
  std::int64_t count(int r) const { return first(r + 1) - first(r); }
  int owner(std::int64_t id) const;  // the rank whose block holds id (0 <= id < N)
};

// Collective: sends record k (rec_bytes bytes each) to rank dest[k]; returns what this rank
// received, in order of source rank and, within one source, in its order.
Bytes send_records(MPI_Comm comm, const Bytes& records, std::size_t rec_bytes,
                   const std::vector<int>& dest);

// The same for trivially copyable records.
template <class Rec>
std::vector<Rec> send_records(MPI_Comm comm, const std::vector<Rec>& recs,
                              const std::vector<int>& dest) {
  static_assert(std::is_trivially_copyable_v<Rec>);
  Bytes bytes(recs.size() * sizeof(Rec));
  if (!recs.empty()) std::memcpy(bytes.data(), recs.data(), bytes.size());
  const Bytes got = send_records(comm, bytes, sizeof(Rec), dest);
  std::vector<Rec> out(got.size() / sizeof(Rec));
  if (!out.empty()) std::memcpy(out.data(), got.data(), got.size());
  return out;
}

// What the ranks together own, from one all-reduce: how many ids, how many out of
// [0, N) or repeated on one rank, and sum id, sum id^2 modulo 2^64, which the closed forms
// over 0..N-1 must match (this catches an id owned by two ranks).
struct IdCensus {
  std::uint64_t count = 0, bad = 0, sum = 0, sum_sq = 0;
  // Each of 0..N-1 exactly once.
  bool complete(std::int64_t n_total) const;
  // "the ranks own C ids, B of them out of range or repeated on a rank; expected each id
  // 0..N-1 exactly once"
  std::string problem(std::int64_t n_total) const;
};

// Collective: the census of the owned ids (ids[0..n_owned), any order) over all ranks.
// sorted_ids: the same ids sorted, when the caller has them (repeats on one rank are then
// counted as bad; without them the sums alone catch a repeat).
IdCensus take_id_census(MPI_Comm comm, const std::int64_t* ids, std::size_t n_owned,
                        std::int64_t n_total,
                        const std::vector<std::int64_t>* sorted_ids = nullptr);

}  // namespace sbdem
