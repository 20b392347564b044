// The HDF5 layer shared by the io/ writers and readers (private to src/io: H5MD snapshots,
// checkpoints, fields.h5): errors become std::runtime_error naming the file, the operation and
// HDF5's innermost message; H5Id owns one identifier and closes it with the matching H5?close;
// checked() makes one from a call's result; dataspaces, string types and groups once.
#pragma once
#include <hdf5.h>

#include <algorithm>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace sbdem::h5 {

inline herr_t keep_innermost(unsigned n, const H5E_error2_t* err, void* data) {
  if (n == 0 && err->desc != nullptr) *static_cast<std::string*>(data) = err->desc;
  return 0;
}

[[noreturn]] inline void fail(const std::string& path, const std::string& what) {
  std::string detail;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, keep_innermost, &detail);
  H5Eclear2(H5E_DEFAULT);
  std::string msg = path + ": HDF5 could not " + what;
  if (!detail.empty()) msg += " (" + detail + ")";
  throw std::runtime_error(msg);
}

template <class T>
T check(T status, const std::string& path, const std::string& what) {
  if (status < 0) fail(path, what);
  return status;
}

inline void silence_errors() {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
}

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
  herr_t close() { return reset(); }

 private:
  hid_t id_ = -1;
  Closer closer_ = nullptr;
};

// The identifier a call returned, owned, or the error naming path and what.
inline H5Id checked(hid_t id, H5Id::Closer closer, const std::string& path,
                    const std::string& what) {
  return H5Id(check(id, path, what), closer);
}

// A simple dataspace of dims (maxdims: its limits, empty for dims).
inline H5Id simple_space(const std::vector<hsize_t>& dims, const std::vector<hsize_t>& maxdims,
                         const std::string& path) {
  return checked(H5Screate_simple(static_cast<int>(dims.size()), dims.data(),
                                  maxdims.empty() ? nullptr : maxdims.data()),
                 H5Sclose, path, "create a dataspace");
}
inline H5Id simple_space(const std::vector<hsize_t>& dims, const std::string& path) {
  return simple_space(dims, {}, path);
}
inline H5Id scalar_space(const std::string& path) {
  return checked(H5Screate(H5S_SCALAR), H5Sclose, path, "create a scalar dataspace");
}

// A fixed-length string type of length bytes, padded as pad says (H5T_STR_NULLPAD,
// H5T_STR_NULLTERM).
inline H5Id string_type(std::size_t length, H5T_str_t pad, const std::string& path) {
  H5Id type = checked(H5Tcopy(H5T_C_S1), H5Tclose, path, "make a string type");
  check(H5Tset_size(type.get(), length), path, "size a string type");
  check(H5Tset_strpad(type.get(), pad), path, "pad a string type");
  return type;
}

// A group; with track_order its links remember their creation order (named arrays keep
// their order when read back).
inline H5Id make_group(hid_t parent, const std::string& name, const std::string& path,
                       bool track_order = false) {
  const std::string what = "create group " + name;
  if (!track_order)
    return checked(H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                   H5Gclose, path, what);
  H5Id gcpl = checked(H5Pcreate(H5P_GROUP_CREATE), H5Pclose, path, what);
  check(H5Pset_link_creation_order(gcpl.get(), H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED), path,
        what);
  return checked(H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, gcpl.get(), H5P_DEFAULT), H5Gclose,
                 path, what);
}

// A file opened (or, with create, truncated) by every rank of comm through MPI-IO, with
// collective metadata operations, and its collective transfer list.
struct ParallelFile {
  H5Id file, dxpl;
};
inline ParallelFile open_parallel(const std::string& path, MPI_Comm comm, bool create) {
  const std::string what = std::string(create ? "create" : "open") + " the file (parallel, MPI-IO)";
  H5Id fapl = checked(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, path, what);
  check(H5Pset_fapl_mpio(fapl.get(), comm, MPI_INFO_NULL), path, what);
  check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_LATEST), path, what);
  check(H5Pset_all_coll_metadata_ops(fapl.get(), true), path, what);
  check(H5Pset_coll_metadata_write(fapl.get(), true), path, what);
  ParallelFile f;
  f.file = create ? checked(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()),
                            H5Fclose, path, what)
                  : checked(H5Fopen(path.c_str(), H5F_ACC_RDWR, fapl.get()), H5Fclose, path, what);
  f.dxpl = checked(H5Pcreate(H5P_DATASET_XFER), H5Pclose, path, "create a transfer list");
  check(H5Pset_dxpl_mpio(f.dxpl.get(), H5FD_MPIO_COLLECTIVE), path, "set collective transfers");
  return f;
}

}  // namespace sbdem::h5
