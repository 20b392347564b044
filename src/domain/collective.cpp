// Agreement and small collectives (see the header): an all-reduce of the lowest failing rank,
// then a broadcast of its text.
#include "sbdem/domain/collective.hpp"

#include <algorithm>
#include <array>

namespace sbdem {

int rank_of(MPI_Comm comm) {
  int r = 0;
  MPI_Comm_rank(comm, &r);
  return r;
}

int size_of(MPI_Comm comm) {
  int n = 1;
  MPI_Comm_size(comm, &n);
  return n;
}

RankMessage first_message(MPI_Comm comm, const std::string& mine) {
  const int size = size_of(comm);
  int first = mine.empty() ? size : rank_of(comm);
  MPI_Allreduce(MPI_IN_PLACE, &first, 1, MPI_INT, MPI_MIN, comm);
  if (first == size) return {};
  RankMessage m{first, mine};
  broadcast(m.text, first, comm);
  return m;
}

void broadcast(std::string& text, int root, MPI_Comm comm) {
  unsigned long long length = text.size();
  MPI_Bcast(&length, 1, MPI_UNSIGNED_LONG_LONG, root, comm);
  text.resize(length);
  if (length > 0) MPI_Bcast(text.data(), static_cast<int>(length), MPI_CHAR, root, comm);
}

void sum_in_place(MPI_Comm comm, std::vector<std::uint64_t>& v) {
  MPI_Allreduce(MPI_IN_PLACE, v.data(), static_cast<int>(v.size()), MPI_UINT64_T, MPI_SUM, comm);
}

void sum_in_place(MPI_Comm comm, std::vector<double>& v) {
  MPI_Allreduce(MPI_IN_PLACE, v.data(), static_cast<int>(v.size()), MPI_DOUBLE, MPI_SUM, comm);
}

void sum_in_place(MPI_Comm comm, std::vector<ExactSum>& v) {
  constexpr int kW = ExactSum::kWords;
  std::vector<std::int64_t> words(v.size() * kW);
  for (std::size_t k = 0; k < v.size(); ++k) {
    const auto w = v[k].words();
    std::copy(w.begin(), w.end(), words.begin() + static_cast<std::ptrdiff_t>(k * kW));
  }
  MPI_Allreduce(MPI_IN_PLACE, words.data(), static_cast<int>(words.size()), MPI_INT64_T, MPI_SUM,
                comm);
  for (std::size_t k = 0; k < v.size(); ++k) {
    std::array<std::int64_t, kW> w{};
    std::copy_n(words.begin() + static_cast<std::ptrdiff_t>(k * kW), kW, w.begin());
    v[k] = ExactSum::from_words(w);
  }
}

std::pair<std::int64_t, std::int64_t> row_offsets(MPI_Comm comm, std::int64_t mine) {
  std::int64_t first = 0, total = 0;
  MPI_Exscan(&mine, &first, 1, MPI_INT64_T, MPI_SUM, comm);
  if (rank_of(comm) == 0) first = 0;  // MPI_Exscan leaves rank 0's result undefined
  MPI_Allreduce(&mine, &total, 1, MPI_INT64_T, MPI_SUM, comm);
  return {first, total};
}

std::uint64_t from_rank0(MPI_Comm comm, std::uint64_t value) {
  unsigned long long v = value;
  MPI_Bcast(&v, 1, MPI_UNSIGNED_LONG_LONG, 0, comm);
  return v;
}

}  // namespace sbdem
