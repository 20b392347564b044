// Checkpoint files (layout in checkpoint.hpp).
// Over 400 lines: writer, reader and checksums of one layout (a split is left to do).
// Writing: (1) route every owned particle (its whole serialised state), every pair spring (by
// lower id) and every wall spring (by id) to the rank whose block of ids holds it, one
// MPI_Alltoallv each; each rank places its particles by id and checks its block is complete,
// sorts its springs and drops repeated keys (checking they carry the same bits); any problem
// on any rank is agreed with one all-reduce before HDF5 is touched. (2) partial checksums are
// summed over ranks. (3) the file PATH.tmp is created collectively; each dataset is written
// as one hyperslab per rank (named arrays and the scene by rank 0); (4) close, then rank 0
// syncs PATH.tmp and renames it onto PATH.
// Reading is serial: every dataset is opened, its shape checked against N (or its key count),
// read whole, and the content checked (ids, key order, checksum).
#include "sbdem/io/checkpoint.hpp"

#include <fcntl.h>
#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <tuple>
#include <type_traits>
#include <utility>

#include "h5_common.hpp"
#include "sbdem/domain/collective.hpp"
#include "sbdem/domain/id_blocks.hpp"

#ifndef SBDEM_VERSION
#define SBDEM_VERSION "unknown"
#endif

namespace sbdem {

static_assert(std::endian::native == std::endian::little,
              "checksums hash the in-memory bytes, which must be the file's little-endian ones");
static_assert(sizeof(Vec3) == 3 * sizeof(double));

namespace {

constexpr const char* kFormatName = "sbdem checkpoint";

// ---------------------------------------------------------------- hashing

constexpr std::uint64_t kFnvOffset = 0xcbf29ce484222325ULL;

std::uint64_t fnv1a(std::uint64_t h, const void* data, std::size_t n) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 0x100000001b3ULL;
  return h;
}
template <class T>
std::uint64_t fnv1a_value(std::uint64_t h, const T& v) {
  static_assert(std::is_trivially_copyable_v<T>);
  return fnv1a(h, &v, sizeof(T));
}
std::uint64_t fnv1a_string(std::uint64_t h, const std::string& s) {
  return fnv1a(fnv1a_value(h, static_cast<std::uint64_t>(s.size())), s.data(), s.size());
}
std::uint64_t mix64(std::uint64_t z) {  // splitmix64 finaliser
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// Sum over rows of mix(fnv1a(dataset name, row index, row bytes)): order-free, so ranks can
// add their blocks. A dataset's part of the checksum is mix of (name, rows, that sum).
struct DatasetSum {
  std::uint64_t name_hash = 0;
  std::uint64_t sum = 0;
  explicit DatasetSum(const std::string& name) : name_hash(fnv1a_string(kFnvOffset, name)) {}
  void add_rows(const void* data, std::size_t row_bytes, std::size_t count, std::int64_t first) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < count; ++i) {
      const std::int64_t row = first + static_cast<std::int64_t>(i);
      sum += mix64(fnv1a(fnv1a_value(name_hash, row), p + i * row_bytes, row_bytes));
    }
  }
  std::uint64_t part(std::int64_t rows) const {
    return mix64(fnv1a_value(fnv1a_value(name_hash, rows), sum));
  }
};

// The run header; the state part (what the trajectory depends on) alone when !with_scene.
std::uint64_t header_hash(const CheckpointInfo& info, std::int64_t n_total, std::int64_t n_walls,
                          bool with_scene) {
  std::uint64_t h = fnv1a_value(kFnvOffset, kCheckpointFormatVersion);
  h = fnv1a_string(h, info.phase);
  h = fnv1a_value(h, info.step);
  h = fnv1a_value(h, info.time_s);
  h = fnv1a_value(h, info.phase_start_step);
  h = fnv1a_value(h, info.drive_omega_rad_s);
  h = fnv1a_value(h, info.drive_start_time_s);
  h = fnv1a_value(h, static_cast<std::uint8_t>(info.friction ? 1 : 0));
  h = fnv1a_value(h, n_total);
  h = fnv1a_value(h, n_walls);
  if (!with_scene) return h;
  h = fnv1a_string(h, info.scene_file);
  h = fnv1a_string(h, info.scene_text);
  return fnv1a_string(h, info.sbdem_version);
}

// ---------------------------------------------------------------- HDF5 handles and errors

using h5::checked;
using h5::simple_space;

// Groups that remember the creation order of their links (named arrays keep their order).
h5::H5Id make_group(hid_t parent, const std::string& name, const std::string& path) {
  return h5::make_group(parent, name, path, true);
}

h5::H5Id string_type(std::size_t length, const std::string& path) {
  return h5::string_type(std::max<std::size_t>(1, length), H5T_STR_NULLPAD, path);
}

// ---------------------------------------------------------------- field types

// How a C++ element type is stored: HDF5 file and memory types, components per row.
template <class T>
struct Column;
template <>
struct Column<std::int64_t> {
  static hid_t file_type() { return H5T_STD_I64LE; }
  static hid_t mem_type() { return H5T_NATIVE_INT64; }
  static constexpr int ncomp = 1;
};
template <>
struct Column<double> {
  static hid_t file_type() { return H5T_IEEE_F64LE; }
  static hid_t mem_type() { return H5T_NATIVE_DOUBLE; }
  static constexpr int ncomp = 1;
};
template <>
struct Column<std::uint8_t> {
  static hid_t file_type() { return H5T_STD_U8LE; }
  static hid_t mem_type() { return H5T_NATIVE_UINT8; }
  static constexpr int ncomp = 1;
};
template <>
struct Column<std::int8_t> {
  static hid_t file_type() { return H5T_STD_I8LE; }
  static hid_t mem_type() { return H5T_NATIVE_INT8; }
  static constexpr int ncomp = 1;
};
template <>
struct Column<Vec3> {  // three float64 per row
  static hid_t file_type() { return H5T_IEEE_F64LE; }
  static hid_t mem_type() { return H5T_NATIVE_DOUBLE; }
  static constexpr int ncomp = 3;
};

std::vector<hsize_t> shape_of(std::int64_t rows, int ncomp) {
  std::vector<hsize_t> dims{static_cast<hsize_t>(rows)};
  if (ncomp > 1) dims.push_back(static_cast<hsize_t>(ncomp));
  return dims;
}

std::string shape_text(const std::vector<hsize_t>& dims) {
  std::string s = "(";
  for (std::size_t i = 0; i < dims.size(); ++i) s += (i ? ", " : "") + std::to_string(dims[i]);
  return s + (dims.size() == 1 ? ",)" : ")");
}

// ---------------------------------------------------------------- blocks and routing

// The routing of rows to the ranks' id blocks is domain/'s (domain/id_blocks.hpp): this file
// makes no MPI call of its own beyond handing the communicator to parallel HDF5.

struct PairRec {  // one pair spring on the wire (zero-initialised, so padding is defined)
  std::int64_t lo = 0, hi = 0;
  std::int64_t image = 0;
  Vec3 spring;
};
struct WallRec {
  std::int64_t wall = 0, id = 0;
  Vec3 spring;
};

bool same_bits(Vec3 a, Vec3 b) {
  return std::memcmp(&a, &b, sizeof(Vec3)) == 0;
}

// ---------------------------------------------------------------- the block of one rank

// What this rank writes: its block of particle rows and of spring keys, with checksums.
struct LocalBlock {
  IdBlocks blocks;
  std::int64_t first = 0, count = 0;  // particle rows [first, first + count)
  ParticleStore particles;            // the rows, in id order
  std::vector<PairRec> pairs;         // sorted, unique; global rows from pair_first
  std::int64_t pair_first = 0, pair_total = 0;
  std::vector<std::vector<WallRec>> walls;  // per wall, sorted by id, unique
  std::vector<std::int64_t> wall_first, wall_total;
  std::string error;  // this rank's complaint, agreed over ranks before writing
};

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
      if (!same_bits(out.back().spring, r.spring))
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

// ---------------------------------------------------------------- MPI agreement

// Throws on every rank the message of the lowest rank that has one.
void agree_on_error(const std::string& error, const std::string& path, MPI_Comm comm) {
  const RankMessage m = first_message(comm, error);
  if (!m.empty()) throw std::runtime_error(path + ": cannot write the checkpoint: " + m.text);
}

// Named arrays as rank 0 has them, on every rank (names and sizes; values on rank 0).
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

// ---------------------------------------------------------------- collective writing

struct Writer {
  std::string path;  // the file being written (PATH.tmp)
  MPI_Comm comm;
  int rank = 0;
  h5::H5Id file, dxpl;

  void open() {
    h5::ParallelFile f = h5::open_parallel(path, comm, true);
    file = std::move(f.file), dxpl = std::move(f.dxpl);
  }

  // Collective: dataset name of rows x ncomp; this rank writes rows [first, first + count).
  void rows(const std::string& name, hid_t file_type, hid_t mem_type, int ncomp, std::int64_t total,
            std::int64_t first, std::int64_t count, const void* buf) {
    const std::string what = "write " + name;
    h5::H5Id space = simple_space(shape_of(total, ncomp), path);
    h5::H5Id dset = checked(H5Dcreate2(file.get(), name.c_str(), file_type, space.get(),
                                       H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                            H5Dclose, path, what);
    if (total == 0) return;  // nothing to write (and no storage to write to), on every rank
    std::vector<hsize_t> start = shape_of(first, ncomp), cnt = shape_of(count, ncomp);
    if (ncomp > 1) start[1] = 0;
    if (count > 0)
      h5::check(H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start.data(), nullptr, cnt.data(),
                                    nullptr),
                path, what);
    else
      h5::check(H5Sselect_none(space.get()), path, what);
    const hsize_t n = static_cast<hsize_t>(count) * static_cast<hsize_t>(ncomp);
    h5::H5Id mspace = simple_space({std::max<hsize_t>(n, 1)}, path);
    if (n == 0) h5::check(H5Sselect_none(mspace.get()), path, what);
    const double dummy = 0.0;
    h5::check(
        H5Dwrite(dset.get(), mem_type, mspace.get(), space.get(), dxpl.get(), n > 0 ? buf : &dummy),
        path, what);
  }
  template <class T>
  void column(const std::string& name, const std::vector<T>& v, std::int64_t total,
              std::int64_t first) {
    rows(name, Column<T>::file_type(), Column<T>::mem_type(), Column<T>::ncomp, total, first,
         static_cast<std::int64_t>(v.size()), v.data());
  }
  // Collective: a named array written by rank 0.
  void root_array(const std::string& name, const std::vector<double>& v) {
    const auto n = static_cast<std::int64_t>(v.size());
    rows(name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, n, 0, rank == 0 ? n : 0, v.data());
  }
  // Collective: a scalar string dataset written by rank 0.
  void text(const std::string& name, const std::string& s) {
    const std::string what = "write " + name;
    h5::H5Id type = string_type(s.size(), path);
    h5::H5Id space = checked(H5Screate(H5S_SCALAR), H5Sclose, path, what);
    h5::H5Id dset = checked(H5Dcreate2(file.get(), name.c_str(), type.get(), space.get(),
                                       H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                            H5Dclose, path, what);
    if (rank != 0) {
      h5::check(H5Sselect_none(space.get()), path, what);
    }
    std::string buf = s;
    buf.resize(std::max<std::size_t>(1, s.size()), '\0');
    h5::check(H5Dwrite(dset.get(), type.get(), space.get(), space.get(), dxpl.get(), buf.data()),
              path, what);
  }

  // Collective attributes (every rank passes the same value).
  template <class T>
  void attr(hid_t obj, const std::string& name, const T& v) {
    const std::string what = "write attribute " + name;
    h5::H5Id space = checked(H5Screate(H5S_SCALAR), H5Sclose, path, what);
    h5::H5Id a = checked(H5Acreate2(obj, name.c_str(), Column<T>::file_type(), space.get(),
                                    H5P_DEFAULT, H5P_DEFAULT),
                         H5Aclose, path, what);
    h5::check(H5Awrite(a.get(), Column<T>::mem_type(), &v), path, what);
  }
  void attr_u64(hid_t obj, const std::string& name, std::uint64_t v) {
    const std::string what = "write attribute " + name;
    h5::H5Id space = checked(H5Screate(H5S_SCALAR), H5Sclose, path, what);
    h5::H5Id a =
        checked(H5Acreate2(obj, name.c_str(), H5T_STD_U64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT),
                H5Aclose, path, what);
    h5::check(H5Awrite(a.get(), H5T_NATIVE_UINT64, &v), path, what);
  }
  void attr_string(hid_t obj, const std::string& name, const std::string& s) {
    const std::string what = "write attribute " + name;
    h5::H5Id type = string_type(s.size(), path);
    h5::H5Id space = checked(H5Screate(H5S_SCALAR), H5Sclose, path, what);
    h5::H5Id a =
        checked(H5Acreate2(obj, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
                H5Aclose, path, what);
    std::string buf = s;
    buf.resize(std::max<std::size_t>(1, s.size()), '\0');
    h5::check(H5Awrite(a.get(), type.get(), buf.data()), path, what);
  }
};

std::string wall_group(std::size_t w) {
  return "/springs/walls/" + std::to_string(w);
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

// ================================================================ content and checksum

namespace {

// Every distributed dataset of a checkpoint, in file order, as (name, row bytes, rows).
// Used by both the writer (on its block) and the reader (on the whole file).
struct DatasetView {
  std::string name;
  const void* data;
  std::size_t row_bytes;
  std::size_t count;   // rows held here
  std::int64_t first;  // global index of the first of them
  std::int64_t total;  // rows in the dataset
};

std::vector<DatasetView> particle_views(const ParticleStore& ps, std::int64_t first,
                                        std::int64_t total) {
  std::vector<DatasetView> v;
#define SBDEM_VIEW_FIELD(type, name, doc) \
  v.push_back({"/particles/" #name, ps.name.data(), sizeof(type), ps.name.size(), first, total});
  SBDEM_PARTICLE_STATE_FIELDS(SBDEM_VIEW_FIELD)
#undef SBDEM_VIEW_FIELD
  return v;
}

// Sum of the row hashes of one view.
std::uint64_t view_sum(const DatasetView& d) {
  DatasetSum s(d.name);
  s.add_rows(d.data, d.row_bytes, d.count, d.first);
  return s.sum;
}

// header + the parts of the first n views (all when n is larger).
std::uint64_t fold(std::uint64_t header, const std::vector<DatasetView>& views,
                   const std::vector<std::uint64_t>& sums, std::size_t n = SIZE_MAX) {
  std::uint64_t total = header;
  for (std::size_t i = 0; i < std::min(n, views.size()); ++i) {
    DatasetSum s(views[i].name);
    s.sum = sums[i];
    total += s.part(views[i].total);
  }
  return total;
}

void add_array_views(std::vector<DatasetView>& v, const std::string& group,
                     const NamedArrays& arrays) {
  for (const auto& [name, values] : arrays)
    v.push_back({group + name, values.data(), sizeof(double), values.size(), 0,
                 static_cast<std::int64_t>(values.size())});
}

}  // namespace

const std::vector<double>* find_array(const NamedArrays& arrays, const std::string& name) {
  for (const auto& [n, v] : arrays)
    if (n == name) return &v;
  return nullptr;
}

namespace {

// Column vectors of a spring archive, for views (kept alive by the caller).
struct SpringColumns {
  std::vector<std::int64_t> lo, hi;
  std::vector<std::int8_t> image;
  std::vector<Vec3> spring;
  std::vector<std::vector<std::int64_t>> wall_id;
  std::vector<std::vector<Vec3>> wall_spring;
};

std::vector<DatasetView> spring_views(const SpringColumns& c, std::int64_t pair_first,
                                      std::int64_t pair_total,
                                      const std::vector<std::int64_t>& wall_first,
                                      const std::vector<std::int64_t>& wall_total) {
  std::vector<DatasetView> v;
  const std::size_t m = c.lo.size();
  v.push_back({"/springs/pairs/lo", c.lo.data(), 8, m, pair_first, pair_total});
  v.push_back({"/springs/pairs/hi", c.hi.data(), 8, m, pair_first, pair_total});
  v.push_back({"/springs/pairs/image", c.image.data(), 1, m, pair_first, pair_total});
  v.push_back({"/springs/pairs/spring", c.spring.data(), 24, m, pair_first, pair_total});
  for (std::size_t w = 0; w < c.wall_id.size(); ++w) {
    const std::size_t k = c.wall_id[w].size();
    v.push_back({wall_group(w) + "/id", c.wall_id[w].data(), 8, k, wall_first[w], wall_total[w]});
    v.push_back(
        {wall_group(w) + "/spring", c.wall_spring[w].data(), 24, k, wall_first[w], wall_total[w]});
  }
  return v;
}

SpringColumns columns_of(const LocalBlock& B) {
  SpringColumns c;
  c.lo = column_of(B.pairs, &PairRec::lo);
  c.hi = column_of(B.pairs, &PairRec::hi);
  c.image = images_of(B.pairs);
  c.spring = column_of(B.pairs, &PairRec::spring);
  for (const auto& w : B.walls) {
    c.wall_id.push_back(column_of(w, &WallRec::id));
    c.wall_spring.push_back(column_of(w, &WallRec::spring));
  }
  return c;
}

SpringColumns columns_of(const ContactHistory& s) {
  SpringColumns c;
  for (std::size_t e = 0; e < s.pairs.keys.size(); ++e) {
    c.lo.push_back(s.pairs.keys[e].lo);
    c.hi.push_back(s.pairs.keys[e].hi);
    c.image.push_back(s.pairs.keys[e].image);
  }
  c.spring = s.pairs.springs;
  for (const auto& w : s.walls) {
    c.wall_id.push_back(w.ids);
    c.wall_spring.push_back(w.springs);
  }
  return c;
}

// All views of a complete (serial) checkpoint.
std::vector<DatasetView> all_views(const Checkpoint& c, const SpringColumns& cols) {
  const auto n = static_cast<std::int64_t>(c.particles.size());
  std::vector<DatasetView> v = particle_views(c.particles, 0, n);
  std::vector<std::int64_t> wall_first(cols.wall_id.size(), 0), wall_total;
  for (const auto& w : cols.wall_id) wall_total.push_back(static_cast<std::int64_t>(w.size()));
  for (DatasetView& d :
       spring_views(cols, 0, static_cast<std::int64_t>(cols.lo.size()), wall_first, wall_total))
    v.push_back(d);
  add_array_views(v, "/protocol/", c.protocol);
  add_array_views(v, "/extra/", c.extra);
  return v;
}

}  // namespace

CheckpointChecksums checkpoint_checksums(const Checkpoint& c) {
  const SpringColumns cols = columns_of(c.springs);
  const std::vector<DatasetView> views = all_views(c, cols);
  std::vector<std::uint64_t> sums;
  for (const DatasetView& d : views) sums.push_back(view_sum(d));
  const auto n = static_cast<std::int64_t>(c.particles.size());
  const auto w = static_cast<std::int64_t>(c.springs.walls.size());
  const std::size_t n_state = views.size() - c.protocol.size() - c.extra.size();
  return {fold(header_hash(c.info, n, w, true), views, sums),
          fold(header_hash(c.info, n, w, false), views, sums, n_state)};
}

// ================================================================ writing

namespace {

void write_layout(Writer& W, const CheckpointInfo& info, std::int64_t n_total, std::size_t n_walls,
                  const SpringColumns& cols, const LocalBlock& B, const NamedArrays& protocol,
                  const NamedArrays& extra, const CheckpointChecksums& checksums) {
  const hid_t f = W.file.get();
  h5::H5Id run = make_group(f, "run", W.path);
  W.attr_string(run.get(), "phase", info.phase);
  W.attr(run.get(), "step", info.step);
  W.attr(run.get(), "time_s", info.time_s);
  W.attr(run.get(), "phase_start_step", info.phase_start_step);
  W.attr(run.get(), "drive_omega_rad_s", info.drive_omega_rad_s);
  W.attr(run.get(), "drive_start_time_s", info.drive_start_time_s);
  W.attr(run.get(), "friction", static_cast<std::uint8_t>(info.friction ? 1 : 0));
  W.attr(run.get(), "n_particles", n_total);
  W.attr(run.get(), "n_walls", static_cast<std::int64_t>(n_walls));
  W.attr_string(run.get(), "scene_file", info.scene_file);
  W.text("/run/scene", info.scene_text);
  h5::H5Id particles = make_group(f, "particles", W.path);
#define SBDEM_WRITE_FIELD(type, name, doc) \
  W.column("/particles/" #name, B.particles.name, n_total, B.first);
  SBDEM_PARTICLE_STATE_FIELDS(SBDEM_WRITE_FIELD)
#undef SBDEM_WRITE_FIELD
  h5::H5Id springs = make_group(f, "springs", W.path);
  h5::H5Id pairs = make_group(f, "/springs/pairs", W.path);
  W.column("/springs/pairs/lo", cols.lo, B.pair_total, B.pair_first);
  W.column("/springs/pairs/hi", cols.hi, B.pair_total, B.pair_first);
  W.column("/springs/pairs/image", cols.image, B.pair_total, B.pair_first);
  W.column("/springs/pairs/spring", cols.spring, B.pair_total, B.pair_first);
  h5::H5Id walls = make_group(f, "/springs/walls", W.path);
  for (std::size_t w = 0; w < n_walls; ++w) {
    h5::H5Id g = make_group(f, wall_group(w), W.path);
    W.column(wall_group(w) + "/id", cols.wall_id[w], B.wall_total[w], B.wall_first[w]);
    W.column(wall_group(w) + "/spring", cols.wall_spring[w], B.wall_total[w], B.wall_first[w]);
  }
  h5::H5Id prot = make_group(f, "protocol", W.path);
  for (const auto& [name, v] : protocol) W.root_array("/protocol/" + name, v);
  h5::H5Id ext = make_group(f, "extra", W.path);
  for (const auto& [name, v] : extra) W.root_array("/extra/" + name, v);
  h5::H5Id root = checked(H5Gopen2(f, "/", H5P_DEFAULT), H5Gclose, W.path, "open /");
  W.attr_string(root.get(), "format", kFormatName);
  W.attr(root.get(), "format_version", static_cast<std::int64_t>(kCheckpointFormatVersion));
  W.attr_string(root.get(), "sbdem_version", info.sbdem_version);
  W.attr_u64(root.get(), "checksum", checksums.file);
  W.attr_u64(root.get(), "state_checksum", checksums.state);
}

// Rank 0: fsync PATH.tmp and rename it onto PATH; the result is agreed over ranks.
void publish(const std::string& tmp, const std::string& path, MPI_Comm comm) {
  std::string error;
  if (rank_of(comm) == 0) {
    const int fd = ::open(tmp.c_str(), O_RDONLY);
    if (fd < 0 || ::fsync(fd) != 0) error = tmp + ": cannot sync: " + std::strerror(errno);
    if (fd >= 0) ::close(fd);
    if (error.empty() && std::rename(tmp.c_str(), path.c_str()) != 0)
      error = "cannot rename " + tmp + " onto " + path + ": " + std::strerror(errno);
  }
  broadcast(error, 0, comm);
  if (!error.empty()) throw std::runtime_error(error);
}

}  // namespace

void write_checkpoint(const std::string& path, MPI_Comm comm, const CheckpointInfo& info_in,
                      const ParticleStore& ps, std::int64_t n_total, const ContactHistory& springs,
                      const NamedArrays& protocol_in, const NamedArrays& extra_in) {
  const int rank = rank_of(comm), nranks = size_of(comm);
  CheckpointInfo info = info_in;
  info.sbdem_version = SBDEM_VERSION;
  const std::uint64_t n_walls = from_rank0(comm, springs.walls.size());

  LocalBlock B;
  B.blocks = {n_total, nranks};
  B.first = B.blocks.first(rank);
  B.count = B.blocks.first(rank + 1) - B.first;
  gather_particles(B, ps, comm);
  gather_springs(B, springs, n_walls, comm);
  agree_on_error(B.error, path, comm);
  const NamedArrays protocol = rank0_arrays(protocol_in, comm);
  const NamedArrays extra = rank0_arrays(extra_in, comm);

  // Checksum: distributed datasets summed over ranks, named arrays from rank 0.
  const SpringColumns cols = columns_of(B);
  std::vector<DatasetView> views = particle_views(B.particles, B.first, n_total);
  for (DatasetView& d : spring_views(cols, B.pair_first, B.pair_total, B.wall_first, B.wall_total))
    views.push_back(d);
  const std::size_t n_distributed = views.size();
  if (rank == 0) {
    add_array_views(views, "/protocol/", protocol);
    add_array_views(views, "/extra/", extra);
  }
  std::vector<std::uint64_t> sums;
  for (const DatasetView& d : views) sums.push_back(view_sum(d));
  sums.resize(n_distributed + protocol.size() + extra.size(), 0);
  sum_in_place(comm, sums);
  views.resize(n_distributed);
  add_array_views(views, "/protocol/", protocol);
  add_array_views(views, "/extra/", extra);
  const auto w = static_cast<std::int64_t>(n_walls);
  const CheckpointChecksums checksums{
      fold(header_hash(info, n_total, w, true), views, sums),
      fold(header_hash(info, n_total, w, false), views, sums, n_distributed)};

  h5::silence_errors();
  const std::string tmp = path + ".tmp";
  {
    Writer W{tmp, comm, rank, {}, {}};
    W.open();
    write_layout(W, info, n_total, n_walls, cols, B, protocol, extra, checksums);
    W.dxpl.reset();
    h5::check(W.file.reset(), tmp, "close the file");
  }
  publish(tmp, path, comm);
}

// ================================================================ reading

namespace {

struct Reader {
  std::string path;
  h5::H5Id file;

  [[noreturn]] void bad(const std::string& what) const {
    throw std::runtime_error(path + ": " + what);
  }
  bool exists(const std::string& name) const {
    // Check each prefix so a missing group is not an HDF5 error.
    std::size_t pos = 0;
    while ((pos = name.find('/', pos + 1)) != std::string::npos)
      if (H5Lexists(file.get(), name.substr(0, pos).c_str(), H5P_DEFAULT) <= 0) return false;
    return H5Lexists(file.get(), name.c_str(), H5P_DEFAULT) > 0;
  }
  h5::H5Id dataset(const std::string& name) const {
    if (!exists(name)) bad("missing dataset " + name + " (truncated or not a checkpoint?)");
    return checked(H5Dopen2(file.get(), name.c_str(), H5P_DEFAULT), H5Dclose, path,
                   "open dataset " + name);
  }
  std::vector<hsize_t> dims(hid_t dset, const std::string& name) const {
    h5::H5Id space = checked(H5Dget_space(dset), H5Sclose, path, "query the shape of " + name);
    const int rank = h5::check(H5Sget_simple_extent_ndims(space.get()), path, "query " + name);
    std::vector<hsize_t> d(static_cast<std::size_t>(rank));
    h5::check(H5Sget_simple_extent_dims(space.get(), d.data(), nullptr), path, "query " + name);
    return d;
  }
  // Whole dataset of rows x ncomp; rows < 0: any number of rows (returned in rows_out).
  template <class T>
  std::vector<T> column(const std::string& name, std::int64_t rows, const std::string& why) const {
    h5::H5Id dset = dataset(name);
    const std::vector<hsize_t> d = dims(dset.get(), name);
    const bool ok = rows < 0 ? (d.size() == shape_of(0, Column<T>::ncomp).size() &&
                                (Column<T>::ncomp == 1 || d[1] == 3))
                             : d == shape_of(rows, Column<T>::ncomp);
    if (!ok) {
      std::string want = rows < 0 ? (Column<T>::ncomp == 1 ? "(M,)" : "(M, 3)")
                                  : shape_text(shape_of(rows, Column<T>::ncomp));
      bad(name + " has shape " + shape_text(d) + ", expected " + want + why);
    }
    std::vector<T> out(static_cast<std::size_t>(d[0]));
    if (!out.empty())
      h5::check(
          H5Dread(dset.get(), Column<T>::mem_type(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()),
          path, "read " + name);
    return out;
  }
  std::string text(const std::string& name) const {
    h5::H5Id dset = dataset(name);
    h5::H5Id type = checked(H5Dget_type(dset.get()), H5Tclose, path, "read " + name);
    if (H5Tget_class(type.get()) != H5T_STRING || H5Tis_variable_str(type.get()) != 0)
      bad(name + " is not a fixed-length string");
    std::string buf(H5Tget_size(type.get()), '\0');
    h5::check(H5Dread(dset.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()), path,
              "read " + name);
    return buf.substr(0, buf.find('\0'));
  }
  h5::H5Id attribute(const std::string& object, const std::string& name) const {
    if (object != "/" && !exists(object)) bad("missing group " + object);
    if (H5Aexists_by_name(file.get(), object.c_str(), name.c_str(), H5P_DEFAULT) <= 0)
      bad("missing attribute " + object + "@" + name + " (not an sbdem checkpoint?)");
    return checked(
        H5Aopen_by_name(file.get(), object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT),
        H5Aclose, path, "open attribute " + object + "@" + name);
  }
  template <class T>
  T attr(const std::string& object, const std::string& name, hid_t mem_type) const {
    h5::H5Id a = attribute(object, name);
    h5::H5Id space = checked(H5Aget_space(a.get()), H5Sclose, path, "read " + object + "@" + name);
    if (H5Sget_simple_extent_npoints(space.get()) != 1)
      bad(object + "@" + name + " is not a scalar");
    T v{};
    h5::check(H5Aread(a.get(), mem_type, &v), path, "read attribute " + object + "@" + name);
    return v;
  }
  std::string attr_string(const std::string& object, const std::string& name) const {
    h5::H5Id a = attribute(object, name);
    h5::H5Id type = checked(H5Aget_type(a.get()), H5Tclose, path, "read " + object + "@" + name);
    if (H5Tget_class(type.get()) != H5T_STRING || H5Tis_variable_str(type.get()) != 0)
      bad(object + "@" + name + " is not a fixed-length string");
    std::string buf(H5Tget_size(type.get()), '\0');
    h5::check(H5Aread(a.get(), type.get(), buf.data()), path, "read " + object + "@" + name);
    return buf.substr(0, buf.find('\0'));
  }
  // Links of a group in creation order.
  std::vector<std::string> members(const std::string& group) const {
    if (!exists(group)) bad("missing group " + group);
    h5::H5Id g =
        checked(H5Gopen2(file.get(), group.c_str(), H5P_DEFAULT), H5Gclose, path, "open " + group);
    H5G_info_t gi;
    h5::check(H5Gget_info(g.get(), &gi), path, "list " + group);
    std::vector<std::string> out;
    for (hsize_t i = 0; i < gi.nlinks; ++i) {
      const ssize_t len = h5::check(H5Lget_name_by_idx(g.get(), ".", H5_INDEX_CRT_ORDER,
                                                       H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT),
                                    path, "list " + group);
      std::string name(static_cast<std::size_t>(len) + 1, '\0');
      h5::check(H5Lget_name_by_idx(g.get(), ".", H5_INDEX_CRT_ORDER, H5_ITER_INC, i, name.data(),
                                   name.size(), H5P_DEFAULT),
                path, "list " + group);
      name.resize(static_cast<std::size_t>(len));
      out.push_back(name);
    }
    return out;
  }
  NamedArrays arrays(const std::string& group) const {
    NamedArrays out;
    for (const std::string& name : members(group))
      out.emplace_back(name, column<double>(group + "/" + name, -1, ""));
    return out;
  }
};

void read_header(const Reader& R, Checkpoint& c, std::int64_t& n, std::int64_t& n_walls) {
  if (R.attr_string("/", "format") != kFormatName)
    R.bad("not an sbdem checkpoint (/@format is not \"" + std::string(kFormatName) + "\")");
  const auto version = R.attr<std::int64_t>("/", "format_version", H5T_NATIVE_INT64);
  if (version != kCheckpointFormatVersion)
    R.bad("checkpoint format version " + std::to_string(version) + "; this sbdem reads version " +
          std::to_string(kCheckpointFormatVersion));
  c.checksums.file = R.attr<std::uint64_t>("/", "checksum", H5T_NATIVE_UINT64);
  c.checksums.state = R.attr<std::uint64_t>("/", "state_checksum", H5T_NATIVE_UINT64);
  CheckpointInfo& i = c.info;
  i.sbdem_version = R.attr_string("/", "sbdem_version");
  i.phase = R.attr_string("/run", "phase");
  i.step = R.attr<std::int64_t>("/run", "step", H5T_NATIVE_INT64);
  i.time_s = R.attr<double>("/run", "time_s", H5T_NATIVE_DOUBLE);
  i.phase_start_step = R.attr<std::int64_t>("/run", "phase_start_step", H5T_NATIVE_INT64);
  i.drive_omega_rad_s = R.attr<double>("/run", "drive_omega_rad_s", H5T_NATIVE_DOUBLE);
  i.drive_start_time_s = R.attr<double>("/run", "drive_start_time_s", H5T_NATIVE_DOUBLE);
  i.friction = R.attr<std::uint8_t>("/run", "friction", H5T_NATIVE_UINT8) != 0;
  i.scene_file = R.attr_string("/run", "scene_file");
  i.scene_text = R.text("/run/scene");
  n = R.attr<std::int64_t>("/run", "n_particles", H5T_NATIVE_INT64);
  n_walls = R.attr<std::int64_t>("/run", "n_walls", H5T_NATIVE_INT64);
  if (n < 0 || n_walls < 0 || n_walls > 1000000)
    R.bad("/run@n_particles or /run@n_walls is invalid");
}

void read_particles(const Reader& R, std::int64_t n, ParticleStore& ps) {
  const std::string why = " (N = " + std::to_string(n) + " from /run@n_particles)";
#define SBDEM_READ_FIELD(type, name, doc) ps.name = R.column<type>("/particles/" #name, n, why);
  SBDEM_PARTICLE_STATE_FIELDS(SBDEM_READ_FIELD)
#undef SBDEM_READ_FIELD
  ps.force.assign(ps.id.size(), Vec3{});
  ps.torque = ps.velocity_pred = ps.angular_velocity_pred = ps.force;
  ps.n_owned = ps.id.size();
  for (std::int64_t k = 0; k < n; ++k)
    if (ps.id[static_cast<std::size_t>(k)] != k)
      R.bad("/particles/id row " + std::to_string(k) + " holds id " +
            std::to_string(ps.id[static_cast<std::size_t>(k)]) + " (rows must be in id order)");
}

void read_springs(const Reader& R, std::int64_t n, std::int64_t n_walls, ContactHistory& s) {
  const auto lo = R.column<std::int64_t>("/springs/pairs/lo", -1, "");
  const auto m = static_cast<std::int64_t>(lo.size());
  const std::string why = " (M = " + std::to_string(m) + " from /springs/pairs/lo)";
  const auto hi = R.column<std::int64_t>("/springs/pairs/hi", m, why);
  const auto image = R.column<std::int8_t>("/springs/pairs/image", m, why);
  s.pairs.springs = R.column<Vec3>("/springs/pairs/spring", m, why);
  for (std::size_t e = 0; e < lo.size(); ++e) {
    const PairKey k{lo[e], hi[e], image[e]};
    if (k.lo < 0 || k.hi >= n || k.lo >= k.hi || k.image < -1 || k.image > 1)
      R.bad("/springs/pairs row " + std::to_string(e) + " has an invalid key");
    if (e > 0 && !(s.pairs.keys.back() < k))
      R.bad("/springs/pairs is not sorted by key at row " + std::to_string(e));
    s.pairs.keys.push_back(k);
  }
  s.walls.resize(static_cast<std::size_t>(n_walls));
  for (std::size_t w = 0; w < s.walls.size(); ++w) {
    WallSpringArchive& a = s.walls[w];
    a.ids = R.column<std::int64_t>(wall_group(w) + "/id", -1, "");
    const auto k = static_cast<std::int64_t>(a.ids.size());
    a.springs = R.column<Vec3>(wall_group(w) + "/spring", k, " (from " + wall_group(w) + "/id)");
    for (std::size_t e = 0; e < a.ids.size(); ++e)
      if (a.ids[e] < 0 || a.ids[e] >= n || (e > 0 && a.ids[e] <= a.ids[e - 1]))
        R.bad(wall_group(w) + "/id row " + std::to_string(e) + " is out of range or order");
  }
}

}  // namespace

Checkpoint read_checkpoint(const std::string& path) {
  h5::silence_errors();
  Checkpoint c;
  c.path = path;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw std::runtime_error(path + ": no such file");
  if (std::filesystem::is_directory(path, ec))
    throw std::runtime_error(path + ": is a directory, not a checkpoint file");
  Reader R{path, {}};
  {
    h5::H5Id fapl = checked(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, path, "open the file");
    h5::check(H5Pset_file_locking(fapl.get(), true, true), path, "open the file");
    const hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl.get());
    if (id < 0) {
      std::string detail;
      H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, h5::keep_innermost, &detail);
      H5Eclear2(H5E_DEFAULT);
      throw std::runtime_error(path + ": cannot open as an HDF5 checkpoint (missing, truncated " +
                               "or corrupt file)" + (detail.empty() ? "" : ": " + detail));
    }
    R.file = h5::H5Id(id, H5Fclose);
  }
  std::int64_t n = 0, n_walls = 0;
  read_header(R, c, n, n_walls);
  read_particles(R, n, c.particles);
  read_springs(R, n, n_walls, c.springs);
  c.protocol = R.arrays("/protocol");
  c.extra = R.arrays("/extra");
  const CheckpointChecksums computed = checkpoint_checksums(c);
  if (computed.file != c.checksums.file || computed.state != c.checksums.state) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "checksum mismatch (stored %016llx, computed %016llx)",
                  static_cast<unsigned long long>(c.checksums.file),
                  static_cast<unsigned long long>(computed.file));
    R.bad(std::string(buf) + ": the file is corrupt");
  }
  return c;
}

}  // namespace sbdem
