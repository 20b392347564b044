// Ghost exchange and migration over MPI on top of an ownership map (see the header).
// Over 400 lines: the plan, ghosts and migration of one halo API (domain.hpp).
// Messages: byte buffers per peer rank; counts go through MPI_Alltoall on rebuild steps,
// payloads through MPI_Alltoallv (rebuilds) or point-to-point to the planned peers (steps).
// Sends to oneself (the periodic seam of a single sector) use the same buffers.
#include "sbdem/domain/domain.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include "sbdem/core/error.hpp"
#include "sbdem/core/text.hpp"

namespace sbdem {

namespace {

constexpr unsigned char kParticleTag = 'P';  // a migrating particle's record

// Exchange one byte buffer per peer (all ranks), returning what each peer sent us.
std::vector<Bytes> exchange_all(MPI_Comm comm, const std::vector<Bytes>& out) {
  const int n = static_cast<int>(out.size());
  std::vector<int> send_count(n), recv_count(n), sdispl(n + 1, 0), rdispl(n + 1, 0);
  for (int q = 0; q < n; ++q) send_count[q] = static_cast<int>(out[q].size());
  MPI_Alltoall(send_count.data(), 1, MPI_INT, recv_count.data(), 1, MPI_INT, comm);
  for (int q = 0; q < n; ++q)
    sdispl[q + 1] = sdispl[q] + send_count[q], rdispl[q + 1] = rdispl[q] + recv_count[q];
  Bytes send(static_cast<std::size_t>(sdispl[n])), recv(static_cast<std::size_t>(rdispl[n]));
  for (int q = 0; q < n; ++q) std::copy(out[q].begin(), out[q].end(), send.begin() + sdispl[q]);
  MPI_Alltoallv(send.data(), send_count.data(), sdispl.data(), MPI_BYTE, recv.data(),
                recv_count.data(), rdispl.data(), MPI_BYTE, comm);
  std::vector<Bytes> in(n);
  for (int q = 0; q < n; ++q) in[q].assign(recv.begin() + rdispl[q], recv.begin() + rdispl[q + 1]);
  return in;
}

void rotate_state(ParticleStore& ps, std::size_t k, const WedgeTransform& w, int img) {
  ps.position[k] = w.apply(img, ps.position[k]);
  ps.velocity[k] = w.apply(img, ps.velocity[k]);
  ps.angular_velocity[k] = w.apply(img, ps.angular_velocity[k]);
  ps.anchor[k] = w.apply(img, ps.anchor[k]);
  ps.position_at_rebuild[k] = w.apply(img, ps.position_at_rebuild[k]);
  ps.accel_prev[k] = w.apply(img, ps.accel_prev[k]);
  ps.ang_accel_prev[k] = w.apply(img, ps.ang_accel_prev[k]);
}

CellMap::Grid cell_grid(MPI_Comm comm, const ParticleStore& ps, const WedgeTransform& wedge,
                        double range) {
  double lo[3] = {1e300, 1e300, 0.0}, hi[3] = {-1e300, -1e300, 0.0};  // r, z
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    const Vec3 x = ps.position[k];
    const double r = std::sqrt(x.x * x.x + x.y * x.y);
    lo[0] = std::min(lo[0], r), hi[0] = std::max(hi[0], r);
    lo[1] = std::min(lo[1], x.z), hi[1] = std::max(hi[1], x.z);
  }
  MPI_Allreduce(MPI_IN_PLACE, lo, 2, MPI_DOUBLE, MPI_MIN, comm);
  MPI_Allreduce(MPI_IN_PLACE, hi, 2, MPI_DOUBLE, MPI_MAX, comm);
  return cell_grid_for(wedge, lo[0], hi[0], lo[1], hi[1], range);
}

}  // namespace

std::string sectors_limit_message(int n_ranks, int max_ranks) {
  std::ostringstream m;
  m << "parallel.decomposition: \"sectors\" cannot run on " << count_of(n_ranks, "rank")
    << ": a sector must be at "
    << "least one interaction range wide at the innermost particle, which allows at most "
    << count_of(max_ranks, "rank") << " here; run on " << count_of(max_ranks, "rank")
    << " or fewer, or set decomposition = \"metis\"";
  return m.str();
}

const char* decomposition_name(DecompositionKind kind) {
  switch (kind) {
    case DecompositionKind::sectors:
      return "sectors";
    case DecompositionKind::metis:
      return "metis";
    default:
      return "auto";
  }
}

Domain::Domain(MPI_Comm comm, const WedgeTransform& wedge, DecompositionKind kind, double range_m)
    : comm_(comm), wedge_(wedge), kind_(kind), in_use_(kind), range_m_(range_m) {
  MPI_Comm_rank(comm_, &rank_);
  MPI_Comm_size(comm_, &size_);
}

void Domain::partition(const ParticleStore& ps) {
  map_.clear();
  if (kind_ != DecompositionKind::metis) {
    // sqrt of the squares, not std::hypot: glibc's hypot rounds differently on aarch64 (issue
    // 30), and r_min picks the decomposition; sqrt is correctly rounded on every target.
    double r_min = 1e300;
    for (std::size_t k = 0; k < ps.n_owned; ++k) {
      const Vec3 x = ps.position[k];
      r_min = std::min(r_min, std::sqrt(x.x * x.x + x.y * x.y));
    }
    MPI_Allreduce(MPI_IN_PLACE, &r_min, 1, MPI_DOUBLE, MPI_MIN, comm_);
    const int max_ranks = SectorMap::max_ranks(wedge_, r_min, range_m_);
    const bool fits = size_ <= max_ranks;
    if (!fits && kind_ == DecompositionKind::sectors)
      throw InputError(sectors_limit_message(size_, max_ranks));
    in_use_ = fits ? DecompositionKind::sectors : DecompositionKind::metis;
    if (fits) {
      map_.emplace_back(SectorMap(wedge_, size_));
      return;
    }
  }
  const CellMap::Grid g = cell_grid(comm_, ps, wedge_, range_m_);
  CellMap probe(wedge_, g,
                std::vector<int>(static_cast<std::size_t>(g.n_theta) * g.n_r * g.n_z, 0));
  std::vector<std::int64_t> weight(static_cast<std::size_t>(g.n_theta) * g.n_r * g.n_z, 0);
  for (std::size_t k = 0; k < ps.n_owned; ++k) ++weight[probe.cell_of(ps.position[k])];
  MPI_Allreduce(MPI_IN_PLACE, weight.data(), static_cast<int>(weight.size()), MPI_INT64_T, MPI_SUM,
                comm_);
  std::vector<int> part(weight.size(), 0);
  if (rank_ == 0) part = partition_cells(g, true, weight, size_);
  MPI_Bcast(part.data(), static_cast<int>(part.size()), MPI_INT, 0, comm_);
  map_.emplace_back(CellMap(wedge_, g, std::move(part)));
}

void Domain::discard_foreign(ParticleStore& ps) const {
  std::vector<bool> drop(ps.n_owned);
  for (std::size_t k = 0; k < ps.n_owned; ++k) drop[k] = owner(ps.position[k]) != rank_;
  ps.remove_owned(drop);
  ps.shrink_to_fit();  // every rank read the whole packing: keep only its own share
}

int Domain::owner(Vec3 x) const {
  return std::visit([&](const auto& m) { return m.owner(x); }, map_.front());
}

void Domain::ghost_targets(Vec3 x, std::vector<GhostTarget>& out) const {
  out.clear();
  std::visit([&](const auto& m) { m.ghost_targets(x, rank_, range_m_, out); }, map_.front());
}

std::vector<WrapRecord> Domain::wrap_owned(ParticleStore& ps) const {
  Bytes mine;
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    const int img = wedge_.wrap_image(ps.position[k]);
    if (img == 0) continue;
    rotate_state(ps, k, wedge_, img);
    put(mine, ps.id[k]);
    put(mine, img);
  }
  int my_bytes = static_cast<int>(mine.size());
  std::vector<int> counts(size_), displ(size_ + 1, 0);
  MPI_Allgather(&my_bytes, 1, MPI_INT, counts.data(), 1, MPI_INT, comm_);
  for (int q = 0; q < size_; ++q) displ[q + 1] = displ[q] + counts[q];
  Bytes all(static_cast<std::size_t>(displ[size_]));
  MPI_Allgatherv(mine.data(), my_bytes, MPI_BYTE, all.data(), counts.data(), displ.data(), MPI_BYTE,
                 comm_);
  std::vector<WrapRecord> wraps;
  for (const unsigned char* p = all.data(); p < all.data() + all.size();) {
    const auto id = get<std::int64_t>(p);
    wraps.push_back({id, get<int>(p)});
  }
  return wraps;
}

namespace {
// Ranks that leaving particles go to, by id: an open-addressing hash table (the spring
// archive asks it twice per entry, nearly always for an id that is not there).
class DestinationTable {
 public:
  void add(std::int64_t id, int rank) { pending_.push_back({id, rank}); }
  // Rank of id, or -1 when id is not leaving.
  int find(std::int64_t id) {
    if (pending_.empty() && slots_.empty()) return -1;
    if (!pending_.empty()) build();
    for (std::size_t s = slot(id);; s = (s + 1) & mask_) {
      if (slots_[s].id == id) return slots_[s].rank;
      if (slots_[s].id < 0) return -1;
    }
  }

 private:
  struct Entry {
    std::int64_t id = -1;
    int rank = -1;
  };
  std::size_t slot(std::int64_t id) const {
    return static_cast<std::size_t>((static_cast<std::uint64_t>(id) * 0x9E3779B97F4A7C15ull) >>
                                    32) &
           mask_;
  }
  void build() {
    std::size_t n = 16;
    while (n < 4 * (pending_.size() + slots_.size())) n *= 2;
    std::vector<Entry> old = std::move(slots_);
    slots_.assign(n, Entry{});
    mask_ = n - 1;
    for (const Entry& e : old)
      if (e.id >= 0) pending_.push_back(e);
    for (const Entry& e : pending_) {
      std::size_t s = slot(e.id);
      while (slots_[s].id >= 0 && slots_[s].id != e.id) s = (s + 1) & mask_;
      slots_[s] = e;
    }
    pending_.clear();
  }
  std::vector<Entry> pending_, slots_;
  std::size_t mask_ = 0;
};
}  // namespace

// Migration wire format: per destination rank one byte buffer of tagged records, in the order
// packed: 'P' and ParticleStore::state_bytes() of a particle's whole state (the field list),
// then the springs that go with the particles (SpringMail's 'S' and 'W' records).
void Domain::migrate(ParticleStore& ps, ContactHistory& history) const {
  if (size_ == 1) return;
  std::vector<Bytes> out(size_);
  std::vector<bool> leaving(ps.n_owned, false);
  DestinationTable dest;
  const std::size_t sb = ParticleStore::state_bytes();
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    const int q = owner(ps.position[k]);
    if (q == rank_) continue;
    leaving[k] = true;
    dest.add(ps.id[k], q);
    const std::size_t at = out[q].size();
    out[q].resize(at + sb + 1);
    out[q][at] = kParticleTag;
    ps.pack_state(k, out[q].data() + at + 1);
  }
  SpringMail::pack(
      history, [&](std::int64_t id) { return dest.find(id); }, out);
  ps.remove_owned(leaving);
  const std::vector<Bytes> in = exchange_all(comm_, out);
  SpringMail mail(history.walls.size());
  for (const Bytes& msg : in) {
    for (const unsigned char* p = msg.data(); p < msg.data() + msg.size();) {
      const unsigned char tag = *p++;
      if (tag != kParticleTag) {
        p = mail.unpack(tag, p);
        continue;
      }
      const std::size_t k = ps.size();
      ps.resize(k + 1);
      ps.n_owned = k + 1;
      ps.unpack_state(k, p);
      p += sb;
    }
  }
  mail.merge_into(history);
}

void Domain::check_count(const ParticleStore& ps, std::int64_t n_total) const {
  std::uint64_t sums[3] = {ps.n_owned, 0, 0};
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    const auto id = static_cast<std::uint64_t>(ps.id[k]);
    sums[1] += id, sums[2] += id * id;
  }
  MPI_Allreduce(MPI_IN_PLACE, sums, 3, MPI_UINT64_T, MPI_SUM, comm_);
  // Closed forms of sum id and sum id^2 over 0..N-1, modulo 2^64 like the sums above.
  __extension__ typedef unsigned __int128 u128;
  const auto n128 = static_cast<u128>(n_total);
  const std::uint64_t expect[3] = {
      static_cast<std::uint64_t>(n_total), static_cast<std::uint64_t>(n128 * (n128 - 1) / 2),
      static_cast<std::uint64_t>((n128 - 1) * n128 * (2 * n128 - 1) / 6)};
  if (sums[0] == expect[0] && sums[1] == expect[1] && sums[2] == expect[2]) return;
  // Diagnostic path: gather every owned id with its rank and position on rank 0.
  std::vector<std::int64_t> mine;
  for (std::size_t k = 0; k < ps.n_owned; ++k) mine.push_back(ps.id[k]);
  int n = static_cast<int>(mine.size());
  std::vector<int> counts(size_), displ(size_ + 1, 0);
  MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, comm_);
  for (int q = 0; q < size_; ++q) displ[q + 1] = displ[q] + counts[q];
  std::vector<std::int64_t> all(static_cast<std::size_t>(displ[size_]));
  MPI_Allgatherv(mine.data(), n, MPI_INT64_T, all.data(), counts.data(), displ.data(), MPI_INT64_T,
                 comm_);
  std::ostringstream m;
  m << "particle count check failed: " << sums[0] << " particles owned, " << n_total
    << " expected;";
  std::unordered_map<std::int64_t, std::vector<int>> where;
  for (int q = 0; q < size_; ++q)
    for (int e = displ[q]; e < displ[q + 1]; ++e) where[all[e]].push_back(q);
  int shown = 0;
  for (std::int64_t id = 0; id < n_total && shown < 10; ++id) {
    auto it = where.find(id);
    if (it == where.end())
      m << " id " << id << " lost;", ++shown;
    else if (it->second.size() > 1) {
      m << " id " << id << " owned by ranks";
      for (int q : it->second) m << " " << q;
      m << ";", ++shown;
    }
  }
  throw std::runtime_error(m.str());
}

void Domain::make_ghosts(ParticleStore& ps) {
  send_index_.assign(size_, {});
  send_image_.assign(size_, {});
  std::vector<GhostTarget> targets;
  for (std::size_t k = 0; k < ps.n_owned; ++k) {
    ghost_targets(ps.position[k], targets);
    for (const GhostTarget& t : targets) {
      send_index_[t.rank].push_back(static_cast<std::uint32_t>(k));
      send_image_[t.rank].push_back(static_cast<std::int8_t>(t.image));
    }
  }
  const std::size_t sb = ParticleStore::state_bytes();
  std::vector<Bytes> out(size_);
  for (int q = 0; q < size_; ++q) {
    out[q].resize(send_index_[q].size() * (sb + 1));
    for (std::size_t e = 0; e < send_index_[q].size(); ++e) {
      unsigned char* p = out[q].data() + e * (sb + 1);
      ps.pack_state(send_index_[q][e], p);
      p[sb] = static_cast<unsigned char>(send_image_[q][e]);
    }
  }
  const std::vector<Bytes> in = exchange_all(comm_, out);
  recv_count_.assign(size_, 0);
  recv_offset_.assign(size_, 0);
  std::size_t next = ps.n_owned;
  image_shift_.assign(ps.n_owned, 0);
  for (int q = 0; q < size_; ++q) {
    recv_count_[q] = static_cast<int>(in[q].size() / (sb + 1));
    recv_offset_[q] = static_cast<int>(next);
    ps.resize(next + recv_count_[q]);
    for (int e = 0; e < recv_count_[q]; ++e) {
      const unsigned char* p = in[q].data() + static_cast<std::size_t>(e) * (sb + 1);
      ps.unpack_state(next + e, p);
      image_shift_.push_back(static_cast<std::int8_t>(p[sb]));
    }
    next += recv_count_[q];
  }
  bin_position_.resize(ps.size());
  for (std::size_t k = 0; k < ps.size(); ++k)
    bin_position_[k] = wedge_.apply(image_shift_[k], ps.position[k]);
  peers_.clear();
  for (int q = 0; q < size_; ++q)
    if (!send_index_[q].empty() || recv_count_[q] > 0) peers_.push_back(q);
  peer_out_.resize(peers_.size());
  peer_in_.resize(peers_.size());
}

// Only the planned peers (peers_, ascending: the same order as a loop over all ranks) are
// visited, into buffers kept from step to step: no work or allocation per rank of the
// communicator (docs/SCALING.md: 13 us a step at 4,096 ranks otherwise).
void Domain::update_ghosts(ParticleStore& ps, const PairScratch& staged) const {
  constexpr std::size_t kBytes = kGhostRecordBytes;
  std::vector<MPI_Request> req;
  req.reserve(2 * peers_.size());
  for (std::size_t e = 0; e < peers_.size(); ++e) {
    const int q = peers_[e];
    peer_in_[e].resize(static_cast<std::size_t>(recv_count_[q]) * kBytes);
    if (recv_count_[q] > 0 && q != rank_) {
      req.emplace_back();
      MPI_Irecv(peer_in_[e].data(), static_cast<int>(peer_in_[e].size()), MPI_BYTE, q, 7, comm_,
                &req.back());
    }
  }
  for (std::size_t e = 0; e < peers_.size(); ++e) {
    const int q = peers_[e];
    Bytes& b = peer_out_[e];
    b.resize(send_index_[q].size() * kBytes);
    Vec3* v = reinterpret_cast<Vec3*>(b.data());
    using K = PairKinematics;
    for (std::uint32_t k : send_index_[q]) {  // from the owner's record
      const PairKinematics& r = staged.kinematics[k];
      *v++ = r.vec(K::kX), *v++ = r.vec(K::kVHalf), *v++ = r.vec(K::kWHalf);
      *v++ = r.vec(K::kVPred), *v++ = r.vec(K::kWPred);
    }
    if (q == rank_)
      peer_in_[e] = b;
    else if (!b.empty()) {
      req.emplace_back();
      MPI_Isend(b.data(), static_cast<int>(b.size()), MPI_BYTE, q, 7, comm_, &req.back());
    }
  }
  MPI_Waitall(static_cast<int>(req.size()), req.data(), MPI_STATUSES_IGNORE);
  for (std::size_t e = 0; e < peers_.size(); ++e) {
    const int q = peers_[e];
    const Vec3* v = reinterpret_cast<const Vec3*>(peer_in_[e].data());
    for (int g = 0; g < recv_count_[q]; ++g) {
      const std::size_t k = static_cast<std::size_t>(recv_offset_[q] + g);
      ps.position[k] = *v++, ps.velocity[k] = *v++, ps.angular_velocity[k] = *v++;
      ps.velocity_pred[k] = *v++, ps.angular_velocity_pred[k] = *v++;
    }
  }
}

std::int64_t Domain::ghost_bytes_per_step() const {
  std::int64_t n = 0;
  for (const auto& s : send_index_) n += static_cast<std::int64_t>(s.size());
  return n * static_cast<std::int64_t>(kGhostRecordBytes);
}

double Domain::sum(double v) const {
  double out = 0.0;
  MPI_Allreduce(&v, &out, 1, MPI_DOUBLE, MPI_SUM, comm_);
  return out;
}
double Domain::max(double v) const {
  double out = 0.0;
  MPI_Allreduce(&v, &out, 1, MPI_DOUBLE, MPI_MAX, comm_);
  return out;
}
std::int64_t Domain::sum(std::int64_t v) const {
  std::int64_t out = 0;
  MPI_Allreduce(&v, &out, 1, MPI_INT64_T, MPI_SUM, comm_);
  return out;
}
void Domain::max_in_place(double* v, int n) const {
  MPI_Allreduce(MPI_IN_PLACE, v, n, MPI_DOUBLE, MPI_MAX, comm_);
}

bool Domain::any(bool v) const {
  int in = v ? 1 : 0, out = 0;
  MPI_Allreduce(&in, &out, 1, MPI_INT, MPI_LOR, comm_);
  return out != 0;
}

}  // namespace sbdem
