// The block of one rank (block.hpp): particles placed by id, springs sorted and unique.
#include "block.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "sbdem/domain/collective.hpp"

namespace sbdem::checkpoint_io {

namespace {

bool same_bits(Vec3 a, Vec3 b) {
  return std::memcmp(&a, &b, sizeof(Vec3)) == 0;
}

void gather_particles(LocalBlock& B, const ParticleStore& ps, MPI_Comm comm) {
  const std::size_t rb = ParticleStore::state_bytes();
  Bytes recs(ps.n_owned * rb);
  std::vector<int> dest(ps.n_owned);
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    ps.pack_state(k, &recs[k * rb]);
    const std::int64_t id = ps.id[k];
    if (id < 0 || id >= B.blocks.n) {
      B.error = "particle id " + std::to_string(id) + " is out of range 0.." +
                std::to_string(B.blocks.n - 1);
      dest[k] = 0;
    } else {
      dest[k] = B.blocks.owner(id);
    }
  }
  const Bytes got = send_records(comm, recs, rb, dest);
  B.particles.resize(static_cast<std::size_t>(B.count));
  B.particles.n_owned = B.particles.size();
  std::vector<char> seen(static_cast<std::size_t>(B.count), 0);
  ParticleStore one;
  one.resize(1);
  for (std::size_t r = 0; r < got.size() / rb; ++r) {
    one.unpack_state(0, &got[r * rb]);
    const std::int64_t slot = one.id[0] - B.first;
    if (slot < 0 || slot >= B.count) continue;  // an out-of-range id, reported by its sender
    if (seen[static_cast<std::size_t>(slot)]++)
      B.error = "particle id " + std::to_string(one.id[0]) + " is owned twice";
    B.particles.unpack_state(static_cast<std::size_t>(slot), &got[r * rb]);
  }
  const auto missing = std::count(seen.begin(), seen.end(), 0);
  if (missing > 0 && B.error.empty())
    B.error = std::to_string(missing) + " particle ids between " + std::to_string(B.first) +
              " and " + std::to_string(B.first + B.count - 1) + " are owned by no rank";
}

// Sorts records by key and drops repeats, which must carry the same spring bits.
template <class Rec, class Key>
void sort_unique(std::vector<Rec>& recs, Key key, std::string& error, const char* what) {
  std::sort(recs.begin(), recs.end(), [&](const Rec& a, const Rec& b) { return key(a) < key(b); });
  std::vector<Rec> out;
  for (const Rec& r : recs) {
    if (!out.empty() && key(out.back()) == key(r)) {
      if (!same_bits(out.back().spring, r.spring) || !same_bits(out.back().rolling, r.rolling))
        error = std::string("two different springs for one ") + what;
      continue;
    }
    out.push_back(r);
  }
  recs = std::move(out);
}

void gather_springs(LocalBlock& B, const ContactHistory& springs, std::size_t n_walls,
                    MPI_Comm comm) {
  auto valid = [&](std::int64_t id) { return id >= 0 && id < B.blocks.n; };
  std::vector<PairRec> pairs;
  std::vector<int> dest;
  for (std::size_t e = 0; e < springs.pairs.keys.size(); ++e) {
    const PairKey& k = springs.pairs.keys[e];
    if (!valid(k.lo) || !valid(k.hi)) {
      B.error = "pair spring with an id out of range";
      continue;
    }
    PairRec r;
    r.lo = k.lo, r.hi = k.hi, r.image = k.image, r.spring = springs.pairs.springs[e];
    if (springs.rolling) r.rolling = springs.pairs.rolling[e];
    pairs.push_back(r);
    dest.push_back(B.blocks.owner(k.lo));
  }
  B.pairs = send_records(comm, pairs, dest);
  sort_unique(
      B.pairs, [](const PairRec& r) { return std::tuple(r.lo, r.hi, r.image); }, B.error,
      "pair key");
  std::tie(B.pair_first, B.pair_total) =
      row_offsets(comm, static_cast<std::int64_t>(B.pairs.size()));

  std::vector<WallRec> walls;
  dest.clear();
  for (std::size_t w = 0; w < springs.walls.size() && w < n_walls; ++w) {
    for (std::size_t e = 0; e < springs.walls[w].ids.size(); ++e) {
      const std::int64_t id = springs.walls[w].ids[e];
      if (!valid(id)) {
        B.error = "wall spring with an id out of range";
        continue;
      }
      WallRec r;
      r.wall = static_cast<std::int64_t>(w), r.id = id, r.spring = springs.walls[w].springs[e];
      if (springs.rolling) r.rolling = springs.walls[w].rolling[e];
      walls.push_back(r);
      dest.push_back(B.blocks.owner(id));
    }
  }
  if (springs.walls.size() > n_walls) B.error = "springs for more walls than the checkpoint has";
  std::vector<WallRec> got = send_records(comm, walls, dest);
  B.walls.assign(n_walls, {});
  for (const WallRec& r : got) B.walls[static_cast<std::size_t>(r.wall)].push_back(r);
  for (std::size_t w = 0; w < n_walls; ++w) {
    sort_unique(
        B.walls[w], [](const WallRec& r) { return r.id; }, B.error, "wall contact");
    const auto [first, total] = row_offsets(comm, static_cast<std::int64_t>(B.walls[w].size()));
    B.wall_first.push_back(first);
    B.wall_total.push_back(total);
  }
}

// Columns of the pair and wall records (field by field, as the datasets store them).
template <class Rec, class T>
std::vector<T> column_of(const std::vector<Rec>& recs, T Rec::*member) {
  std::vector<T> out;
  out.reserve(recs.size());
  for (const Rec& r : recs) out.push_back(r.*member);
  return out;
}
std::vector<std::int8_t> images_of(const std::vector<PairRec>& recs) {
  std::vector<std::int8_t> out;
  for (const PairRec& r : recs) out.push_back(static_cast<std::int8_t>(r.image));
  return out;
}

}  // namespace

LocalBlock gather_block(const ParticleStore& ps, std::int64_t n_total,
                        const ContactHistory& springs, std::size_t n_walls, MPI_Comm comm) {
  const int rank = rank_of(comm);
  LocalBlock B;
  B.blocks = {n_total, size_of(comm)};
  B.first = B.blocks.first(rank);
  B.count = B.blocks.first(rank + 1) - B.first;
  gather_particles(B, ps, comm);
  gather_springs(B, springs, n_walls, comm);
  B.rolling = springs.rolling;
  return B;
}

SpringColumns columns_of(const LocalBlock& B) {
  SpringColumns c;
  c.lo = column_of(B.pairs, &PairRec::lo);
  c.hi = column_of(B.pairs, &PairRec::hi);
  c.image = images_of(B.pairs);
  c.spring = column_of(B.pairs, &PairRec::spring);
  c.rolling = B.rolling;
  if (c.rolling) c.rolling_angle = column_of(B.pairs, &PairRec::rolling);
  for (const auto& w : B.walls) {
    c.wall_id.push_back(column_of(w, &WallRec::id));
    c.wall_spring.push_back(column_of(w, &WallRec::spring));
    if (c.rolling) c.wall_rolling.push_back(column_of(w, &WallRec::rolling));
  }
  return c;
}

void agree_on_error(const std::string& error, const std::string& path, MPI_Comm comm) {
  const RankMessage m = first_message(comm, error);
  if (!m.empty()) throw std::runtime_error(path + ": cannot write the checkpoint: " + m.text);
}

NamedArrays rank0_arrays(const NamedArrays& mine, MPI_Comm comm) {
  const bool root = rank_of(comm) == 0;
  NamedArrays out(from_rank0(comm, mine.size()));
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (root) out[i] = mine[i];
    broadcast(out[i].first, 0, comm);
    const std::uint64_t len = from_rank0(comm, out[i].second.size());
    if (!root) out[i].second.assign(len, 0.0);  // values are written by rank 0 only
  }
  return out;
}

}  // namespace sbdem::checkpoint_io
