// Reading a checkpoint (layout in sbdem/io/checkpoint.hpp), serially on any rank: the format
// and version first, then every dataset opened, its shape checked against N (from
// /run@n_particles) or its key count, read whole, and the content checked (ids in row order,
// spring keys valid and sorted), and last the checksum recomputed; anything wrong throws
// std::runtime_error naming the file and what is wrong.
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include "../h5/h5.hpp"
#include "checksum.hpp"

namespace sbdem {

namespace checkpoint_io {
namespace {

using h5::H5Id;

struct Reader {
  h5::File file;

  [[noreturn]] void bad(const std::string& what) const {
    throw std::runtime_error(file.path() + ": " + what);
  }
  H5Id dataset(const std::string& name) const {
    if (!h5::exists(file.id(), name))
      bad("missing dataset " + name + " (truncated or not a checkpoint?)");
    return h5::open_dataset(file, file.id(), name);
  }
  // Whole dataset of rows of T; rows < 0: any number of rows.
  template <class T>
  std::vector<T> column(const std::string& name, std::int64_t rows, const std::string& why) const {
    H5Id dset = dataset(name);
    const std::vector<hsize_t> d = h5::dims_of(file, dset.get(), name);
    constexpr bool vector = h5::Type<T>::components > 1;
    const bool ok = rows < 0 ? d.size() == h5::rows_shape<T>(0).size() && (!vector || d[1] == 3)
                             : d == h5::rows_shape<T>(rows);
    if (!ok) {
      const std::string want =
          rows < 0 ? (vector ? "(M, 3)" : "(M,)") : h5::shape_text(h5::rows_shape<T>(rows));
      bad(name + " has shape " + h5::shape_text(d) + ", expected " + want + why);
    }
    return h5::read_all<T>(file, dset.get(), name);
  }
  H5Id attribute(const std::string& object, const std::string& name) const {
    if (object != "/" && !h5::exists(file.id(), object)) bad("missing group " + object);
    if (!h5::has_attr(file.id(), object, name))
      bad("missing attribute " + object + "@" + name + " (not an sbdem checkpoint?)");
    return h5::open_attr(file, file.id(), object, name);
  }
  template <class T>
  T attr(const std::string& object, const std::string& name) const {
    H5Id a = attribute(object, name);
    const std::vector<T> v = h5::read_attr<T>(file, a.get(), object + "@" + name);
    if (v.size() != 1) bad(object + "@" + name + " is not a scalar");
    return v[0];
  }
  std::string attr_string(const std::string& object, const std::string& name) const {
    H5Id a = attribute(object, name);
    return h5::read_strings_attr(file, a.get(), object + "@" + name).at(0);
  }
  std::string text(const std::string& name) const {
    dataset(name);  // present
    return h5::read_string_dataset(file, name);
  }
  NamedArrays arrays(const std::string& group) const {
    if (!h5::exists(file.id(), group)) bad("missing group " + group);
    H5Id g = h5::open_group(file, file.id(), group);
    NamedArrays out;
    for (const std::string& name : h5::link_names(file, g.get(), h5::Order::creation))
      out.emplace_back(name, column<double>(group + "/" + name, -1, ""));
    return out;
  }
};

void read_header(const Reader& R, Checkpoint& c, std::int64_t& n, std::int64_t& n_walls) {
  if (R.attr_string("/", "format") != kFormatName)
    R.bad("not an sbdem checkpoint (/@format is not \"" + std::string(kFormatName) + "\")");
  const auto version = R.attr<std::int64_t>("/", "format_version");
  if (version != kCheckpointFormatVersion)
    R.bad("checkpoint format version " + std::to_string(version) + "; this sbdem reads version " +
          std::to_string(kCheckpointFormatVersion));
  c.checksums.file = R.attr<std::uint64_t>("/", "checksum");
  c.checksums.state = R.attr<std::uint64_t>("/", "state_checksum");
  CheckpointInfo& i = c.info;
  i.sbdem_version = R.attr_string("/", "sbdem_version");
  i.phase = R.attr_string("/run", "phase");
  i.step = R.attr<std::int64_t>("/run", "step");
  i.time_s = R.attr<double>("/run", "time_s");
  i.phase_start_step = R.attr<std::int64_t>("/run", "phase_start_step");
  i.drive_omega_rad_s = R.attr<double>("/run", "drive_omega_rad_s");
  i.drive_start_time_s = R.attr<double>("/run", "drive_start_time_s");
  i.friction = R.attr<std::uint8_t>("/run", "friction") != 0;
  i.scene_file = R.attr_string("/run", "scene_file");
  i.scene_text = R.text("/run/scene");
  n = R.attr<std::int64_t>("/run", "n_particles");
  n_walls = R.attr<std::int64_t>("/run", "n_walls");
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

// The rolling angles (a run with rolling resistance wrote them; an older or rolling-free
// checkpoint has none: ContactHistory::rolling stays false, and a run with rolling refuses it).
void read_pair_springs(const Reader& R, std::int64_t n, SpringArchive& s, bool rolling) {
  const auto lo = R.column<std::int64_t>("/springs/pairs/lo", -1, "");
  const auto m = static_cast<std::int64_t>(lo.size());
  const std::string why = " (M = " + std::to_string(m) + " from /springs/pairs/lo)";
  const auto hi = R.column<std::int64_t>("/springs/pairs/hi", m, why);
  const auto image = R.column<std::int8_t>("/springs/pairs/image", m, why);
  s.springs = R.column<Vec3>("/springs/pairs/spring", m, why);
  if (rolling) s.rolling = R.column<Vec3>("/springs/pairs/rolling", m, why);
  for (std::size_t e = 0; e < lo.size(); ++e) {
    const PairKey k{lo[e], hi[e], image[e]};
    if (k.lo < 0 || k.hi >= n || k.lo >= k.hi || k.image < -1 || k.image > 1)
      R.bad("/springs/pairs row " + std::to_string(e) + " has an invalid key");
    if (e > 0 && !(s.keys.back() < k))
      R.bad("/springs/pairs is not sorted by key at row " + std::to_string(e));
    s.keys.push_back(k);
  }
}

void read_springs(const Reader& R, std::int64_t n, std::int64_t n_walls, ContactHistory& s) {
  s.rolling = h5::exists(R.file.id(), "/springs/pairs/rolling");
  read_pair_springs(R, n, s.pairs, s.rolling);
  s.walls.resize(static_cast<std::size_t>(n_walls));
  for (std::size_t w = 0; w < s.walls.size(); ++w) {
    WallSpringArchive& a = s.walls[w];
    a.ids = R.column<std::int64_t>(wall_group(w) + "/id", -1, "");
    const auto k = static_cast<std::int64_t>(a.ids.size());
    a.springs = R.column<Vec3>(wall_group(w) + "/spring", k, " (from " + wall_group(w) + "/id)");
    if (s.rolling)
      a.rolling = R.column<Vec3>(wall_group(w) + "/rolling", k, " (from " + wall_group(w) + "/id)");
    for (std::size_t e = 0; e < a.ids.size(); ++e)
      if (a.ids[e] < 0 || a.ids[e] >= n || (e > 0 && a.ids[e] <= a.ids[e - 1]))
        R.bad(wall_group(w) + "/id row " + std::to_string(e) + " is out of range or order");
  }
}

h5::File open_checkpoint(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw std::runtime_error(path + ": no such file");
  if (std::filesystem::is_directory(path, ec))
    throw std::runtime_error(path + ": is a directory, not a checkpoint file");
  std::optional<h5::File> f = h5::File::try_open(path, h5::Access::read, {.file_lock = true});
  if (!f) {
    const std::string detail = h5::innermost_message();
    throw std::runtime_error(path + ": cannot open as an HDF5 checkpoint (missing, truncated " +
                             "or corrupt file)" + (detail.empty() ? "" : ": " + detail));
  }
  return std::move(*f);
}

}  // namespace
}  // namespace checkpoint_io

const std::vector<double>* find_array(const NamedArrays& arrays, const std::string& name) {
  for (const auto& [n, v] : arrays)
    if (n == name) return &v;
  return nullptr;
}

Checkpoint read_checkpoint(const std::string& path) {
  using namespace checkpoint_io;
  h5::silence_errors();
  Checkpoint c;
  c.path = path;
  const Reader R{open_checkpoint(path)};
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
