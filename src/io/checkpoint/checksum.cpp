// Checkpoint checksums (checksum.hpp): FNV-1a 64 over bytes, the splitmix64 finaliser to mix
// each row's hash before the order-free sum. The bytes are the in-memory ones, which must be
// the file's little-endian ones.
#include "checksum.hpp"

#include <algorithm>
#include <bit>
#include <string>
#include <type_traits>

namespace sbdem {

static_assert(std::endian::native == std::endian::little,
              "checksums hash the in-memory bytes, which must be the file's little-endian ones");
static_assert(sizeof(Vec3) == 3 * sizeof(double));

namespace checkpoint_io {
namespace {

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

}  // namespace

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

std::uint64_t view_sum(const DatasetView& d) {
  DatasetSum s(d.name);
  s.add_rows(d.data, d.row_bytes, d.count, d.first);
  return s.sum;
}

std::uint64_t fold(std::uint64_t header, const std::vector<DatasetView>& views,
                   const std::vector<std::uint64_t>& sums, std::size_t n) {
  std::uint64_t total = header;
  for (std::size_t i = 0; i < std::min(n, views.size()); ++i) {
    DatasetSum s(views[i].name);
    s.sum = sums[i];
    total += s.part(views[i].total);
  }
  return total;
}

}  // namespace checkpoint_io

CheckpointChecksums checkpoint_checksums(const Checkpoint& c) {
  using namespace checkpoint_io;
  const SpringColumns cols = columns_of(c.springs);
  const auto n = static_cast<std::int64_t>(c.particles.size());
  std::vector<DatasetView> views = particle_views(c.particles, 0, n);
  std::vector<std::int64_t> wall_first(cols.wall_id.size(), 0), wall_total;
  for (const auto& w : cols.wall_id) wall_total.push_back(static_cast<std::int64_t>(w.size()));
  for (DatasetView& d :
       spring_views(cols, 0, static_cast<std::int64_t>(cols.lo.size()), wall_first, wall_total))
    views.push_back(d);
  const std::size_t n_state = views.size();
  add_array_views(views, "/protocol/", c.protocol);
  add_array_views(views, "/extra/", c.extra);
  std::vector<std::uint64_t> sums;
  for (const DatasetView& d : views) sums.push_back(view_sum(d));
  const auto w = static_cast<std::int64_t>(c.springs.walls.size());
  return {fold(header_hash(c.info, n, w, true), views, sums),
          fold(header_hash(c.info, n, w, false), views, sums, n_state)};
}

}  // namespace sbdem
