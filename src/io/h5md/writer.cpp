// Writing particles.h5 with parallel HDF5 (layout in sbdem/io/h5md.hpp). Creating a file:
// rank 0 alone creates the whole structure (layout.cpp), then every rank opens it with the
// MPI-IO driver; appending (a continued run) opens an existing file the same way and drops
// its snapshots from the continued run's first step on.
// Writing a snapshot: (1) sort the owned particles by id and check, with one census over the
// ranks (domain/), that the ranks together own each id 0..N-1 once; (2) send each particle,
// as one row, to the rank whose block of rows holds its id (rank r of P writes the ids
// [N r / P, N (r+1) / P); domain/'s id-block routing); (3) extend every time-dependent
// dataset by one snapshot (collective); (4) for each element write the block as one
// hyperslab in one collective write (an empty block selects nothing); the constant elements
// (radius, id, mass) only at the file's first snapshot; (5) rank 0 writes step and time;
// (6) every rank creates, with identical arguments, the snapshot's views /xdmf/NAME_T
// (virtual datasets: metadata only; parallel HDF5 1.10.8 creates them collectively); (7)
// flush, then rank 0 rewrites the XDMF sidecar (xdmf.cpp).
// Why blocks: a rank writing its own rows needs one hyperslab per run of consecutive ids,
// and ids are scattered over the ranks (always, after migration). HDF5 1.10 builds a union
// of k hyperslabs in worse than O(k^2) time (16000 runs: 6 s), and even as a point
// selection MPI-IO then writes 8-byte pieces: 1e6 particles scattered over 2 ranks took
// 16 s per snapshot that way, about 1 s as blocks, the same as for contiguous ownership.
#include <algorithm>
#include <cstdlib>
#include <numeric>
#include <stdexcept>
#include <utility>

#include "../xml_text.hpp"
#include "layout.hpp"
#include "sbdem/core/error.hpp"
#include "sbdem/domain/collective.hpp"
#include "sbdem/domain/id_blocks.hpp"
#include "sbdem/io/h5md.hpp"
#include "sbdem/io/json.hpp"
#include "xdmf.hpp"

namespace sbdem {

namespace h5md_io {
namespace {

// One particle as written to the file; sent between ranks as bytes.
struct SnapshotRow {
  std::int64_t id = 0;
  double value[11] = {};  // position xyz (m), velocity xyz (m/s), angular velocity (rad/s),
                          // radius (m), mass (kg): the float64 elements at their offset
  std::int8_t species = 0;
};

// The owned particles of one rank in id order, with what the ownership check needs.
struct OwnedLayout {
  std::vector<std::size_t> order;  // local indices sorted by id
  std::int64_t n_bad = 0;          // ids out of [0, N) or repeated on this rank
  std::uint64_t id_sum = 0;        // sum of ids and of squared ids, modulo 2^64 (a checksum
  std::uint64_t id_sq_sum = 0;     // that catches an id owned by two ranks)
};

OwnedLayout owned_layout(const ParticleStore& store, std::int64_t n_total) {
  OwnedLayout L;
  L.order.resize(store.n_owned);
  std::iota(L.order.begin(), L.order.end(), std::size_t{0});
  std::sort(L.order.begin(), L.order.end(),
            [&](std::size_t a, std::size_t b) { return store.id[a] < store.id[b]; });
  std::int64_t prev = -1;
  for (const std::size_t k : L.order) {
    const std::int64_t id = store.id[k];
    if (id < 0 || id >= n_total || id == prev) ++L.n_bad;
    L.id_sum += static_cast<std::uint64_t>(id);
    L.id_sq_sum += static_cast<std::uint64_t>(id) * static_cast<std::uint64_t>(id);
    prev = id;
  }
  return L;
}

std::vector<SnapshotRow> owned_rows(const ParticleStore& store,
                                    const std::vector<std::size_t>& order) {
  std::vector<SnapshotRow> rows(order.size());
  for (std::size_t i = 0; i < order.size(); ++i) {
    const std::size_t k = order[i];
    const Vec3 x = store.position[k], v = store.velocity[k], w = store.angular_velocity[k];
    SnapshotRow& row = rows[i];
    row.id = store.id[k];
    const double values[11] = {
        x.x, x.y, x.z, v.x, v.y, v.z, w.x, w.y, w.z, store.radius[k], store.mass[k]};
    std::copy(values, values + 11, row.value);
    row.species = static_cast<std::int8_t>(store.motion[k]);
  }
  return rows;
}

// The element's values of the rows, as its memory type: 8 bytes per value (float64, int64)
// or 1 (int8).
std::vector<unsigned char> column(const std::vector<SnapshotRow>& rows, const ElementSpec& e) {
  std::vector<unsigned char> out;
  auto append = [&out](const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    out.insert(out.end(), b, b + n);
  };
  for (const SnapshotRow& row : rows) {
    if (e.type == Number::i64)
      append(&row.id, sizeof row.id);
    else if (e.type == Number::i8)
      append(&row.species, sizeof row.species);
    else
      append(row.value + e.offset, sizeof(double) * static_cast<std::size_t>(e.ncomp));
  }
  return out;
}

// The block's rows of snapshot t of an element (a fixed element: the block itself).
h5::Block element_block(const ElementSpec& e, std::int64_t t, std::int64_t first,
                        std::int64_t count) {
  h5::Block b;
  if (e.storage != Storage::fixed) b.start.push_back(static_cast<hsize_t>(t)), b.count.push_back(1);
  b.start.push_back(static_cast<hsize_t>(first));
  b.count.push_back(static_cast<hsize_t>(count));
  if (e.ncomp > 1) b.start.push_back(0), b.count.push_back(static_cast<hsize_t>(e.ncomp));
  return b;
}

std::string default_author() {
  const char* user = std::getenv("USER");
  return user != nullptr && *user != '\0' ? user : "unknown";
}

}  // namespace
}  // namespace h5md_io

using namespace h5md_io;

struct ParticleSnapshotWriter::Impl {
  std::string path, xdmf_path;
  MPI_Comm comm = MPI_COMM_NULL;
  int rank = 0;
  std::int64_t n_total = 0;
  IdBlocks blocks;                      // rank r writes the rows blocks.first(r) ...
  std::int64_t first = 0, count = 0;    // ... this rank's rows [first, first + count)
  h5::File file;                        // opened in parallel
  h5::H5Id step_ds, time_ds;            // the series' step and time
  h5::H5Id once_step_ds, once_time_ds;  // the constant elements' step, time
  std::vector<h5::H5Id> values;         // one per kElements entry
  std::vector<std::pair<std::int64_t, double>> history;  // (step, time s) of each snapshot
  bool once_written = false;                             // radius, id, mass are in the file

  void open_elements();
  void continue_series(std::int64_t from_step);
  void extend(std::int64_t n_snap);
  std::vector<SnapshotRow> gather_block(const std::vector<SnapshotRow>& mine) const;
  void write_rows(std::size_t element, std::int64_t t, const std::vector<SnapshotRow>& rows);
  void write_once(const std::vector<SnapshotRow>& rows, std::int64_t step, double time_s);
  template <class T>
  void write_root_value(hid_t dset, hsize_t t, T value, const char* what);
  void check_ownership(const OwnedLayout& L, std::int64_t snapshot_step) const;
  void flush_and_publish();
};

void ParticleSnapshotWriter::Impl::open_elements() {
  auto open = [&](const std::string& name) { return h5::open_dataset(file, file.id(), name); };
  for (const ElementSpec& e : kElements) values.push_back(open(element_path(e, "value")));
  step_ds = open(element_path(kElements[kPosition], "step"));
  time_ds = open(element_path(kElements[kPosition], "time"));
  once_step_ds = open(element_path(kElements[kRadius], "step"));
  once_time_ds = open(element_path(kElements[kRadius], "time"));
}

// An existing file: keep the snapshots before from_step, drop the others and their views.
void ParticleSnapshotWriter::Impl::continue_series(std::int64_t from_step) {
  const std::vector<std::int64_t> steps = h5::read_all<std::int64_t>(file, step_ds.get(), "step");
  const std::vector<double> times = h5::read_all<double>(file, time_ds.get(), "time");
  std::size_t keep = 0;
  while (keep < steps.size() && steps[keep] < from_step) ++keep;
  for (std::size_t t = 0; t < keep; ++t) history.emplace_back(steps[t], times[t]);
  for (std::size_t t = keep; t < steps.size(); ++t)
    for (const ElementSpec& e : kElements) {
      if (e.storage != Storage::series) continue;
      const std::string view = view_path(e, static_cast<std::int64_t>(t));
      if (h5::exists(file.id(), view)) h5::remove_link(file, view);
    }
  extend(static_cast<std::int64_t>(keep));
  once_written = h5::dims_of(file, values[kRadius].get(), "radius").at(0) > 0;
}

void ParticleSnapshotWriter::Impl::extend(std::int64_t n_snap) {
  const auto t = static_cast<hsize_t>(n_snap);
  for (std::size_t k = 0; k < kNumElements; ++k) {
    if (kElements[k].storage != Storage::series) continue;
    std::vector<hsize_t> dims{t};
    for (const hsize_t d : row_shape(kElements[k], n_total)) dims.push_back(d);
    h5::set_extent(file, values[k].get(), dims, element_path(kElements[k], "value"));
  }
  h5::set_extent(file, step_ds.get(), {t}, "the step dataset");
  h5::set_extent(file, time_ds.get(), {t}, "the time dataset");
}

// Sends each of this rank's rows (sorted by id) to the rank whose block holds it; returns
// the rows of this rank's block, in id order.
std::vector<SnapshotRow> ParticleSnapshotWriter::Impl::gather_block(
    const std::vector<SnapshotRow>& mine) const {
  std::vector<int> dest(mine.size());
  for (std::size_t k = 0; k < mine.size(); ++k) dest[k] = blocks.owner(mine[k].id);
  const std::vector<SnapshotRow> received = send_records(comm, mine, dest);
  std::vector<SnapshotRow> rows(static_cast<std::size_t>(count));
  for (const SnapshotRow& row : received) rows[static_cast<std::size_t>(row.id - first)] = row;
  return rows;
}

// Collective: this rank's block of an element at row t (a fixed element: the block).
void ParticleSnapshotWriter::Impl::write_rows(std::size_t element, std::int64_t t,
                                              const std::vector<SnapshotRow>& rows) {
  const ElementSpec& e = kElements[element];
  const std::vector<unsigned char> buf = column(rows, e);
  h5::write_block(file, values[element].get(), memory_type(e.type),
                  element_block(e, t, first, count), buf.data(),
                  "write " + element_path(e, "value"));
}

// Collective, at the file's first snapshot: radius and id (row 0 with its step and time, and
// their views), and mass.
void ParticleSnapshotWriter::Impl::write_once(const std::vector<SnapshotRow>& rows,
                                              std::int64_t step, double time_s) {
  for (const std::size_t k : {kRadius, kId}) {
    std::vector<hsize_t> dims{1};
    for (const hsize_t d : row_shape(kElements[k], n_total)) dims.push_back(d);
    h5::set_extent(file, values[k].get(), dims, element_path(kElements[k], "value"));
    write_rows(k, 0, rows);
  }
  h5::set_extent(file, once_step_ds.get(), {1}, "radius/step");
  h5::set_extent(file, once_time_ds.get(), {1}, "radius/time");
  write_root_value(once_step_ds.get(), 0, step, "write radius/step");
  write_root_value(once_time_ds.get(), 0, time_s, "write radius/time");
  if (n_total > 0) write_rows(kMass, 0, rows);  // (an empty contiguous dataset has no storage)
  for (const std::size_t k : {kRadius, kId}) create_view(file, kElements[k], 0, n_total);
  once_written = true;
}

// Writes element t of a 1-D series from rank 0 (the others select nothing).
template <class T>
void ParticleSnapshotWriter::Impl::write_root_value(hid_t dset, hsize_t t, T value,
                                                    const char* what) {
  const h5::Block b{{t}, {rank == 0 ? hsize_t{1} : hsize_t{0}}};
  h5::write_block(file, dset, h5::Type<T>::memory(), b, &value, what);
}

void ParticleSnapshotWriter::Impl::check_ownership(const OwnedLayout& L,
                                                   std::int64_t snapshot_step) const {
  std::vector<std::uint64_t> sums = {L.order.size(), static_cast<std::uint64_t>(L.n_bad), L.id_sum,
                                     L.id_sq_sum};
  sum_in_place(comm, sums);
  const IdCensus census{sums[0], sums[1], sums[2], sums[3]};
  if (census.complete(n_total)) return;
  throw std::runtime_error(path + ": snapshot at step " + std::to_string(snapshot_step) + ": " +
                           census.problem(n_total));
}

// Flushes the HDF5 file, then rank 0 rewrites the XDMF file; a failure throws on every rank.
void ParticleSnapshotWriter::Impl::flush_and_publish() {
  file.flush();
  on_rank0<RunFailure>(comm, [&] {
    write_text_file_atomic(xdmf_path, xdmf_document(base_name(path), n_total, history));
  });
}

ParticleSnapshotWriter::ParticleSnapshotWriter(const std::string& path, MPI_Comm comm,
                                               std::int64_t n_total, const std::string& author)
    : ParticleSnapshotWriter(path, comm, n_total, SnapshotFileOptions{author, {}, -1}) {}

ParticleSnapshotWriter::ParticleSnapshotWriter(const std::string& path, MPI_Comm comm,
                                               std::int64_t n_total,
                                               const SnapshotFileOptions& options)
    : impl_(std::make_unique<Impl>()) {
  if (n_total < 0) throw std::invalid_argument(path + ": negative particle count");
  Impl& I = *impl_;
  I.path = path;
  I.xdmf_path = xdmf_path_for(path);
  I.n_total = n_total;
  MPI_Comm_dup(comm, &I.comm);  // the writer's own communicator, freed by close()
  I.rank = rank_of(I.comm);
  I.blocks = {n_total, size_of(I.comm)};
  I.first = I.blocks.first(I.rank);
  I.count = I.blocks.count(I.rank);
  h5::silence_errors();
  const bool append = options.append_from_step >= 0;
  if (!append) {
    const std::string who = options.author.empty() ? default_author() : options.author;
    on_rank0<RunFailure>(I.comm, [&] { create_structure(path, n_total, who, options.parameters); });
  } else {
    on_rank0<RunFailure>(
        I.comm, [&] { record_continuation(path, options.append_from_step, options.parameters); });
  }
  I.file = h5::File::open_parallel(path, I.comm);
  I.open_elements();
  if (append) I.continue_series(options.append_from_step);
  I.flush_and_publish();
}

ParticleSnapshotWriter::~ParticleSnapshotWriter() {
  try {
    close();
  } catch (...) {
  }
}

void ParticleSnapshotWriter::write(const ParticleStore& store, std::int64_t step, double time_s) {
  Impl& I = *impl_;
  if (!I.file.is_open()) throw std::logic_error(I.path + ": write after close");
  const OwnedLayout L = owned_layout(store, I.n_total);
  I.check_ownership(L, step);
  const std::vector<SnapshotRow> rows = I.gather_block(owned_rows(store, L.order));
  const auto t = static_cast<std::int64_t>(I.history.size());
  I.extend(t + 1);
  for (std::size_t k = 0; k < kNumElements; ++k)
    if (kElements[k].storage == Storage::series) I.write_rows(k, t, rows);
  I.write_root_value(I.step_ds.get(), static_cast<hsize_t>(t), step, "write the step dataset");
  I.write_root_value(I.time_ds.get(), static_cast<hsize_t>(t), time_s, "write the time dataset");
  if (!I.once_written) I.write_once(rows, step, time_s);
  for (const ElementSpec& e : kElements)
    if (e.storage == Storage::series) create_view(I.file, e, t, I.n_total);
  I.history.emplace_back(step, time_s);
  I.flush_and_publish();
}

void ParticleSnapshotWriter::close() {
  Impl& I = *impl_;
  if (!I.file.is_open()) return;
  herr_t status = 0;
  for (h5::H5Id& v : I.values) status = std::min(status, v.reset());
  status = std::min({status, I.step_ds.reset(), I.time_ds.reset(), I.once_step_ds.reset(),
                     I.once_time_ds.reset()});
  status = std::min(status, I.file.close());
  MPI_Comm_free(&I.comm);
  h5::check(status, I.path, "close the file");
}

std::int64_t ParticleSnapshotWriter::snapshots_written() const {
  return static_cast<std::int64_t>(impl_->history.size());
}
const std::string& ParticleSnapshotWriter::path() const {
  return impl_->path;
}
const std::string& ParticleSnapshotWriter::xdmf_path() const {
  return impl_->xdmf_path;
}

std::string xdmf_path_for(const std::string& h5_path) {
  return sidecar_path(h5_path);
}

}  // namespace sbdem
