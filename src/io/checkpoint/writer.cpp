// Writing a checkpoint (layout in sbdem/io/checkpoint.hpp): (1) each rank gathers its block of
// ids (block.hpp) and any problem on any rank is agreed before HDF5 is touched; (2) the
// partial checksums of the blocks are summed over ranks; (3) the file PATH.tmp is created
// collectively and each distributed dataset written as one hyperslab per rank (the named
// arrays and the scene text by rank 0); (4) close, then rank 0 syncs PATH.tmp and renames it
// onto PATH, so a crash at any moment leaves the previous PATH intact. A write that fails on
// any rank (a full disk) is agreed by the HDF5 layer: every rank throws RunFailure at the same
// call, PATH.tmp is removed and PATH is the last good checkpoint.
#include <fcntl.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "../h5/h5.hpp"
#include "block.hpp"
#include "checksum.hpp"
#include "sbdem/core/error.hpp"
#include "sbdem/domain/collective.hpp"

#ifndef SBDEM_VERSION
#define SBDEM_VERSION "unknown"
#endif

namespace sbdem {

namespace checkpoint_io {
namespace {

// The collective writes of one checkpoint file.
struct Writer {
  h5::File file;  // PATH.tmp, opened by every rank
  int rank = 0;

  // Dataset name of rows of T; this rank writes v as rows [first, first + v.size()).
  template <class T>
  void column(const std::string& name, const std::vector<T>& v, std::int64_t total,
              std::int64_t first) {
    const h5::H5Id dset = h5::create_dataset(file, file.id(), name, h5::Type<T>::file(),
                                             h5::Layout{.dims = h5::rows_shape<T>(total)});
    if (total == 0) return;  // nothing to write (and no storage to write to), on every rank
    h5::Block b{h5::rows_shape<T>(first), h5::rows_shape<T>(static_cast<std::int64_t>(v.size()))};
    if (b.start.size() > 1) b.start[1] = 0;
    h5::write_block(file, dset.get(), h5::Type<T>::memory(), b, v.data(), "write " + name);
  }
  // A named array, written by rank 0.
  void root_array(const std::string& name, const std::vector<double>& v) {
    static const std::vector<double> none;
    const auto n = static_cast<std::int64_t>(v.size());
    column(name, rank == 0 ? v : none, n, 0);
  }
  template <class T>
  void attr(hid_t obj, const std::string& name, const T& v) {
    h5::write_attr(file, obj, name, v);
  }
  void attr_string(hid_t obj, const std::string& name, const std::string& s) {
    h5::write_string_attr(file, obj, name, s, h5::Pad::nullpad);
  }
  // Groups remember the creation order of their links (named arrays keep their order).
  h5::H5Id group(const std::string& name) { return h5::make_group(file, file.id(), name, true); }
};

void write_run(Writer& W, const CheckpointInfo& info, std::int64_t n_total, std::size_t n_walls) {
  h5::H5Id run = W.group("run");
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
  h5::write_string_dataset(W.file, W.file.id(), "/run/scene", info.scene_text, h5::Pad::nullpad,
                           W.rank == 0);
}

void write_springs(Writer& W, std::size_t n_walls, const SpringColumns& cols, const LocalBlock& B) {
  h5::H5Id springs = W.group("springs");
  h5::H5Id pairs = W.group("/springs/pairs");
  W.column("/springs/pairs/lo", cols.lo, B.pair_total, B.pair_first);
  W.column("/springs/pairs/hi", cols.hi, B.pair_total, B.pair_first);
  W.column("/springs/pairs/image", cols.image, B.pair_total, B.pair_first);
  W.column("/springs/pairs/spring", cols.spring, B.pair_total, B.pair_first);
  if (cols.rolling)
    W.column("/springs/pairs/rolling", cols.rolling_angle, B.pair_total, B.pair_first);
  h5::H5Id walls = W.group("/springs/walls");
  for (std::size_t w = 0; w < n_walls; ++w) {
    h5::H5Id g = W.group(wall_group(w));
    W.column(wall_group(w) + "/id", cols.wall_id[w], B.wall_total[w], B.wall_first[w]);
    W.column(wall_group(w) + "/spring", cols.wall_spring[w], B.wall_total[w], B.wall_first[w]);
    if (cols.rolling)
      W.column(wall_group(w) + "/rolling", cols.wall_rolling[w], B.wall_total[w], B.wall_first[w]);
  }
}

void write_layout(Writer& W, const CheckpointInfo& info, std::int64_t n_total, std::size_t n_walls,
                  const SpringColumns& cols, const LocalBlock& B, const NamedArrays& protocol,
                  const NamedArrays& extra, const CheckpointChecksums& checksums) {
  write_run(W, info, n_total, n_walls);
  h5::H5Id particles = W.group("particles");
#define SBDEM_WRITE_FIELD(type, name, doc) \
  W.column("/particles/" #name, B.particles.name, n_total, B.first);
  SBDEM_PARTICLE_STATE_FIELDS(SBDEM_WRITE_FIELD)
#undef SBDEM_WRITE_FIELD
  write_springs(W, n_walls, cols, B);
  h5::H5Id prot = W.group("protocol");
  for (const auto& [name, v] : protocol) W.root_array("/protocol/" + name, v);
  h5::H5Id ext = W.group("extra");
  for (const auto& [name, v] : extra) W.root_array("/extra/" + name, v);
  h5::H5Id root = h5::open_group(W.file, W.file.id(), "/");
  W.attr_string(root.get(), "format", kFormatName);
  W.attr(root.get(), "format_version", static_cast<std::int64_t>(kCheckpointFormatVersion));
  W.attr_string(root.get(), "sbdem_version", info.sbdem_version);
  W.attr(root.get(), "checksum", checksums.file);
  W.attr(root.get(), "state_checksum", checksums.state);
}

// Collective: the checksums of what the ranks write (distributed datasets summed over ranks,
// named arrays from rank 0).
CheckpointChecksums block_checksums(const CheckpointInfo& info, std::int64_t n_total,
                                    std::int64_t n_walls, const LocalBlock& B,
                                    const SpringColumns& cols, const NamedArrays& protocol,
                                    const NamedArrays& extra, MPI_Comm comm) {
  std::vector<DatasetView> views = particle_views(B.particles, B.first, n_total);
  for (DatasetView& d : spring_views(cols, B.pair_first, B.pair_total, B.wall_first, B.wall_total))
    views.push_back(d);
  const std::size_t n_distributed = views.size();
  if (rank_of(comm) == 0) {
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
  return {fold(header_hash(info, n_total, n_walls, true), views, sums),
          fold(header_hash(info, n_total, n_walls, false), views, sums, n_distributed)};
}

// Collective: a checkpoint is not begun where it cannot fit. Rank 0 compares the free space of
// the file's directory with the size of the checkpoint it replaces (plus 5 % and 256 KiB; the
// first checkpoint is not checked): a full disk found before the write leaves nothing
// half-written, and HDF5 does not always recover from a write that fails in its metadata (its
// exit then crashes after MPI_Finalize).
void check_room(const std::string& path, const std::string& tmp, MPI_Comm comm) {
  std::string error;
  struct stat last {};
  if (rank_of(comm) == 0 && ::stat(path.c_str(), &last) == 0) {
    const std::size_t slash = path.rfind('/');
    const std::string dir = slash == std::string::npos ? "." : path.substr(0, slash + 1);
    struct statvfs fs {};
    const auto need = static_cast<long long>(1.05 * static_cast<double>(last.st_size)) + 262144;
    if (::statvfs(dir.c_str(), &fs) == 0) {
      const auto free_bytes = static_cast<long long>(fs.f_bavail * fs.f_frsize);
      if (free_bytes < need)
        error = tmp + ": not written (a checkpoint needs about " + std::to_string(need) +
                " bytes: the last one's size and a margin); no space left on the device: " +
                std::to_string(free_bytes) + " bytes free in " + dir;
    }
  }
  broadcast(error, 0, comm);
  if (!error.empty()) throw RunFailure(error);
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
  if (!error.empty()) {
    if (rank_of(comm) == 0) std::remove(tmp.c_str());
    throw RunFailure(error);
  }
}

}  // namespace
}  // namespace checkpoint_io

void write_checkpoint(const std::string& path, MPI_Comm comm, const CheckpointInfo& info_in,
                      const ParticleStore& ps, std::int64_t n_total, const ContactHistory& springs,
                      const NamedArrays& protocol_in, const NamedArrays& extra_in) {
  using namespace checkpoint_io;
  CheckpointInfo info = info_in;
  info.sbdem_version = SBDEM_VERSION;
  const std::uint64_t n_walls = from_rank0(comm, springs.walls.size());
  const LocalBlock B = gather_block(ps, n_total, springs, n_walls, comm);
  agree_on_error(B.error, path, comm);
  const NamedArrays protocol = rank0_arrays(protocol_in, comm);
  const NamedArrays extra = rank0_arrays(extra_in, comm);
  const SpringColumns cols = columns_of(B);
  const CheckpointChecksums checksums = block_checksums(
      info, n_total, static_cast<std::int64_t>(n_walls), B, cols, protocol, extra, comm);

  h5::silence_errors();
  const std::string tmp = path + ".tmp";
  check_room(path, tmp, comm);
  try {
    Writer W{h5::File::create_parallel(tmp, comm), rank_of(comm)};
    write_layout(W, info, n_total, n_walls, cols, B, protocol, extra, checksums);
    h5::check(W.file.close(), tmp, "close the file");
  } catch (const RunFailure&) {  // agreed on every rank (a full disk): PATH stays as it was
    if (rank_of(comm) == 0) std::remove(tmp.c_str());
    throw;
  }
  publish(tmp, path, comm);
}

}  // namespace sbdem
