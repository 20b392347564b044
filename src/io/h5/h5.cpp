// The typed HDF5 layer (h5.hpp): each function makes its property lists, dataspaces and types,
// makes one or two HDF5 calls and checks each; the identifiers it makes close when it returns.
// Over 400 lines: the whole HDF5 vocabulary of io/ (files, groups, datasets, blocks, strings,
// attributes, scales) in one place, each piece a few lines.
#include "h5.hpp"

#include <hdf5_hl.h>
#include <sys/statvfs.h>
#include <zlib.h>

#include <algorithm>
#include <exception>
#include <stdexcept>

#include "sbdem/core/error.hpp"
#include "sbdem/domain/collective.hpp"

namespace sbdem::h5 {

// ---------------------------------------------------------------- errors

namespace {
herr_t keep_innermost(unsigned n, const H5E_error2_t* err, void* data) {
  if (n == 0 && err->desc != nullptr) *static_cast<std::string*>(data) = err->desc;
  return 0;
}
}  // namespace

std::string innermost_message() {
  std::string detail;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, keep_innermost, &detail);
  H5Eclear2(H5E_DEFAULT);
  return detail;
}

namespace {
// Whether the file system holding path is (nearly) full: a note for the message, or "".
std::string full_disk_note(const std::string& path) {
  const std::size_t slash = path.rfind('/');
  const std::string dir =
      slash == std::string::npos ? "." : path.substr(0, std::max<std::size_t>(slash, 1));
  struct statvfs fs {};
  if (::statvfs(dir.c_str(), &fs) != 0) return "";
  const double free_bytes = static_cast<double>(fs.f_bavail) * static_cast<double>(fs.f_frsize);
  if (free_bytes >= 1048576.0) return "";
  return "; no space left on the device: " + std::to_string(static_cast<long long>(free_bytes)) +
         " bytes free in " + dir;
}

std::string failure_text(const std::string& path, const std::string& what) {
  const std::string detail = innermost_message();
  std::string msg = path + ": HDF5 could not " + what;
  if (!detail.empty()) msg += " (" + detail + ")";
  return msg + full_disk_note(path);
}
}  // namespace

void fail(const std::string& path, const std::string& what) {
  throw std::runtime_error(failure_text(path, what));
}

namespace {
[[noreturn]] void throw_agreed(const std::string& text);
}  // namespace

void agree(const File& f, herr_t status, const std::string& what) {
  if (!f.is_parallel()) {
    check(status, f.path(), what);
    return;
  }
  const RankMessage m = first_message(f.comm(), status < 0 ? failure_text(f.path(), what) : "");
  if (!m.empty())
    throw_agreed(size_of(f.comm()) > 1 ? m.text + " (on rank " + std::to_string(m.rank) + ")"
                                       : m.text);
}

void silence_errors() {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
}

namespace {

H5Id simple_space(const File& f, const std::vector<hsize_t>& dims,
                  const std::vector<hsize_t>& maxdims = {}) {
  return checked(H5Screate_simple(static_cast<int>(dims.size()), dims.data(),
                                  maxdims.empty() ? nullptr : maxdims.data()),
                 H5Sclose, f.path(), "create a dataspace");
}
H5Id scalar_space(const File& f) {
  return checked(H5Screate(H5S_SCALAR), H5Sclose, f.path(), "create a scalar dataspace");
}

// A 1-D memory space of n values (nothing selected when n is 0).
H5Id memory_space(const File& f, hsize_t n) {
  H5Id space = simple_space(f, {std::max<hsize_t>(n, 1)});
  if (n == 0) check(H5Sselect_none(space.get()), f.path(), "select nothing in memory");
  return space;
}

// The block selected in a dataset's file space (nothing when it is empty).
H5Id file_space(const File& f, hid_t dset, const Block& b, const std::string& what) {
  H5Id space = checked(H5Dget_space(dset), H5Sclose, f.path(), what);
  if (b.size() == 0)
    check(H5Sselect_none(space.get()), f.path(), what);
  else
    check(H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, b.start.data(), nullptr, b.count.data(),
                              nullptr),
          f.path(), what);
  return space;
}

H5Id file_access(const std::string& path, const FileOptions& o, const std::string& what) {
  if (!o.format_v18 && !o.file_lock) return {};
  H5Id fapl = checked(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, path, what);
  if (o.format_v18)
    check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_LATEST), path, what);
  if (o.file_lock) check(H5Pset_file_locking(fapl.get(), true, true), path, what);
  return fapl;
}

hid_t or_default(const H5Id& plist) {
  return plist.get() >= 0 ? plist.get() : H5P_DEFAULT;
}

}  // namespace

// ---------------------------------------------------------------- files

File File::create(const std::string& path, const FileOptions& o) {
  const std::string what = "create the file";
  H5Id fcpl;
  if (o.dense_attributes) {
    fcpl = checked(H5Pcreate(H5P_FILE_CREATE), H5Pclose, path, "make a file creation list");
    check(H5Pset_attr_phase_change(fcpl.get(), 0, 0), path, "ask for dense attribute storage");
  }
  const H5Id fapl = file_access(path, o, what);
  File f;
  f.path_ = path;
  f.id_ = checked(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, or_default(fcpl), or_default(fapl)),
                  H5Fclose, path, what);
  return f;
}

std::optional<File> File::try_open(const std::string& path, Access access, const FileOptions& o) {
  const H5Id fapl = file_access(path, o, "open the file");
  const unsigned flags = access == Access::read ? H5F_ACC_RDONLY : H5F_ACC_RDWR;
  const hid_t id = H5Fopen(path.c_str(), flags, or_default(fapl));
  if (id < 0) return std::nullopt;
  File f;
  f.path_ = path;
  f.id_ = H5Id(id, H5Fclose);
  return f;
}

File File::open(const std::string& path, Access access, const FileOptions& o) {
  std::optional<File> f = try_open(path, access, o);
  if (!f)
    fail(path, access == Access::read ? "open the file for reading" : "open the file to write");
  return std::move(*f);
}

File File::parallel(const std::string& path, MPI_Comm comm, bool create) {
  const std::string what = std::string(create ? "create" : "open") + " the file (parallel, MPI-IO)";
  H5Id fapl = checked(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, path, what);
  check(H5Pset_fapl_mpio(fapl.get(), comm, MPI_INFO_NULL), path, what);
  check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_LATEST), path, what);
  check(H5Pset_all_coll_metadata_ops(fapl.get(), true), path, what);
  check(H5Pset_coll_metadata_write(fapl.get(), true), path, what);
  // Closing the file closes whatever of it is still open: after a failed write (a full disk)
  // a weak close would leave the file to the library's exit, which runs after MPI_Finalize
  // freed its communicator (a crash there).
  check(H5Pset_fclose_degree(fapl.get(), H5F_CLOSE_STRONG), path, what);
  File f;
  f.path_ = path;
  f.comm_ = comm;
  f.id_ = checked(create ? H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get())
                         : H5Fopen(path.c_str(), H5F_ACC_RDWR, fapl.get()),
                  H5Fclose, path, what);
  f.dxpl_ = checked(H5Pcreate(H5P_DATASET_XFER), H5Pclose, path, "create a transfer list");
  check(H5Pset_dxpl_mpio(f.dxpl_.get(), H5FD_MPIO_COLLECTIVE), path, "set collective transfers");
  return f;
}

File File::create_parallel(const std::string& path, MPI_Comm comm) {
  return parallel(path, comm, true);
}
File File::open_parallel(const std::string& path, MPI_Comm comm) {
  return parallel(path, comm, false);
}

herr_t File::close() {
  const herr_t status = std::min(dxpl_.reset(), id_.reset());
  if (is_parallel()) {
    const MPI_Comm comm = std::exchange(comm_, MPI_COMM_NULL);
    const RankMessage m =
        first_message(comm, status < 0 ? failure_text(path_, "close the file") : "");
    if (!m.empty()) throw_agreed(m.text);
  }
  return status;
}

namespace {
// The number of exceptions in flight right after agree() threw its RunFailure (-1: none).
thread_local int agreed_unwinding = -1;
[[noreturn]] void throw_agreed(const std::string& text) {
  agreed_unwinding = std::uncaught_exceptions() + 1;
  throw RunFailure(text);
}
}  // namespace

// A parallel file is closed collectively: while an exception unwinds it is closed only when
// that exception is an agreed failure (every rank unwinds through this close); after one
// rank's own exception the handles are left to the job's abort.
File::~File() {
  if (is_parallel() && is_open() && std::uncaught_exceptions() > 0 &&
      std::uncaught_exceptions() != agreed_unwinding) {
    dxpl_.release();
    id_.release();
  }
}

void File::flush() const {
  agree(*this, H5Fflush(id(), H5F_SCOPE_GLOBAL), "flush the file");
}

bool is_hdf5(const std::string& path) {
  return H5Fis_hdf5(path.c_str()) > 0;
}

namespace {
herr_t collect_link(hid_t, const char* name, const H5L_info_t* info, void* out) {
  if (info->type == H5L_TYPE_HARD) static_cast<std::vector<std::string>*>(out)->push_back(name);
  return 0;
}

// Adds a numeric dataset's path and stored bytes to crc (other objects leave it as it is).
uLong add_dataset(const File& f, const std::string& name, uLong crc) {
  const hid_t id = H5Dopen2(f.id(), name.c_str(), H5P_DEFAULT);
  if (id < 0) {  // a group
    H5Eclear2(H5E_DEFAULT);
    return crc;
  }
  const H5Id dset(id, H5Dclose);
  const H5Id type = checked(H5Dget_type(id), H5Tclose, f.path(), "read the type of " + name);
  const H5T_class_t cls = H5Tget_class(type.get());
  if (cls != H5T_INTEGER && cls != H5T_FLOAT) return crc;
  crc = crc32(crc, reinterpret_cast<const Bytef*>(name.data()), static_cast<uInt>(name.size()));
  const H5Id space = checked(H5Dget_space(id), H5Sclose, f.path(), "read the shape of " + name);
  const hssize_t n = H5Sget_simple_extent_npoints(space.get());
  if (H5Sget_simple_extent_type(space.get()) == H5S_NULL || n <= 0) return crc;
  std::vector<unsigned char> bytes(static_cast<std::size_t>(n) * H5Tget_size(type.get()));
  read_whole(f, id, type.get(), bytes.data(), name);  // the file's own type: its bytes
  return crc32(crc, bytes.data(), static_cast<uInt>(bytes.size()));
}
}  // namespace

std::uint64_t datasets_crc32(const File& f) {
  std::vector<std::string> names;
  check(H5Lvisit(f.id(), H5_INDEX_NAME, H5_ITER_INC, collect_link, &names), f.path(),
        "list the datasets");
  std::sort(names.begin(), names.end());
  uLong crc = crc32(0L, Z_NULL, 0);
  for (const std::string& name : names) crc = add_dataset(f, name, crc);
  return crc;
}

// ---------------------------------------------------------------- types

std::string shape_text(const std::vector<hsize_t>& dims) {
  std::string s = "(";
  for (std::size_t i = 0; i < dims.size(); ++i) s += (i ? ", " : "") + std::to_string(dims[i]);
  return s + (dims.size() == 1 ? ",)" : ")");
}

H5Id string_type(const File& f, std::size_t length, Pad pad) {
  const std::size_t width = pad == Pad::nullterm ? length + 1 : std::max<std::size_t>(1, length);
  H5Id type = checked(H5Tcopy(H5T_C_S1), H5Tclose, f.path(), "make a string type");
  check(H5Tset_size(type.get(), width), f.path(), "size a string type");
  check(H5Tset_strpad(type.get(), pad == Pad::nullterm ? H5T_STR_NULLTERM : H5T_STR_NULLPAD),
        f.path(), "pad a string type");
  return type;
}

H5Id vl_string_type(const File& f, bool utf8) {
  H5Id type = checked(H5Tcopy(H5T_C_S1), H5Tclose, f.path(), "make a string type");
  check(H5Tset_size(type.get(), H5T_VARIABLE), f.path(), "size a string type");
  if (utf8) check(H5Tset_cset(type.get(), H5T_CSET_UTF8), f.path(), "make a UTF-8 string type");
  return type;
}

// ---------------------------------------------------------------- groups and links

H5Id make_group(const File& f, hid_t loc, const std::string& name, bool track_order) {
  const std::string what = "create group " + name;
  H5Id gcpl;
  if (track_order) {
    gcpl = checked(H5Pcreate(H5P_GROUP_CREATE), H5Pclose, f.path(), what);
    check(H5Pset_link_creation_order(gcpl.get(), H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED),
          f.path(), what);
  }
  return checked(H5Gcreate2(loc, name.c_str(), H5P_DEFAULT, or_default(gcpl), H5P_DEFAULT),
                 H5Gclose, f.path(), what);
}

H5Id open_group(const File& f, hid_t loc, const std::string& name) {
  return checked(H5Gopen2(loc, name.c_str(), H5P_DEFAULT), H5Gclose, f.path(),
                 "open group " + name);
}

bool exists(hid_t loc, const std::string& name) {
  std::size_t pos = 0;
  while ((pos = name.find('/', pos + 1)) != std::string::npos)
    if (H5Lexists(loc, name.substr(0, pos).c_str(), H5P_DEFAULT) <= 0) return false;
  return H5Lexists(loc, name.c_str(), H5P_DEFAULT) > 0;
}

std::vector<std::string> link_names(const File& f, hid_t group, Order order) {
  const H5_index_t index = order == Order::name ? H5_INDEX_NAME : H5_INDEX_CRT_ORDER;
  const std::string what = "list the members of a group";
  H5G_info_t gi;
  check(H5Gget_info(group, &gi), f.path(), what);
  std::vector<std::string> out;
  for (hsize_t i = 0; i < gi.nlinks; ++i) {
    const ssize_t len =
        check(H5Lget_name_by_idx(group, ".", index, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT),
              f.path(), what);
    std::string name(static_cast<std::size_t>(len) + 1, '\0');
    check(H5Lget_name_by_idx(group, ".", index, H5_ITER_INC, i, name.data(), name.size(),
                             H5P_DEFAULT),
          f.path(), what);
    name.resize(static_cast<std::size_t>(len));
    out.push_back(name);
  }
  return out;
}

void hard_link(const File& f, const std::string& target, const std::string& name) {
  check(H5Lcreate_hard(f.id(), target.c_str(), f.id(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT),
        f.path(), "link " + name);
}

void remove_link(const File& f, const std::string& name) {
  check(H5Ldelete(f.id(), name.c_str(), H5P_DEFAULT), f.path(), "delete " + name);
}

// ---------------------------------------------------------------- datasets

H5Id create_dataset(const File& f, hid_t loc, const std::string& name, hid_t file_type,
                    const Layout& l) {
  const std::string what = "create dataset " + name;
  H5Id space = simple_space(f, l.dims, l.maxdims);
  H5Id dcpl;
  if (!l.chunk.empty() || l.allocate_early || l.fill) {
    dcpl = checked(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, f.path(), what);
    if (!l.chunk.empty())
      check(H5Pset_chunk(dcpl.get(), static_cast<int>(l.chunk.size()), l.chunk.data()), f.path(),
            what);
    if (l.allocate_early) {
      check(H5Pset_alloc_time(dcpl.get(), H5D_ALLOC_TIME_EARLY), f.path(), what);
      check(H5Pset_fill_time(dcpl.get(), H5D_FILL_TIME_NEVER), f.path(), what);
    }
    if (l.fill) check(H5Pset_fill_value(dcpl.get(), H5T_NATIVE_DOUBLE, &*l.fill), f.path(), what);
  }
  return checked(H5Dcreate2(loc, name.c_str(), file_type, space.get(), H5P_DEFAULT,
                            or_default(dcpl), H5P_DEFAULT),
                 H5Dclose, f.path(), what);
}

H5Id open_dataset(const File& f, hid_t loc, const std::string& name) {
  return checked(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), H5Dclose, f.path(),
                 "open dataset " + name);
}

std::vector<hsize_t> dims_of(const File& f, hid_t dset, const std::string& name) {
  H5Id space = checked(H5Dget_space(dset), H5Sclose, f.path(), "query the shape of " + name);
  const int rank = check(H5Sget_simple_extent_ndims(space.get()), f.path(), "query " + name);
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  check(H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr), f.path(), "query " + name);
  return dims;
}

void set_extent(const File& f, hid_t dset, const std::vector<hsize_t>& dims,
                const std::string& name) {
  check(H5Dset_extent(dset, dims.data()), f.path(), "extend " + name);
}

void write_whole(const File& f, hid_t dset, hid_t mem_type, const void* data,
                 const std::string& name) {
  check(H5Dwrite(dset, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), f.path(),
        "write dataset " + name);
}

H5Id write_dataset(const File& f, hid_t loc, const std::string& name,
                   const std::vector<hsize_t>& dims, hid_t file_type, hid_t mem_type,
                   const void* data) {
  H5Id dset = create_dataset(f, loc, name, file_type, {.dims = dims});
  write_whole(f, dset.get(), mem_type, data, name);
  return dset;
}

hsize_t Block::size() const {
  hsize_t n = 1;
  for (const hsize_t c : count) n *= c;
  return n;
}

void write_block(const File& f, hid_t dset, hid_t mem_type, const Block& block, const void* buf,
                 const std::string& what) {
  H5Id fspace = file_space(f, dset, block, what);
  H5Id mspace = memory_space(f, block.size());
  const double dummy = 0.0;  // a buffer for a rank that writes nothing
  agree(f,
        H5Dwrite(dset, mem_type, mspace.get(), fspace.get(), f.transfer(),
                 block.size() > 0 ? buf : &dummy),
        what);
}

void read_block(const File& f, hid_t dset, hid_t mem_type, const Block& block, void* buf,
                const std::string& what) {
  if (block.size() == 0) return;
  H5Id fspace = file_space(f, dset, block, what);
  H5Id mspace = memory_space(f, block.size());
  check(H5Dread(dset, mem_type, mspace.get(), fspace.get(), H5P_DEFAULT, buf), f.path(), what);
}

void read_whole(const File& f, hid_t dset, hid_t mem_type, void* buf, const std::string& name) {
  check(H5Dread(dset, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf), f.path(), "read " + name);
}

void write_string_dataset(const File& f, hid_t loc, const std::string& name,
                          const std::string& value, Pad pad, bool writes) {
  const std::string what = "write " + name;
  H5Id type = string_type(f, value.size(), pad);
  H5Id space = scalar_space(f);
  H5Id dset = checked(
      H5Dcreate2(loc, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
      H5Dclose, f.path(), what);
  if (!writes) check(H5Sselect_none(space.get()), f.path(), what);
  std::string buf = value;
  buf.resize(H5Tget_size(type.get()), '\0');
  agree(f, H5Dwrite(dset.get(), type.get(), space.get(), space.get(), f.transfer(), buf.data()),
        what);
}

void write_vl_string_dataset(const File& f, hid_t loc, const std::string& name,
                             const std::string& value) {
  const std::string what = "write dataset " + name;
  H5Id type = vl_string_type(f, true);
  H5Id space = scalar_space(f);
  H5Id dset = checked(
      H5Dcreate2(loc, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
      H5Dclose, f.path(), what);
  const char* data = value.c_str();
  check(H5Dwrite(dset.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &data), f.path(), what);
}

H5Id write_vl_strings(const File& f, hid_t loc, const std::string& name,
                      const std::vector<std::string>& values) {
  H5Id type = vl_string_type(f, false);
  std::vector<const char*> ptrs;
  for (const std::string& s : values) ptrs.push_back(s.c_str());
  return write_dataset(f, loc, name, {values.size()}, type.get(), type.get(), ptrs.data());
}

namespace {
// The fixed-length string type of an attribute or dataset, or the error naming it.
H5Id fixed_string_type(const File& f, hid_t type_id, const std::string& name) {
  H5Id type = checked(type_id, H5Tclose, f.path(), "read " + name);
  if (H5Tget_class(type.get()) != H5T_STRING || H5Tis_variable_str(type.get()) != 0)
    throw std::runtime_error(f.path() + ": " + name + " is not a fixed-length string");
  return type;
}
}  // namespace

std::string read_string_dataset(const File& f, const std::string& name) {
  H5Id dset = open_dataset(f, f.id(), name);
  H5Id type = fixed_string_type(f, H5Dget_type(dset.get()), name);
  std::string buf(H5Tget_size(type.get()), '\0');
  check(H5Dread(dset.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()), f.path(),
        "read " + name);
  return buf.substr(0, buf.find('\0'));
}

void create_view(const File& f, const std::string& name, hid_t file_type,
                 const std::vector<hsize_t>& view_dims, const std::string& source,
                 const std::vector<hsize_t>& source_dims, const Block& block) {
  const std::string what = "create the virtual dataset " + name;
  H5Id view_space = simple_space(f, view_dims);
  H5Id source_space = simple_space(f, source_dims);
  if (block.size() > 0)  // else both spaces hold no element and stay "all" selected
    check(H5Sselect_hyperslab(source_space.get(), H5S_SELECT_SET, block.start.data(), nullptr,
                              block.count.data(), nullptr),
          f.path(), what);
  H5Id dcpl = checked(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, f.path(), what);
  check(H5Pset_virtual(dcpl.get(), view_space.get(), ".", source.c_str(), source_space.get()),
        f.path(), what);
  checked(H5Dcreate2(f.id(), name.c_str(), file_type, view_space.get(), H5P_DEFAULT, dcpl.get(),
                     H5P_DEFAULT),
          H5Dclose, f.path(), what);  // a temporary: closed at once
}

void set_scale(const File& f, hid_t dset, const std::string& name) {
  check(H5DSset_scale(dset, name.c_str()), f.path(), "make " + name + " a dimension scale");
}

void attach_scale(const File& f, hid_t dset, hid_t scale, unsigned dim, const std::string& name) {
  check(H5DSattach_scale(dset, scale, dim), f.path(), "attach a dimension scale to " + name);
}

bool is_scale(const File& f, hid_t dset, const std::string& name) {
  return check(H5DSis_scale(dset), f.path(), "query " + name) > 0;
}

// ---------------------------------------------------------------- attributes

void write_attr(const File& f, hid_t obj, const std::string& name, hid_t file_type, hid_t mem_type,
                const void* value, const std::vector<hsize_t>& dims) {
  const std::string what = "write attribute " + name;
  H5Id space = dims.empty() ? scalar_space(f) : simple_space(f, dims);
  H5Id a = checked(H5Acreate2(obj, name.c_str(), file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT),
                   H5Aclose, f.path(), what);
  check(H5Awrite(a.get(), mem_type, value), f.path(), what);
}

void write_string_attr(const File& f, hid_t obj, const std::string& name, const std::string& value,
                       Pad pad) {
  H5Id type = string_type(f, value.size(), pad);
  std::string buf = value;
  buf.resize(H5Tget_size(type.get()), '\0');
  write_attr(f, obj, name, type.get(), type.get(), buf.data(), {});
}

void write_strings_attr(const File& f, hid_t obj, const std::string& name,
                        const std::vector<std::string>& values) {
  std::size_t longest = 0;
  for (const std::string& s : values) longest = std::max(longest, s.size());
  H5Id type = string_type(f, longest, Pad::nullterm);
  const std::size_t width = longest + 1;
  std::string buf(width * values.size(), '\0');
  for (std::size_t i = 0; i < values.size(); ++i)
    buf.replace(i * width, values[i].size(), values[i]);
  write_attr(f, obj, name, type.get(), type.get(), buf.data(), {values.size()});
}

void write_vl_string_attr(const File& f, hid_t obj, const std::string& name,
                          const std::string& value) {
  H5Id type = vl_string_type(f, false);
  const char* data = value.c_str();
  write_attr(f, obj, name, type.get(), type.get(), &data, {});
}

bool has_attr(hid_t loc, const std::string& object, const std::string& name) {
  return H5Aexists_by_name(loc, object.c_str(), name.c_str(), H5P_DEFAULT) > 0;
}

H5Id open_attr(const File& f, hid_t loc, const std::string& object, const std::string& name) {
  return checked(H5Aopen_by_name(loc, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT),
                 H5Aclose, f.path(), "open attribute " + object + "@" + name);
}

namespace {
herr_t collect_attr(hid_t, const char* name, const H5A_info_t*, void* data) {
  static_cast<std::vector<std::string>*>(data)->push_back(name);
  return 0;
}
}  // namespace

std::vector<std::string> attr_names(const File& f, hid_t obj) {
  std::vector<std::string> names;
  hsize_t idx = 0;
  check(H5Aiterate2(obj, H5_INDEX_NAME, H5_ITER_INC, &idx, collect_attr, &names), f.path(),
        "list attributes");
  return names;
}

Class attr_class(const File& f, hid_t attr, const std::string& name) {
  H5Id type = checked(H5Aget_type(attr), H5Tclose, f.path(), "query attribute " + name);
  const H5T_class_t c = H5Tget_class(type.get());
  return c == H5T_STRING ? Class::string : c == H5T_INTEGER ? Class::integer : Class::other;
}

std::size_t attr_size(const File& f, hid_t attr, const std::string& name) {
  const std::string what = "read attribute " + name;
  H5Id space = checked(H5Aget_space(attr), H5Sclose, f.path(), what);
  return static_cast<std::size_t>(check(H5Sget_simple_extent_npoints(space.get()), f.path(), what));
}

void read_attr(const File& f, hid_t attr, hid_t mem_type, void* buf, const std::string& name) {
  check(H5Aread(attr, mem_type, buf), f.path(), "read attribute " + name);
}

std::vector<std::string> read_strings_attr(const File& f, hid_t attr, const std::string& name) {
  H5Id type = fixed_string_type(f, H5Aget_type(attr), name);
  const std::size_t n = attr_size(f, attr, name), width = H5Tget_size(type.get());
  std::string buf(n * width, '\0');
  check(H5Aread(attr, type.get(), buf.data()), f.path(), "read attribute " + name);
  std::vector<std::string> out;
  for (std::size_t i = 0; i < n; ++i) {
    const std::string one = buf.substr(i * width, width);
    out.push_back(one.substr(0, one.find('\0')));
  }
  return out;
}

}  // namespace sbdem::h5
