// H5MD particle snapshots with parallel HDF5 (see h5md.hpp for the layout).
// Over 400 lines: writer, appender, XDMF and reader of one layout (a split is left to do).
// Creating a file: rank 0 alone creates the whole structure with the serial driver (groups,
// attributes, variable-length strings, empty extendible datasets with early allocation),
// then every rank opens it with the MPI-IO driver; appending (a continued run) opens an
// existing file the same way and drops its snapshots from the continued run's first step on.
// Writing a snapshot: (1) sort the owned particles by id and check, with one all-reduce,
// that the ranks together own each id 0..N-1 once; (2) send each particle, as one row, to
// the rank whose block of rows holds its id (rank r of P writes the ids [N r / P,
// N (r+1) / P)), one MPI_Alltoallv; (3) extend every time-dependent dataset by one snapshot
// (collective); (4) for each element write the block as one hyperslab in one collective
// H5Dwrite (an empty block selects nothing); the constant elements (radius, id, mass) only at
// the file's first snapshot; (5) rank 0 writes step and time; (6) every rank creates, with
// identical arguments, the snapshot's views /xdmf/NAME_T (one virtual dataset per
// time-dependent element: metadata only, no data copied); (7) flush, then rank 0 rewrites the
// XDMF sidecar, whose DataItems are plain HDF references to the views.
// Why views: ParaView 5.11's Xdmf3 readers (pvpython's default for .xdmf) read 0 points from
// HyperSlab DataItems of the (T, N[, 3]) series; the legacy XDMF reader reads either.
// Parallel HDF5 1.10.8 (Debian libhdf5-openmpi) creates virtual datasets collectively.
// Why blocks: a rank writing its own rows needs one hyperslab per run of consecutive ids,
// and ids are scattered over the ranks (always, after migration). HDF5 1.10 builds a union
// of k hyperslabs in worse than O(k^2) time (16000 runs: 6 s), and even as a point
// selection MPI-IO then writes 8-byte pieces: 1e6 particles scattered over 2 ranks took
// 16 s per snapshot that way, about 1 s as blocks, the same as for contiguous ownership.
// Why serial creation: the variable-length unit strings and /parameters live in the file's
// global heap, which parallel HDF5 does not write; creating the structure once on one rank
// also makes a new file and a continued one the same code path.
// Every HDF5 call is checked; a failure throws std::runtime_error with the file, the
// operation and the innermost message of the HDF5 error stack (automatic printing is off).
#include "sbdem/io/h5md.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cstdlib>
#include <numeric>
#include <stdexcept>
#include <utility>

#include "h5_common.hpp"
#include "sbdem/core/text.hpp"
#include "sbdem/domain/collective.hpp"
#include "sbdem/domain/id_blocks.hpp"
#include "sbdem/io/json.hpp"

#ifndef SBDEM_VERSION
#define SBDEM_VERSION "unknown"
#endif

namespace sbdem {

namespace {

// ---------------------------------------------------------------- handles

using h5::checked;
using h5::make_group;
using h5::simple_space;

// ---------------------------------------------------------------- attributes

// Fixed-length, null-terminated ASCII strings: a 1-D array, or a scalar when scalar is set.
void write_strings_attr(hid_t obj, const std::string& name, const std::vector<std::string>& v,
                        bool scalar, const std::string& path) {
  std::size_t width = 1;
  for (const std::string& s : v) width = std::max(width, s.size() + 1);
  std::string buf(width * v.size(), '\0');
  for (std::size_t i = 0; i < v.size(); ++i) buf.replace(i * width, v[i].size(), v[i]);
  const std::string what = "write attribute " + name;
  h5::H5Id type = checked(H5Tcopy(H5T_C_S1), H5Tclose, path, what);
  h5::check(H5Tset_size(type.get(), width), path, what);
  h5::check(H5Tset_strpad(type.get(), H5T_STR_NULLTERM), path, what);
  h5::H5Id space = scalar ? checked(H5Screate(H5S_SCALAR), H5Sclose, path, what)
                          : simple_space({v.size()}, {}, path);
  h5::H5Id attr =
      checked(H5Acreate2(obj, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose, path, what);
  h5::check(H5Awrite(attr.get(), type.get(), buf.data()), path, what);
}

void write_string_attr(hid_t obj, const std::string& name, const std::string& value,
                       const std::string& path) {
  write_strings_attr(obj, name, {value}, true, path);
}

// int32 attribute: a 1-D array, or a scalar when scalar is set (then v has one entry).
void write_ints_attr(hid_t obj, const std::string& name, const std::vector<int>& v, bool scalar,
                     const std::string& path) {
  const std::string what = "write attribute " + name;
  h5::H5Id space = scalar ? checked(H5Screate(H5S_SCALAR), H5Sclose, path, what)
                          : simple_space({v.size()}, {}, path);
  h5::H5Id attr =
      checked(H5Acreate2(obj, name.c_str(), H5T_STD_I32LE, space.get(), H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose, path, what);
  h5::check(H5Awrite(attr.get(), H5T_NATIVE_INT, v.data()), path, what);
}

// Variable-length string attribute (scalar): what h5py reads as str.
void write_vl_string_attr(hid_t obj, const std::string& name, const std::string& value,
                          const std::string& path) {
  const std::string what = "write attribute " + name;
  h5::H5Id type = checked(H5Tcopy(H5T_C_S1), H5Tclose, path, what);
  h5::check(H5Tset_size(type.get(), H5T_VARIABLE), path, what);
  h5::H5Id space = checked(H5Screate(H5S_SCALAR), H5Sclose, path, what);
  h5::H5Id attr =
      checked(H5Acreate2(obj, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose, path, what);
  const char* data = value.c_str();
  h5::check(H5Awrite(attr.get(), type.get(), &data), path, what);
}

// Variable-length string dataset (scalar).
void write_vl_string_dataset(hid_t parent, const std::string& name, const std::string& value,
                             const std::string& path) {
  const std::string what = "write dataset " + name;
  h5::H5Id type = checked(H5Tcopy(H5T_C_S1), H5Tclose, path, what);
  h5::check(H5Tset_size(type.get(), H5T_VARIABLE), path, what);
  h5::check(H5Tset_cset(type.get(), H5T_CSET_UTF8), path, what);
  h5::H5Id space = checked(H5Screate(H5S_SCALAR), H5Sclose, path, what);
  h5::H5Id dset = checked(H5Dcreate2(parent, name.c_str(), type.get(), space.get(), H5P_DEFAULT,
                                     H5P_DEFAULT, H5P_DEFAULT),
                          H5Dclose, path, what);
  const char* data = value.c_str();
  h5::check(H5Dwrite(dset.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &data), path, what);
}

// ---------------------------------------------------------------- layout

enum class Storage {
  series,  // time-dependent, one row per snapshot: value (T, N[, 3]) with the shared step, time
  once,    // constant: value (1, N) written at the file's first snapshot, own step (1), time (1)
  fixed,   // time-independent H5MD element: a dataset (N) directly under /particles/all
};
enum class Type { f64, i64, i8 };

// One per-particle H5MD element under /particles/all.
struct ElementSpec {
  const char* name;
  int ncomp;  // 1 (scalar per particle) or 3 (vector)
  Type type;
  Storage storage;
  int offset;        // first of its ncomp entries in SnapshotRow::value (float64 elements)
  const char* unit;  // H5MD unit attribute ("" for none)
};

constexpr ElementSpec kElements[] = {
    {"position", 3, Type::f64, Storage::series, 0, "m"},
    {"velocity", 3, Type::f64, Storage::series, 3, "m s-1"},
    {"angular_velocity", 3, Type::f64, Storage::series, 6, "rad s-1"},
    {"species", 1, Type::i8, Storage::series, 0, ""},
    {"radius", 1, Type::f64, Storage::once, 9, "m"},
    {"id", 1, Type::i64, Storage::once, 0, ""},
    {"mass", 1, Type::f64, Storage::fixed, 10, "kg"},
};
constexpr std::size_t kNumElements = sizeof(kElements) / sizeof(kElements[0]);
constexpr std::size_t kPosition = 0, kSpecies = 3, kRadius = 4, kId = 5, kMass = 6;
static_assert(kElements[kId].type == Type::i64 && kElements[kRadius].storage == Storage::once);
constexpr hsize_t kChunkBytes = 1 << 20;  // target size of one value chunk
constexpr hsize_t kTimeChunk = 1024;      // snapshots per chunk of step and time

hid_t file_type(Type t) {
  return t == Type::f64 ? H5T_IEEE_F64LE : t == Type::i64 ? H5T_STD_I64LE : H5T_STD_I8LE;
}
hid_t memory_type(Type t) {
  return t == Type::f64 ? H5T_NATIVE_DOUBLE : t == Type::i64 ? H5T_NATIVE_INT64 : H5T_NATIVE_INT8;
}

// /particles/all/NAME/LEAF; the element itself for an empty leaf or a time-independent one.
std::string element_path(const ElementSpec& e, const char* leaf) {
  if (e.storage == Storage::fixed || *leaf == '\0') return std::string("/particles/all/") + e.name;
  return std::string("/particles/all/") + e.name + "/" + leaf;
}

// The element whose step and time an element uses: position (series) or radius (once).
const ElementSpec& clock_of(const ElementSpec& e) {
  return e.storage == Storage::once ? kElements[kRadius] : kElements[kPosition];
}

// Trailing (per-snapshot) dimensions of an element's value: {N} or {N, 3}.
std::vector<hsize_t> row_shape(const ElementSpec& e, std::int64_t n_total) {
  std::vector<hsize_t> shape{static_cast<hsize_t>(n_total)};
  if (e.ncomp > 1) shape.push_back(static_cast<hsize_t>(e.ncomp));
  return shape;
}

// A dataset creation list: early allocation (as parallel HDF5 requires of the datasets it
// writes), no fill, chunked when chunk is given.
h5::H5Id creation_list(const std::vector<hsize_t>& chunk, const std::string& what,
                       const std::string& path) {
  h5::H5Id dcpl = checked(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, path, what);
  if (!chunk.empty())
    h5::check(H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data()), path, what);
  h5::check(H5Pset_alloc_time(dcpl.get(), H5D_ALLOC_TIME_EARLY), path, what);
  h5::check(H5Pset_fill_time(dcpl.get(), H5D_FILL_TIME_NEVER), path, what);
  return dcpl;
}

// A dataset (0, row...) extendible along its first axis, chunked (time_chunk, rows...).
h5::H5Id create_series(hid_t file, const std::string& name, hid_t type,
                       const std::vector<hsize_t>& row, hsize_t time_chunk,
                       const std::string& path) {
  std::vector<hsize_t> dims{0}, maxdims{H5S_UNLIMITED}, chunk{time_chunk};
  for (const hsize_t d : row) {
    dims.push_back(d);
    maxdims.push_back(std::max<hsize_t>(d, 1));  // a chunk needs a non-zero extent
  }
  if (!row.empty()) {  // about kChunkBytes of particle rows per chunk
    const hsize_t row_bytes = 8 * (row.size() > 1 ? row[1] : 1);
    chunk.push_back(std::clamp<hsize_t>(kChunkBytes / row_bytes, 1, maxdims[1]));
  }
  if (row.size() > 1) chunk.push_back(row[1]);
  const std::string what = "create dataset " + name;
  h5::H5Id space = simple_space(dims, maxdims, path);
  h5::H5Id dcpl = creation_list(chunk, what, path);
  return checked(
      H5Dcreate2(file, name.c_str(), type, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
      H5Dclose, path, what);
}

// The XDMF view of snapshot t of an element: /xdmf/NAME_t, a virtual dataset (N[, 3]); the
// constant elements have the one view /xdmf/NAME_0.
std::string view_path(const ElementSpec& e, std::int64_t t) {
  return std::string("/xdmf/") + e.name + "_" +
         std::to_string(e.storage == Storage::series ? t : 0);
}

// Creates the view of row `row` (of rows + 1 at least) of an element: a virtual dataset whose
// one mapping is that row of /particles/all/NAME/value in this same file (source file name
// "."). Metadata only (a layout message, no data); collective, identical on every rank.
void create_view(hid_t file, const ElementSpec& e, std::int64_t row, std::int64_t n_total,
                 const std::string& path) {
  const std::string name = view_path(e, row), what = "create the virtual dataset " + name;
  const std::vector<hsize_t> shape = row_shape(e, n_total);
  std::vector<hsize_t> source_dims{static_cast<hsize_t>(row) + 1}, start(shape.size() + 1, 0),
      count{1};
  source_dims.insert(source_dims.end(), shape.begin(), shape.end());
  count.insert(count.end(), shape.begin(), shape.end());
  start[0] = static_cast<hsize_t>(row);
  h5::H5Id view_space = simple_space(shape, {}, path);
  h5::H5Id source_space = simple_space(source_dims, {}, path);
  if (n_total > 0)  // with N = 0 both spaces hold no element and stay "all" selected
    h5::check(H5Sselect_hyperslab(source_space.get(), H5S_SELECT_SET, start.data(), nullptr,
                                  count.data(), nullptr),
              path, what);
  h5::H5Id dcpl = checked(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, path, what);
  h5::check(H5Pset_virtual(dcpl.get(), view_space.get(), ".", element_path(e, "value").c_str(),
                           source_space.get()),
            path, what);
  checked(H5Dcreate2(file, name.c_str(), file_type(e.type), view_space.get(), H5P_DEFAULT,
                     dcpl.get(), H5P_DEFAULT),
          H5Dclose, path, what);  // a temporary: closed at once
}

void write_h5md_metadata(hid_t file, const std::string& author, const std::string& path) {
  h5::H5Id h5md = make_group(file, "h5md", path);
  write_ints_attr(h5md.get(), "version", {1, 1}, false, path);
  h5::H5Id author_group = make_group(h5md.get(), "author", path);
  write_string_attr(author_group.get(), "name", author, path);
  h5::H5Id creator = make_group(h5md.get(), "creator", path);
  write_string_attr(creator.get(), "name", "sbdem", path);
  write_string_attr(creator.get(), "version", SBDEM_VERSION, path);
  h5::H5Id modules = make_group(h5md.get(), "modules", path);
  h5::H5Id units = make_group(modules.get(), "units", path);
  write_ints_attr(units.get(), "version", {1, 0}, false, path);
  write_string_attr(units.get(), "system", "SI", path);
}

void write_box(hid_t all, const std::string& path) {
  h5::H5Id box = make_group(all, "box", path);
  write_ints_attr(box.get(), "dimension", {3}, true, path);
  write_strings_attr(box.get(), "boundary", {"none", "none", "none"}, false, path);
}

void write_parameters(hid_t file, const std::vector<std::pair<std::string, std::string>>& params,
                      const std::string& path) {
  h5::H5Id group = make_group(file, "parameters", path);
  for (const auto& [name, value] : params) write_vl_string_dataset(group.get(), name, value, path);
}

// The element datasets, empty: values, the two clocks (step and time of the series, and of
// the constant elements) hard-linked into the elements that share them, and mass.
void create_elements(hid_t file, std::int64_t n_total, const std::string& path) {
  h5::H5Id particles = make_group(file, "particles", path);
  h5::H5Id all = make_group(particles.get(), "all", path);
  write_box(all.get(), path);
  for (const ElementSpec& e : kElements) {
    h5::H5Id ds;
    if (e.storage == Storage::fixed) {
      const std::string what = "create dataset " + element_path(e, "");
      const std::vector<hsize_t> dims = row_shape(e, n_total);
      h5::H5Id space = simple_space(dims, {}, path);
      h5::H5Id dcpl = creation_list({}, what, path);
      ds = checked(H5Dcreate2(file, element_path(e, "").c_str(), file_type(e.type), space.get(),
                              H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
                   H5Dclose, path, what);
    } else {
      make_group(all.get(), e.name, path);
      ds = create_series(file, element_path(e, "value"), file_type(e.type), row_shape(e, n_total),
                         1, path);
    }
    if (*e.unit != '\0') write_vl_string_attr(ds.get(), "unit", e.unit, path);
  }
  for (const std::size_t owner : {kPosition, kRadius}) {
    const ElementSpec& c = kElements[owner];
    create_series(file, element_path(c, "step"), H5T_STD_I64LE, {}, kTimeChunk, path);
    h5::H5Id time =
        create_series(file, element_path(c, "time"), H5T_IEEE_F64LE, {}, kTimeChunk, path);
    write_vl_string_attr(time.get(), "unit", "s", path);
  }
  for (const ElementSpec& e : kElements) {
    if (e.storage == Storage::fixed || &clock_of(e) == &e) continue;
    for (const char* leaf : {"step", "time"})
      h5::check(H5Lcreate_hard(file, element_path(clock_of(e), leaf).c_str(), file,
                               element_path(e, leaf).c_str(), H5P_DEFAULT, H5P_DEFAULT),
                path, std::string("link ") + element_path(e, leaf));
  }
  make_group(file, "xdmf", path);  // the views of each snapshot for XDMF readers
}

// Rank 0 alone: the whole structure of a new file, with the serial driver.
void create_structure(const std::string& path, std::int64_t n_total, const std::string& author,
                      const std::vector<std::pair<std::string, std::string>>& params) {
  const std::string what = "create the file";
  h5::H5Id fapl = checked(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, path, what);
  h5::check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_LATEST), path, what);
  h5::H5Id file = checked(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), H5Fclose,
                          path, what);
  write_h5md_metadata(file.get(), author, path);
  write_parameters(file.get(), params, path);
  create_elements(file.get(), n_total, path);
  h5::check(file.close(), path, "close the file after creating its structure");
}

// Rank 0 alone, before a continued run opens the file: its parameters beside the first
// run's, as /parameters/continued_at_STEP/NAME (replacing those of an earlier continuation
// from the same step).
void record_continuation(const std::string& path, std::int64_t step,
                         const std::vector<std::pair<std::string, std::string>>& params) {
  const std::string what = "open the file to continue it";
  h5::H5Id file = checked(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose, path, what);
  if (H5Lexists(file.get(), "/parameters", H5P_DEFAULT) <= 0)
    make_group(file.get(), "parameters", path);
  const std::string name = "/parameters/continued_at_" + std::to_string(step);
  if (H5Lexists(file.get(), name.c_str(), H5P_DEFAULT) > 0)
    h5::check(H5Ldelete(file.get(), name.c_str(), H5P_DEFAULT), path, "replace " + name);
  h5::H5Id group = make_group(file.get(), name, path);
  for (const auto& [key, value] : params) write_vl_string_dataset(group.get(), key, value, path);
  h5::check(file.close(), path, "close the file after recording the continuation");
}

// ---------------------------------------------------------------- rows and blocks

// One particle as written to the file; sent between ranks as bytes.
struct SnapshotRow {
  std::int64_t id = 0;
  double value[11] = {};  // position xyz (m), velocity xyz (m/s), angular velocity (rad/s),
                          // radius (m), mass (kg): the float64 elements at their offset
  std::int8_t species = 0;
};

// The rows [first, first + count) rank r of P writes: ids [N r / P, N (r+1) / P).
struct RowBlock {
  std::int64_t first = 0;
  std::int64_t count = 0;
};

RowBlock row_block(std::int64_t n_total, int r, int nranks) {
  const std::int64_t begin = n_total * r / nranks, end = n_total * (r + 1) / nranks;
  return {begin, end - begin};
}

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

// The block's rows of snapshot t (a fixed element: the block itself), one hyperslab, or
// nothing for an empty block.
void select_block(hid_t space, const ElementSpec& e, std::int64_t t, RowBlock block,
                  const std::string& path) {
  const std::string what = "select the rows of this rank";
  if (block.count == 0) {
    h5::check(H5Sselect_none(space), path, what);
    return;
  }
  std::vector<hsize_t> start, count;
  if (e.storage != Storage::fixed) start.push_back(static_cast<hsize_t>(t)), count.push_back(1);
  start.push_back(static_cast<hsize_t>(block.first));
  count.push_back(static_cast<hsize_t>(block.count));
  if (e.ncomp > 1) start.push_back(0), count.push_back(static_cast<hsize_t>(e.ncomp));
  h5::check(
      H5Sselect_hyperslab(space, H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr),
      path, what);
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
    if (e.type == Type::i64)
      append(&row.id, sizeof row.id);
    else if (e.type == Type::i8)
      append(&row.species, sizeof row.species);
    else
      append(row.value + e.offset, sizeof(double) * static_cast<std::size_t>(e.ncomp));
  }
  return out;
}

// A 1-D memory space of n values (an empty selection when n is 0).
h5::H5Id memory_space(std::size_t n, const std::string& path) {
  h5::H5Id space = simple_space({std::max<hsize_t>(n, 1)}, {}, path);
  if (n == 0) h5::check(H5Sselect_none(space.get()), path, "select nothing in memory");
  return space;
}

// ---------------------------------------------------------------- XDMF

std::string xml_escape(const std::string& s) {
  std::string out;
  for (const char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string base_name(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

// A plain HDF DataItem: the XDMF view of snapshot t of an element (mass: its dataset).
std::string xdmf_item(const std::string& h5_name, const ElementSpec& e, std::int64_t t,
                      std::int64_t n, const std::string& pad) {
  const std::string dims = std::to_string(n) + (e.ncomp > 1 ? " 3" : "");
  const char* number = e.type == Type::f64 ? "Float" : e.type == Type::i64 ? "Int" : "Char";
  const int precision = e.type == Type::i8 ? 1 : 8;
  const std::string ref = e.storage == Storage::fixed ? element_path(e, "") : view_path(e, t);
  return pad + "<DataItem Dimensions=\"" + dims + "\" NumberType=\"" + number + "\" Precision=\"" +
         std::to_string(precision) + "\" Format=\"HDF\">" + xml_escape(h5_name) + ":" + ref +
         "</DataItem>\n";
}

std::string xdmf_grid(const std::string& h5_name, std::int64_t t, std::int64_t n,
                      std::pair<std::int64_t, double> step_time) {
  const std::string pad = "          ";
  std::string g =
      "      <Grid Name=\"step_" + std::to_string(step_time.first) + "\" GridType=\"Uniform\">\n";
  g += "        <Time Value=\"" + shortest(step_time.second) + "\"/>\n";
  // Row n is the particle with id n, so the id view is also the connectivity 0..N-1 (the
  // Xdmf3 readers make no cells from a Polyvertex topology without one).
  g += "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" + std::to_string(n) +
       "\" NodesPerElement=\"1\">\n" + xdmf_item(h5_name, kElements[kId], t, n, pad) +
       "        </Topology>\n";
  g += "        <Geometry GeometryType=\"XYZ\">\n" +
       xdmf_item(h5_name, kElements[kPosition], t, n, pad) + "        </Geometry>\n";
  for (std::size_t k = 1; k < kNumElements; ++k) {
    const ElementSpec& e = kElements[k];
    g += std::string("        <Attribute Name=\"") + e.name + "\" AttributeType=\"" +
         (e.ncomp > 1 ? "Vector" : "Scalar") + "\" Center=\"Node\">\n" +
         xdmf_item(h5_name, e, t, n, pad) + "        </Attribute>\n";
  }
  return g + "      </Grid>\n";
}

std::string xdmf_document(const std::string& h5_name, std::int64_t n,
                          const std::vector<std::pair<std::int64_t, double>>& history) {
  const auto n_snap = static_cast<std::int64_t>(history.size());
  std::string doc = "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n";
  doc += "<Xdmf Version=\"3.0\">\n  <Domain>\n";
  doc += "    <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (std::int64_t t = 0; t < n_snap; ++t)
    doc += xdmf_grid(h5_name, t, n, history[static_cast<std::size_t>(t)]);
  return doc + "    </Grid>\n  </Domain>\n</Xdmf>\n";
}

// ---------------------------------------------------------------- MPI helpers

std::string default_author() {
  const char* user = std::getenv("USER");
  return user != nullptr && *user != '\0' ? user : "unknown";
}

}  // namespace

// ================================================================ writer

struct ParticleSnapshotWriter::Impl {
  std::string path, xdmf_path;
  MPI_Comm comm = MPI_COMM_NULL;
  int rank = 0, nranks = 1;
  std::int64_t n_total = 0;
  RowBlock block;  // the rows this rank writes
  h5::H5Id file, dxpl;
  h5::H5Id step_ds, time_ds;                             // the series' step and time
  h5::H5Id once_step_ds, once_time_ds;                   // the constant elements' step, time
  std::vector<h5::H5Id> values;                          // one per kElements entry
  std::vector<std::pair<std::int64_t, double>> history;  // (step, time s) of each snapshot
  bool once_written = false;                             // radius, id, mass are in the file

  void open_file();
  void open_elements();
  void continue_series(std::int64_t from_step);
  void extend(std::int64_t n_snap);
  std::vector<SnapshotRow> gather_block(const std::vector<SnapshotRow>& mine) const;
  void write_rows(std::size_t element, std::int64_t t, const std::vector<SnapshotRow>& rows);
  void write_once(const std::vector<SnapshotRow>& rows, std::int64_t step, double time_s);
  template <class T>
  void write_root_value(hid_t dset, hsize_t t, T value, hid_t mem_type, const char* what);
  void check_ownership(const OwnedLayout& L, std::int64_t snapshot_step) const;
  void flush_and_publish();
};

void ParticleSnapshotWriter::Impl::open_file() {
  h5::ParallelFile f = h5::open_parallel(path, comm, false);
  file = std::move(f.file), dxpl = std::move(f.dxpl);
}

void ParticleSnapshotWriter::Impl::open_elements() {
  auto open = [&](const std::string& name) {
    return checked(H5Dopen2(file.get(), name.c_str(), H5P_DEFAULT), H5Dclose, path,
                   "open dataset " + name);
  };
  for (const ElementSpec& e : kElements) values.push_back(open(element_path(e, "value")));
  step_ds = open(element_path(kElements[kPosition], "step"));
  time_ds = open(element_path(kElements[kPosition], "time"));
  once_step_ds = open(element_path(kElements[kRadius], "step"));
  once_time_ds = open(element_path(kElements[kRadius], "time"));
}

// Dimensions of an open dataset.
std::vector<hsize_t> extent_of(hid_t dset, const std::string& path) {
  h5::H5Id space = checked(H5Dget_space(dset), H5Sclose, path, "query a dataspace");
  const int rank = h5::check(H5Sget_simple_extent_ndims(space.get()), path, "query a rank");
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  h5::check(H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr), path, "query a shape");
  return dims;
}

// An existing file: keep the snapshots before from_step, drop the others and their views.
void ParticleSnapshotWriter::Impl::continue_series(std::int64_t from_step) {
  const hsize_t n_old = extent_of(step_ds.get(), path).at(0);
  std::vector<std::int64_t> steps(n_old);
  std::vector<double> times(n_old);
  if (n_old > 0) {
    h5::check(H5Dread(step_ds.get(), H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, steps.data()),
              path, "read the step dataset");
    h5::check(
        H5Dread(time_ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, times.data()),
        path, "read the time dataset");
  }
  std::size_t keep = 0;
  while (keep < steps.size() && steps[keep] < from_step) ++keep;
  for (std::size_t t = 0; t < keep; ++t) history.emplace_back(steps[t], times[t]);
  for (std::size_t t = keep; t < n_old; ++t)
    for (const ElementSpec& e : kElements) {
      if (e.storage != Storage::series) continue;
      const std::string view = view_path(e, static_cast<std::int64_t>(t));
      if (H5Lexists(file.get(), view.c_str(), H5P_DEFAULT) > 0)
        h5::check(H5Ldelete(file.get(), view.c_str(), H5P_DEFAULT), path, "delete " + view);
    }
  extend(static_cast<std::int64_t>(keep));
  once_written = extent_of(values[kRadius].get(), path).at(0) > 0;
}

void ParticleSnapshotWriter::Impl::extend(std::int64_t n_snap) {
  const auto t = static_cast<hsize_t>(n_snap);
  for (std::size_t k = 0; k < kNumElements; ++k) {
    if (kElements[k].storage != Storage::series) continue;
    std::vector<hsize_t> dims{t};
    for (const hsize_t d : row_shape(kElements[k], n_total)) dims.push_back(d);
    h5::check(H5Dset_extent(values[k].get(), dims.data()), path,
              "extend " + element_path(kElements[k], "value"));
  }
  h5::check(H5Dset_extent(step_ds.get(), &t), path, "extend the step dataset");
  h5::check(H5Dset_extent(time_ds.get(), &t), path, "extend the time dataset");
}

// Sends each of this rank's rows (sorted by id) to the rank whose block holds it; returns
// the rows of this rank's block, in id order.
std::vector<SnapshotRow> ParticleSnapshotWriter::Impl::gather_block(
    const std::vector<SnapshotRow>& mine) const {
  const IdBlocks blocks{n_total, nranks};
  std::vector<int> dest(mine.size());
  for (std::size_t k = 0; k < mine.size(); ++k) dest[k] = blocks.owner(mine[k].id);
  const std::vector<SnapshotRow> received = send_records(comm, mine, dest);
  std::vector<SnapshotRow> rows(static_cast<std::size_t>(block.count));
  for (const SnapshotRow& row : received)
    rows[static_cast<std::size_t>(row.id - block.first)] = row;
  return rows;
}

// Collective: this rank's block of an element at row t (a fixed element: the block).
void ParticleSnapshotWriter::Impl::write_rows(std::size_t element, std::int64_t t,
                                              const std::vector<SnapshotRow>& rows) {
  const ElementSpec& e = kElements[element];
  const std::string what = "write " + element_path(e, "value");
  const hid_t dset = values[element].get();
  const std::vector<unsigned char> buf = column(rows, e);
  h5::H5Id fspace = checked(H5Dget_space(dset), H5Sclose, path, what);
  select_block(fspace.get(), e, t, block, path);
  h5::H5Id mspace = memory_space(rows.size() * static_cast<std::size_t>(e.ncomp), path);
  const double dummy = 0.0;
  h5::check(H5Dwrite(dset, memory_type(e.type), mspace.get(), fspace.get(), dxpl.get(),
                     buf.empty() ? static_cast<const void*>(&dummy) : buf.data()),
            path, what);
}

// Collective, at the file's first snapshot: radius and id (row 0 with its step and time, and
// their views), and mass.
void ParticleSnapshotWriter::Impl::write_once(const std::vector<SnapshotRow>& rows,
                                              std::int64_t step, double time_s) {
  for (const std::size_t k : {kRadius, kId}) {
    std::vector<hsize_t> dims{1};
    for (const hsize_t d : row_shape(kElements[k], n_total)) dims.push_back(d);
    h5::check(H5Dset_extent(values[k].get(), dims.data()), path,
              "extend " + element_path(kElements[k], "value"));
    write_rows(k, 0, rows);
  }
  const hsize_t one = 1;
  h5::check(H5Dset_extent(once_step_ds.get(), &one), path, "extend radius/step");
  h5::check(H5Dset_extent(once_time_ds.get(), &one), path, "extend radius/time");
  write_root_value(once_step_ds.get(), 0, step, H5T_NATIVE_INT64, "write radius/step");
  write_root_value(once_time_ds.get(), 0, time_s, H5T_NATIVE_DOUBLE, "write radius/time");
  if (n_total > 0) write_rows(kMass, 0, rows);  // (an empty contiguous dataset has no storage)
  for (const std::size_t k : {kRadius, kId})
    create_view(file.get(), kElements[k], 0, n_total, path);
  once_written = true;
}

// Writes element t of a 1-D series from rank 0 (the others select nothing).
template <class T>
void ParticleSnapshotWriter::Impl::write_root_value(hid_t dset, hsize_t t, T value, hid_t mem_type,
                                                    const char* what) {
  h5::H5Id fspace = checked(H5Dget_space(dset), H5Sclose, path, what);
  h5::H5Id mspace = memory_space(rank == 0 ? 1 : 0, path);
  const hsize_t count = 1;
  if (rank == 0)
    h5::check(H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, &t, nullptr, &count, nullptr), path,
              what);
  else
    h5::check(H5Sselect_none(fspace.get()), path, what);
  h5::check(H5Dwrite(dset, mem_type, mspace.get(), fspace.get(), dxpl.get(), &value), path, what);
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
  h5::check(H5Fflush(file.get(), H5F_SCOPE_GLOBAL), path, "flush the file");
  on_rank0<std::runtime_error>(comm, [&] {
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
  MPI_Comm_dup(comm, &I.comm);
  I.rank = rank_of(I.comm);
  I.nranks = size_of(I.comm);
  I.block = row_block(n_total, I.rank, I.nranks);
  h5::silence_errors();
  const bool append = options.append_from_step >= 0;
  if (!append) {
    const std::string who = options.author.empty() ? default_author() : options.author;
    on_rank0<std::runtime_error>(I.comm,
                                 [&] { create_structure(path, n_total, who, options.parameters); });
  } else {
    on_rank0<std::runtime_error>(
        I.comm, [&] { record_continuation(path, options.append_from_step, options.parameters); });
  }
  I.open_file();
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
  if (I.file.get() < 0) throw std::logic_error(I.path + ": write after close");
  const OwnedLayout L = owned_layout(store, I.n_total);
  I.check_ownership(L, step);
  const std::vector<SnapshotRow> rows = I.gather_block(owned_rows(store, L.order));
  const auto t = static_cast<std::int64_t>(I.history.size());
  I.extend(t + 1);
  for (std::size_t k = 0; k < kNumElements; ++k)
    if (kElements[k].storage == Storage::series) I.write_rows(k, t, rows);
  I.write_root_value(I.step_ds.get(), static_cast<hsize_t>(t), step, H5T_NATIVE_INT64,
                     "write the step dataset");
  I.write_root_value(I.time_ds.get(), static_cast<hsize_t>(t), time_s, H5T_NATIVE_DOUBLE,
                     "write the time dataset");
  if (!I.once_written) I.write_once(rows, step, time_s);
  for (const ElementSpec& e : kElements)
    if (e.storage == Storage::series) create_view(I.file.get(), e, t, I.n_total, I.path);
  I.history.emplace_back(step, time_s);
  I.flush_and_publish();
}

void ParticleSnapshotWriter::close() {
  Impl& I = *impl_;
  if (I.file.get() < 0) return;
  herr_t status = 0;
  for (h5::H5Id& v : I.values) status = std::min(status, v.reset());
  status = std::min({status, I.step_ds.reset(), I.time_ds.reset(), I.once_step_ds.reset(),
                     I.once_time_ds.reset(), I.dxpl.reset()});
  status = std::min(status, I.file.reset());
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
  const std::string ext = ".h5";
  if (h5_path.size() > ext.size() && h5_path.ends_with(ext))
    return h5_path.substr(0, h5_path.size() - ext.size()) + ".xdmf";
  return h5_path + ".xdmf";
}

// ================================================================ readers

namespace {

h5::H5Id open_for_read(const std::string& path) {
  h5::silence_errors();
  return checked(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose, path,
                 "open the file for reading");
}

h5::H5Id open_dataset(hid_t file, const std::string& name, const std::string& path) {
  return checked(H5Dopen2(file, name.c_str(), H5P_DEFAULT), H5Dclose, path, "open dataset " + name);
}

std::vector<hsize_t> dataset_dims(hid_t dset, const std::string& name, const std::string& path) {
  h5::H5Id space = checked(H5Dget_space(dset), H5Sclose, path, "query the shape of " + name);
  const int rank = h5::check(H5Sget_simple_extent_ndims(space.get()), path, "query " + name);
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  h5::check(H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr), path, "query " + name);
  return dims;
}

// Shape (T, N) of the position element, the reference for every other element.
std::pair<std::int64_t, std::int64_t> snapshots_and_particles(hid_t file, const std::string& path) {
  const std::string name = element_path(kElements[0], "value");
  h5::H5Id dset = open_dataset(file, name, path);
  const std::vector<hsize_t> dims = dataset_dims(dset.get(), name, path);
  if (dims.size() != 3 || dims[2] != 3)
    throw std::runtime_error(path + ": " + name + " is not of shape (T, N, 3)");
  return {static_cast<std::int64_t>(dims[0]), static_cast<std::int64_t>(dims[1])};
}

// Reads count values starting at start (one value per row dimension) into buf.
void read_block(hid_t dset, std::vector<hsize_t> start, std::vector<hsize_t> count, void* buf,
                hid_t mem_type, const std::string& what, const std::string& path) {
  h5::H5Id fspace = checked(H5Dget_space(dset), H5Sclose, path, what);
  h5::check(H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(),
                                nullptr),
            path, what);
  hsize_t n = 1;
  for (const hsize_t c : count) n *= c;
  if (n == 0) return;
  h5::H5Id mspace = simple_space({n}, {}, path);
  h5::check(H5Dread(dset, mem_type, mspace.get(), fspace.get(), H5P_DEFAULT, buf), path, what);
}

// Row t of an element's value, checked to be of shape (T, N[, 3]); a constant element's one
// row (1, N) (files of earlier versions stored it at every snapshot: then row t); a
// time-independent element's (N) values. An element the file lacks (earlier versions: species,
// mass) reads as empty.
template <class T>
std::vector<T> read_element_row(hid_t file, const ElementSpec& e, std::int64_t t,
                                std::int64_t n_snap, std::int64_t n, hid_t mem_type,
                                const std::string& path) {
  const std::string name = element_path(e, "value");
  if (e.storage != Storage::series || e.type == Type::i8) {
    if (H5Lexists(file, "/particles/all", H5P_DEFAULT) <= 0 ||
        H5Lexists(file, element_path(e, "").c_str(), H5P_DEFAULT) <= 0)
      return {};
  }
  h5::H5Id dset = open_dataset(file, name, path);
  const std::vector<hsize_t> dims = dataset_dims(dset.get(), name, path);
  std::vector<hsize_t> want, start, count;
  if (e.storage != Storage::fixed) {
    const bool one_row = e.storage == Storage::once && !dims.empty() && dims[0] == 1;
    want.push_back(one_row ? 1 : static_cast<hsize_t>(n_snap));
    start.push_back(one_row ? 0 : static_cast<hsize_t>(t));
    count.push_back(1);
  }
  for (const hsize_t d : row_shape(e, n)) want.push_back(d), start.push_back(0), count.push_back(d);
  if (dims != want)
    throw std::runtime_error(path + ": " + name + " does not have the shape of position/value");
  std::vector<T> out(static_cast<std::size_t>(n) * static_cast<std::size_t>(e.ncomp));
  read_block(dset.get(), start, count, out.data(), mem_type, "read " + name, path);
  return out;
}

std::vector<Vec3> to_vec3(const std::vector<double>& flat) {
  std::vector<Vec3> out(flat.size() / 3);
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = {flat[3 * i], flat[3 * i + 1], flat[3 * i + 2]};
  return out;
}

template <class T>
T read_series_value(hid_t file, const char* leaf, std::int64_t t, hid_t mem_type,
                    const std::string& path) {
  const std::string name = element_path(kElements[0], leaf);
  h5::H5Id dset = open_dataset(file, name, path);
  T value{};
  read_block(dset.get(), {static_cast<hsize_t>(t)}, {1}, &value, mem_type, "read " + name, path);
  return value;
}

std::vector<std::string> read_strings_attr(hid_t file, const std::string& object,
                                           const std::string& name, const std::string& path) {
  const std::string what = "read attribute " + object + "@" + name;
  h5::H5Id attr =
      checked(H5Aopen_by_name(file, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose, path, what);
  h5::H5Id type = checked(H5Aget_type(attr.get()), H5Tclose, path, what);
  if (H5Tget_class(type.get()) != H5T_STRING || H5Tis_variable_str(type.get()) != 0)
    throw std::runtime_error(path + ": " + object + "@" + name + " is not a fixed-length string");
  h5::H5Id space = checked(H5Aget_space(attr.get()), H5Sclose, path, what);
  const auto n =
      static_cast<std::size_t>(h5::check(H5Sget_simple_extent_npoints(space.get()), path, what));
  const std::size_t width = H5Tget_size(type.get());
  std::string buf(n * width, '\0');
  h5::check(H5Aread(attr.get(), type.get(), buf.data()), path, what);
  std::vector<std::string> out;
  for (std::size_t i = 0; i < n; ++i) out.push_back(buf.substr(i * width, width).c_str());
  return out;
}

std::vector<int> read_ints_attr(hid_t file, const std::string& object, const std::string& name,
                                const std::string& path) {
  const std::string what = "read attribute " + object + "@" + name;
  h5::H5Id attr =
      checked(H5Aopen_by_name(file, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose, path, what);
  h5::H5Id space = checked(H5Aget_space(attr.get()), H5Sclose, path, what);
  std::vector<int> out(
      static_cast<std::size_t>(h5::check(H5Sget_simple_extent_npoints(space.get()), path, what)));
  h5::check(H5Aread(attr.get(), H5T_NATIVE_INT, out.data()), path, what);
  return out;
}

}  // namespace

std::int64_t count_snapshots(const std::string& path) {
  h5::H5Id file = open_for_read(path);
  return snapshots_and_particles(file.get(), path).first;
}

std::int64_t count_particles(const std::string& path) {
  h5::H5Id file = open_for_read(path);
  return snapshots_and_particles(file.get(), path).second;
}

ParticleSnapshot read_snapshot(const std::string& path, std::int64_t t) {
  h5::H5Id file = open_for_read(path);
  const auto [n_snap, n] = snapshots_and_particles(file.get(), path);
  if (t < 0 || t >= n_snap)
    throw std::runtime_error(path + ": snapshot " + std::to_string(t) +
                             " requested, the file has " + std::to_string(n_snap));
  const hid_t f = file.get();
  const hid_t dbl = H5T_NATIVE_DOUBLE;
  ParticleSnapshot s;
  s.step = read_series_value<std::int64_t>(f, "step", t, H5T_NATIVE_INT64, path);
  s.time_s = read_series_value<double>(f, "time", t, dbl, path);
  s.position = to_vec3(read_element_row<double>(f, kElements[0], t, n_snap, n, dbl, path));
  s.velocity = to_vec3(read_element_row<double>(f, kElements[1], t, n_snap, n, dbl, path));
  s.angular_velocity = to_vec3(read_element_row<double>(f, kElements[2], t, n_snap, n, dbl, path));
  s.radius = read_element_row<double>(f, kElements[kRadius], t, n_snap, n, dbl, path);
  s.id = read_element_row<std::int64_t>(f, kElements[kId], t, n_snap, n, H5T_NATIVE_INT64, path);
  s.species =
      read_element_row<std::int8_t>(f, kElements[kSpecies], t, n_snap, n, H5T_NATIVE_INT8, path);
  s.mass = read_element_row<double>(f, kElements[kMass], t, n_snap, n, dbl, path);
  return s;
}

std::string snapshot_append_problem(const std::string& path, std::int64_t n_total) {
  h5::silence_errors();
  if (H5Fis_hdf5(path.c_str()) <= 0) return path + ": missing, or not an HDF5 file";
  try {
    h5::H5Id file = open_for_read(path);
    const hid_t f = file.get();
    const auto [n_snap, n] = snapshots_and_particles(f, path);
    if (n != n_total)
      return path + ": holds " + std::to_string(n) + " particles, the run " +
             std::to_string(n_total);
    for (const ElementSpec& e : kElements) {
      if (H5Lexists(f, element_path(e, "").c_str(), H5P_DEFAULT) <= 0)
        return path + ": has no " + element_path(e, "") + " (written by an earlier sbdem)";
      h5::H5Id dset = open_dataset(f, element_path(e, "value"), path);
      const std::vector<hsize_t> dims = dataset_dims(dset.get(), e.name, path);
      const hsize_t rows = e.storage == Storage::fixed ? 0 : dims.at(0);
      if (e.storage == Storage::series ? rows != static_cast<hsize_t>(n_snap) : rows > 1)
        return path + ": " + element_path(e, "value") + " has " + std::to_string(rows) +
               " rows (written by an earlier sbdem, or cut short)";
    }
    h5::H5Id step = open_dataset(f, element_path(kElements[kPosition], "step"), path);
    if (dataset_dims(step.get(), "step", path).at(0) != static_cast<hsize_t>(n_snap))
      return path + ": its step dataset does not match its snapshots (cut short?)";
  } catch (const std::exception& ex) {
    return ex.what();
  }
  return "";
}

H5mdInfo read_h5md_info(const std::string& path) {
  h5::H5Id file = open_for_read(path);
  const hid_t f = file.get();
  H5mdInfo info;
  const std::vector<int> version = read_ints_attr(f, "/h5md", "version", path);
  if (version.size() != 2) throw std::runtime_error(path + ": /h5md@version is not of size 2");
  info.version = {version[0], version[1]};
  info.author = read_strings_attr(f, "/h5md/author", "name", path).at(0);
  info.creator = read_strings_attr(f, "/h5md/creator", "name", path).at(0);
  info.creator_version = read_strings_attr(f, "/h5md/creator", "version", path).at(0);
  info.box_dimension = read_ints_attr(f, "/particles/all/box", "dimension", path).at(0);
  info.box_boundary = read_strings_attr(f, "/particles/all/box", "boundary", path);
  return info;
}

}  // namespace sbdem
