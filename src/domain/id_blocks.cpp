// Id blocks, record routing (one MPI_Alltoall of counts, one MPI_Alltoallv of the records,
// sorted by destination first) and the id census (see the header).
#include "sbdem/domain/id_blocks.hpp"

#include <algorithm>
#include <numeric>

#include "sbdem/domain/collective.hpp"

namespace sbdem {

int IdBlocks::owner(std::int64_t id) const {
  int r = static_cast<int>(id * ranks / std::max<std::int64_t>(n, 1));
  r = std::clamp(r, 0, ranks - 1);
  while (r + 1 < ranks && first(r + 1) <= id) ++r;
  while (r > 0 && first(r) > id) --r;
  return r;
}

namespace {
std::vector<int> exclusive_sum(const std::vector<int>& counts) {
  std::vector<int> displs(counts.size(), 0);
  std::exclusive_scan(counts.begin(), counts.end(), displs.begin(), 0);
  return displs;
}
}  // namespace

Bytes send_records(MPI_Comm comm, const Bytes& records, std::size_t rec_bytes,
                   const std::vector<int>& dest) {
  std::vector<int> send_counts(static_cast<std::size_t>(size_of(comm)), 0);
  for (const int d : dest) ++send_counts[static_cast<std::size_t>(d)];
  std::vector<int> send_displs = exclusive_sum(send_counts), cursor = send_displs;
  Bytes sorted(records.size());
  for (std::size_t k = 0; k < dest.size(); ++k)
    std::memcpy(
        &sorted[static_cast<std::size_t>(cursor[static_cast<std::size_t>(dest[k])]++) * rec_bytes],
        &records[k * rec_bytes], rec_bytes);
  std::vector<int> recv_counts(send_counts.size());
  MPI_Alltoall(send_counts.data(), 1, MPI_INT, recv_counts.data(), 1, MPI_INT, comm);
  const std::vector<int> recv_displs = exclusive_sum(recv_counts);
  Bytes received(static_cast<std::size_t>(recv_displs.back() + recv_counts.back()) * rec_bytes +
                 1);  // (+1: never an empty buffer's null data)
  MPI_Datatype rec_type;
  MPI_Type_contiguous(static_cast<int>(rec_bytes), MPI_BYTE, &rec_type);
  MPI_Type_commit(&rec_type);
  MPI_Alltoallv(sorted.data(), send_counts.data(), send_displs.data(), rec_type, received.data(),
                recv_counts.data(), recv_displs.data(), rec_type, comm);
  MPI_Type_free(&rec_type);
  received.pop_back();
  return received;
}

namespace {
// {sum of n, sum of n^2} for n in 0..N-1, modulo 2^64 like the per-rank sums.
std::pair<std::uint64_t, std::uint64_t> closed_sums(std::int64_t n_total) {
  __extension__ typedef unsigned __int128 u128;
  const auto n = static_cast<u128>(n_total);
  if (n == 0) return {0, 0};
  return {static_cast<std::uint64_t>(n * (n - 1) / 2),
          static_cast<std::uint64_t>((n - 1) * n * (2 * n - 1) / 6)};
}
}  // namespace

bool IdCensus::complete(std::int64_t n_total) const {
  const auto [s, sq] = closed_sums(n_total);
  return count == static_cast<std::uint64_t>(n_total) && bad == 0 && sum == s && sum_sq == sq;
}

std::string IdCensus::problem(std::int64_t n_total) const {
  return "the ranks own " + std::to_string(count) + " particles, " + std::to_string(bad) +
         " of them with an id out of range or repeated on a rank; expected each id 0.." +
         std::to_string(n_total - 1) + " exactly once";
}

IdCensus take_id_census(MPI_Comm comm, const std::int64_t* ids, std::size_t n_owned,
                        std::int64_t n_total, const std::vector<std::int64_t>* sorted_ids) {
  std::vector<std::uint64_t> sums = {n_owned, 0, 0, 0};
  for (std::size_t k = 0; k < n_owned; ++k) {
    const std::int64_t id = ids[k];
    if (id < 0 || id >= n_total) ++sums[1];
    const auto u = static_cast<std::uint64_t>(id);
    sums[2] += u, sums[3] += u * u;
  }
  if (sorted_ids != nullptr)
    for (std::size_t k = 1; k < sorted_ids->size(); ++k)
      if ((*sorted_ids)[k] == (*sorted_ids)[k - 1]) ++sums[1];
  sum_in_place(comm, sums);
  return {sums[0], sums[1], sums[2], sums[3]};
}

}  // namespace sbdem
