// The typed HDF5 layer of io/ (private to src/io): the only code the H5MD snapshots, the
// checkpoints and fields.h5 use to reach HDF5.
// - Errors: every call is checked; a failure throws std::runtime_error "PATH: HDF5 could not
//   WHAT (the innermost message of HDF5's error stack)"; automatic printing is off.
// - Handles: H5Id owns one identifier and closes it with the matching H5?close.
// - Files: a File knows its path (for messages) and its transfer list: H5P_DEFAULT when opened
//   serially, a collective MPI-IO list when opened in parallel by every rank of a
//   communicator (collective metadata reads and writes too).
// - Types: Type<T> maps an element type once (file type little-endian, memory type native;
//   Vec3 is a row of three float64). Strings are fixed-length (Pad::nullterm: width = length
//   + 1; Pad::nullpad: width = length, at least 1) or variable-length.
// - Agreement: on a parallel file the calls that move data or metadata to the disk
//   (write_block, write_string_dataset, flush, close) agree on their outcome over the file's
//   ranks. A write that fails on any rank (a full disk, a quota) throws RunFailure with the
//   same message, naming the file and the cause, on every rank at the same call, so the ranks
//   unwind through the same collective closes instead of waiting in different collectives.
//   A parallel file left by any other exception (one rank's own) is not closed: the job is
//   aborted, and a collective close would wait for ranks that are elsewhere.
// - Blocks: write_block / read_block move a hyperslab (start, count per dimension) between a
//   dataset and a contiguous buffer. On a parallel file every rank calls write_block, one
//   with an empty block taking part with nothing selected, so a distributed dataset is one
//   collective H5Dwrite however its rows are spread.
#pragma once
#include <hdf5.h>
#include <mpi.h>

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "sbdem/core/vec3.hpp"

namespace sbdem::h5 {

// ---------------------------------------------------------------- errors and handles

// The innermost message of HDF5's error stack ("" if none); clears the stack.
std::string innermost_message();
[[noreturn]] void fail(const std::string& path, const std::string& what);
template <class T>
T check(T status, const std::string& path, const std::string& what) {
  if (status < 0) fail(path, what);
  return status;
}
void silence_errors();  // no automatic printing of the error stack

class H5Id {
 public:
  using Closer = herr_t (*)(hid_t);
  H5Id() = default;
  H5Id(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  H5Id(H5Id&& o) noexcept : id_(std::exchange(o.id_, -1)), closer_(o.closer_) {}
  H5Id& operator=(H5Id&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, -1);
      closer_ = o.closer_;
    }
    return *this;
  }
  H5Id(const H5Id&) = delete;
  H5Id& operator=(const H5Id&) = delete;
  ~H5Id() { reset(); }
  hid_t get() const { return id_; }
  // Closes now; returns the HDF5 status (0 if nothing was open).
  herr_t reset() {
    const herr_t status = id_ >= 0 && closer_ != nullptr ? closer_(id_) : 0;
    id_ = -1;
    return status;
  }
  void release() { id_ = -1; }  // forgets the identifier without closing it

 private:
  hid_t id_ = -1;
  Closer closer_ = nullptr;
};

// The identifier a call returned, owned, or the error naming path and what.
inline H5Id checked(hid_t id, H5Id::Closer closer, const std::string& path,
                    const std::string& what) {
  return H5Id(check(id, path, what), closer);
}

// ---------------------------------------------------------------- files

enum class Access { read, read_write };

struct FileOptions {
  bool format_v18 = false;        // objects in the 1.8 format or later (libver bounds)
  bool dense_attributes = false;  // create: attributes in dense storage (no 64 KiB limit)
  bool file_lock = false;         // open: take the file lock (ignored where locks are off)
};

class File {
 public:
  File() = default;
  // Serial: one process creates (truncating) or opens the file.
  static File create(const std::string& path, const FileOptions& options = {});
  static File open(const std::string& path, Access access, const FileOptions& options = {});
  // The same, or nothing when HDF5 cannot open the file (innermost_message() says why).
  static std::optional<File> try_open(const std::string& path, Access access,
                                      const FileOptions& options = {});
  // Parallel: every rank of comm creates (truncating) or opens the file for writing, with the
  // MPI-IO driver, format 1.8 or later and collective metadata operations.
  static File create_parallel(const std::string& path, MPI_Comm comm);
  static File open_parallel(const std::string& path, MPI_Comm comm);

  hid_t id() const { return id_.get(); }
  const std::string& path() const { return path_; }
  hid_t transfer() const { return dxpl_.get() >= 0 ? dxpl_.get() : H5P_DEFAULT; }
  bool is_open() const { return id_.get() >= 0; }
  bool is_parallel() const { return comm_ != MPI_COMM_NULL; }
  MPI_Comm comm() const { return comm_; }
  // Closes the transfer list and the file; the HDF5 status. On a parallel file the close is
  // collective and agreed (a failure on any rank throws RunFailure on every rank).
  herr_t close();
  void flush() const;  // collective and agreed on a parallel file

  File(File&& o) noexcept
      : path_(std::move(o.path_)),
        id_(std::move(o.id_)),
        dxpl_(std::move(o.dxpl_)),
        comm_(std::exchange(o.comm_, MPI_COMM_NULL)) {}
  File& operator=(File&& o) noexcept {
    path_ = std::move(o.path_);
    id_ = std::move(o.id_);
    dxpl_ = std::move(o.dxpl_);
    comm_ = std::exchange(o.comm_, MPI_COMM_NULL);
    return *this;
  }
  ~File();

 private:
  static File parallel(const std::string& path, MPI_Comm comm, bool create);
  std::string path_;
  H5Id id_, dxpl_;  // the file; the collective transfer list of a parallel file
  MPI_Comm comm_ = MPI_COMM_NULL;
};

// Collective on a parallel file: throws RunFailure on every rank when status < 0 on any rank
// ("PATH: HDF5 could not WHAT (detail)", with the free space of the file system when it is
// full); on a serial file the same as check().
void agree(const File& f, herr_t status, const std::string& what);

// Is the file at path an HDF5 file (false if missing)?
bool is_hdf5(const std::string& path);

// The CRC-32 of a file's integer and floating-point datasets (fields.h5's checksum_crc32):
// zlib's crc32 chained from 0 over the datasets in byte order of their paths (no leading
// slash), for each its path, then its values as stored (little-endian), row-major. Other
// datasets (strings) are left out.
std::uint64_t datasets_crc32(const File& f);

// ---------------------------------------------------------------- element types

template <class T>
struct Type;
template <>
struct Type<std::int8_t> {
  static hid_t file() { return H5T_STD_I8LE; }
  static hid_t memory() { return H5T_NATIVE_INT8; }
  static constexpr int components = 1;
};
template <>
struct Type<std::uint8_t> {
  static hid_t file() { return H5T_STD_U8LE; }
  static hid_t memory() { return H5T_NATIVE_UINT8; }
  static constexpr int components = 1;
};
template <>
struct Type<std::int32_t> {
  static hid_t file() { return H5T_STD_I32LE; }
  static hid_t memory() { return H5T_NATIVE_INT32; }
  static constexpr int components = 1;
};
template <>
struct Type<std::int64_t> {
  static hid_t file() { return H5T_STD_I64LE; }
  static hid_t memory() { return H5T_NATIVE_INT64; }
  static constexpr int components = 1;
};
template <>
struct Type<std::uint64_t> {
  static hid_t file() { return H5T_STD_U64LE; }
  static hid_t memory() { return H5T_NATIVE_UINT64; }
  static constexpr int components = 1;
};
template <>
struct Type<double> {
  static hid_t file() { return H5T_IEEE_F64LE; }
  static hid_t memory() { return H5T_NATIVE_DOUBLE; }
  static constexpr int components = 1;
};
template <>
struct Type<Vec3> {  // one row of three float64
  static hid_t file() { return H5T_IEEE_F64LE; }
  static hid_t memory() { return H5T_NATIVE_DOUBLE; }
  static constexpr int components = 3;
};

// The shape of rows of T: (rows) or (rows, 3).
template <class T>
std::vector<hsize_t> rows_shape(std::int64_t rows) {
  std::vector<hsize_t> dims{static_cast<hsize_t>(rows)};
  if (Type<T>::components > 1) dims.push_back(static_cast<hsize_t>(Type<T>::components));
  return dims;
}

// "(N,)" or "(N, 3)", as numpy writes shapes.
std::string shape_text(const std::vector<hsize_t>& dims);

enum class Pad { nullterm, nullpad };
// A fixed-length string type for a string of length bytes (its width: see the top).
H5Id string_type(const File& f, std::size_t length, Pad pad);
// A variable-length string type, ASCII or UTF-8.
H5Id vl_string_type(const File& f, bool utf8);

// ---------------------------------------------------------------- groups and links

// A group; with track_order its links remember their creation order.
H5Id make_group(const File& f, hid_t loc, const std::string& name, bool track_order = false);
H5Id open_group(const File& f, hid_t loc, const std::string& name);
// Does the link name (a path from loc) exist? Every prefix is checked, so a missing group is
// an answer, not an HDF5 error.
bool exists(hid_t loc, const std::string& name);
enum class Order { name, creation };
std::vector<std::string> link_names(const File& f, hid_t group, Order order);
void hard_link(const File& f, const std::string& target, const std::string& name);
void remove_link(const File& f, const std::string& name);

// ---------------------------------------------------------------- datasets

inline constexpr hsize_t kUnlimited = H5S_UNLIMITED;  // a dimension's limit: none

// How a dataset is created: its shape, limits (empty: its shape), chunk shape (empty:
// contiguous), early allocation with no fill (what parallel HDF5 writes need), fill value.
struct Layout {
  std::vector<hsize_t> dims{}, maxdims{}, chunk{};
  bool allocate_early = false;
  std::optional<double> fill{};  // of a float64 dataset
};

H5Id create_dataset(const File& f, hid_t loc, const std::string& name, hid_t file_type,
                    const Layout& layout);
H5Id open_dataset(const File& f, hid_t loc, const std::string& name);
std::vector<hsize_t> dims_of(const File& f, hid_t dset, const std::string& name);
void set_extent(const File& f, hid_t dset, const std::vector<hsize_t>& dims,
                const std::string& name);

// The whole dataset from data (serial).
void write_whole(const File& f, hid_t dset, hid_t mem_type, const void* data,
                 const std::string& name);
template <class T>
void write_whole(const File& f, hid_t dset, const T* data, const std::string& name) {
  write_whole(f, dset, Type<T>::memory(), data, name);
}
// Whole dataset of dims from data (serial), created with the default layout; returned open.
H5Id write_dataset(const File& f, hid_t loc, const std::string& name,
                   const std::vector<hsize_t>& dims, hid_t file_type, hid_t mem_type,
                   const void* data);
template <class T>
H5Id write_dataset(const File& f, hid_t loc, const std::string& name,
                   const std::vector<hsize_t>& dims, const T* data) {
  return write_dataset(f, loc, name, dims, Type<T>::file(), Type<T>::memory(), data);
}

// A block of a dataset: start and count per dimension (a 0 in count: nothing).
struct Block {
  std::vector<hsize_t> start, count;
  hsize_t size() const;
};
// This rank's block of dset from buf (block.size() values of mem_type); collective on a
// parallel file (an empty block takes part with nothing selected).
void write_block(const File& f, hid_t dset, hid_t mem_type, const Block& block, const void* buf,
                 const std::string& what);
void read_block(const File& f, hid_t dset, hid_t mem_type, const Block& block, void* buf,
                const std::string& what);

// The whole dataset into buf (as many values of mem_type as its dims hold; none: no read).
void read_whole(const File& f, hid_t dset, hid_t mem_type, void* buf, const std::string& name);
template <class T>
std::vector<T> read_all(const File& f, hid_t dset, const std::string& name) {
  std::size_t n = 1;
  for (const hsize_t d : dims_of(f, dset, name)) n *= d;
  std::vector<T> out(n / Type<T>::components);
  if (!out.empty()) read_whole(f, dset, Type<T>::memory(), out.data(), name);
  return out;
}

// A scalar string dataset: fixed-length (pad), written by this rank only when writes is set
// (on a parallel file every rank calls it), or variable-length UTF-8 (serial).
void write_string_dataset(const File& f, hid_t loc, const std::string& name,
                          const std::string& value, Pad pad, bool writes = true);
void write_vl_string_dataset(const File& f, hid_t loc, const std::string& name,
                             const std::string& value);
// A 1-D dataset of variable-length ASCII strings, returned open.
H5Id write_vl_strings(const File& f, hid_t loc, const std::string& name,
                      const std::vector<std::string>& values);
// A fixed-length string dataset's value (up to its first NUL).
std::string read_string_dataset(const File& f, const std::string& name);

// A virtual dataset name of shape view_dims whose one mapping is the block of the dataset
// source (of shape source_dims) in this same file; metadata only (collective in parallel).
void create_view(const File& f, const std::string& name, hid_t file_type,
                 const std::vector<hsize_t>& view_dims, const std::string& source,
                 const std::vector<hsize_t>& source_dims, const Block& block);

// Dimension scales (netCDF-4 dimensions; HDF5's high-level H5DS API).
void set_scale(const File& f, hid_t dset, const std::string& name);
void attach_scale(const File& f, hid_t dset, hid_t scale, unsigned dim, const std::string& name);
bool is_scale(const File& f, hid_t dset, const std::string& name);

// ---------------------------------------------------------------- attributes

// A scalar attribute, or a 1-D one of the values.
void write_attr(const File& f, hid_t obj, const std::string& name, hid_t file_type, hid_t mem_type,
                const void* value, const std::vector<hsize_t>& dims);
template <class T>
void write_attr(const File& f, hid_t obj, const std::string& name, const T& value) {
  write_attr(f, obj, name, Type<T>::file(), Type<T>::memory(), &value, {});
}
template <class T>
void write_attr(const File& f, hid_t obj, const std::string& name, const std::vector<T>& values) {
  write_attr(f, obj, name, Type<T>::file(), Type<T>::memory(), values.data(), {values.size()});
}
// A scalar fixed-length string attribute.
void write_string_attr(const File& f, hid_t obj, const std::string& name, const std::string& value,
                       Pad pad = Pad::nullterm);
// A 1-D fixed-length string attribute (NUL-terminated, as wide as the longest + 1).
void write_strings_attr(const File& f, hid_t obj, const std::string& name,
                        const std::vector<std::string>& values);
// A scalar variable-length ASCII string attribute (h5py reads it as str).
void write_vl_string_attr(const File& f, hid_t obj, const std::string& name,
                          const std::string& value);

bool has_attr(hid_t loc, const std::string& object, const std::string& name);
// The attribute name of the object at object (a path from loc).
H5Id open_attr(const File& f, hid_t loc, const std::string& object, const std::string& name);
std::vector<std::string> attr_names(const File& f, hid_t obj);
enum class Class { string, integer, other };
Class attr_class(const File& f, hid_t attr, const std::string& name);
std::size_t attr_size(const File& f, hid_t attr, const std::string& name);  // its elements
void read_attr(const File& f, hid_t attr, hid_t mem_type, void* buf, const std::string& name);
// All values of an attribute, as T.
template <class T>
std::vector<T> read_attr(const File& f, hid_t attr, const std::string& name) {
  std::vector<T> out(attr_size(f, attr, name));
  read_attr(f, attr, Type<T>::memory(), out.data(), name);
  return out;
}
// A fixed-length string attribute's values (each up to its first NUL); throws naming it if
// it is not a fixed-length string.
std::vector<std::string> read_strings_attr(const File& f, hid_t attr, const std::string& name);

}  // namespace sbdem::h5
