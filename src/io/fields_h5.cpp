// fields.h5 writer and reader (layout in fields_h5.hpp). Serial HDF5 (default file driver):
// the caller writes from one rank. The root group keeps its attributes in dense storage
// (attribute phase change 0/0, file format 1.8 or later), which lifts the 64 KiB limit of
// compact attributes, so the echoed scene text may be of any length.
// Every HDF5 call is checked; a failure throws std::runtime_error with the file, the
// operation and the innermost message of the HDF5 error stack (automatic printing is off).
#include "sbdem/io/fields_h5.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cstdio>
#include <stdexcept>
#include <utility>

#include "h5_common.hpp"

namespace sbdem {

const FieldDataset* FieldsFile::find(const std::string& name) const {
  for (const FieldDataset& f : fields)
    if (f.name == name) return &f;
  return nullptr;
}

namespace {

// ---------------------------------------------------------------- errors and handles

h5::H5Id checked(hid_t id, h5::H5Id::Closer closer, const std::string& path,
                 const std::string& what) {
  return h5::H5Id(h5::check(id, path, what), closer);
}

h5::H5Id simple_space(const std::vector<hsize_t>& dims, const std::string& path) {
  return checked(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose,
                 path, "create a dataspace");
}

h5::H5Id scalar_space(const std::string& path) {
  return checked(H5Screate(H5S_SCALAR), H5Sclose, path, "create a scalar dataspace");
}

// Fixed-length, null-terminated ASCII string type of the given width (bytes incl. the NUL).
h5::H5Id string_type(std::size_t width, const std::string& path) {
  h5::H5Id type = checked(H5Tcopy(H5T_C_S1), H5Tclose, path, "make a string type");
  h5::check(H5Tset_size(type.get(), width), path, "size a string type");
  h5::check(H5Tset_strpad(type.get(), H5T_STR_NULLTERM), path, "pad a string type");
  return type;
}

// ---------------------------------------------------------------- writing

void write_string_attr(hid_t obj, const std::string& name, const std::string& value,
                       const std::string& path) {
  const std::string what = "write attribute " + name;
  h5::H5Id type = string_type(value.size() + 1, path);
  h5::H5Id space = scalar_space(path);
  h5::H5Id attr =
      checked(H5Acreate2(obj, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose, path, what);
  h5::check(H5Awrite(attr.get(), type.get(), value.c_str()), path, what);
}

void write_scalar_attr(hid_t obj, const std::string& name, hid_t file_type, hid_t mem_type,
                       const void* value, const std::string& path) {
  const std::string what = "write attribute " + name;
  h5::H5Id space = scalar_space(path);
  h5::H5Id attr =
      checked(H5Acreate2(obj, name.c_str(), file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose, path, what);
  h5::check(H5Awrite(attr.get(), mem_type, value), path, what);
}

h5::H5Id write_dataset(hid_t parent, const std::string& name, const std::vector<hsize_t>& dims,
                       hid_t file_type, hid_t mem_type, const void* data, const std::string& path) {
  const std::string what = "write dataset " + name;
  h5::H5Id space = simple_space(dims, path);
  h5::H5Id dset = checked(H5Dcreate2(parent, name.c_str(), file_type, space.get(), H5P_DEFAULT,
                                     H5P_DEFAULT, H5P_DEFAULT),
                          H5Dclose, path, what);
  h5::check(H5Dwrite(dset.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), path, what);
  return dset;
}

void write_vector(hid_t parent, const std::string& name, const std::vector<double>& v,
                  const std::string& path) {
  write_dataset(parent, name, {v.size()}, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, v.data(), path);
}

void write_field(hid_t group, const FieldDataset& f, const std::string& path) {
  std::size_t n = 1;
  for (const std::size_t d : f.shape) n *= d;
  if (n != f.values.size())
    throw std::runtime_error(path + ": field " + f.name + " has " +
                             std::to_string(f.values.size()) + " values, its shape needs " +
                             std::to_string(n));
  const std::vector<hsize_t> dims(f.shape.begin(), f.shape.end());
  h5::H5Id dset =
      write_dataset(group, f.name, dims, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, f.values.data(), path);
  write_string_attr(dset.get(), "unit", f.unit, path);
  write_string_attr(dset.get(), "description", f.description, path);
}

h5::H5Id create_file(const std::string& path) {
  h5::H5Id fcpl = checked(H5Pcreate(H5P_FILE_CREATE), H5Pclose, path, "make a file creation list");
  h5::check(H5Pset_attr_phase_change(fcpl.get(), 0, 0), path, "ask for dense attribute storage");
  h5::H5Id fapl = checked(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, path, "make a file access list");
  h5::check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_LATEST), path,
            "set the file format version");
  return checked(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, fcpl.get(), fapl.get()), H5Fclose, path,
                 "create the file");
}

void write_contents(hid_t file, const FieldsFile& f, const std::string& path) {
  {
    h5::H5Id grid = checked(H5Gcreate2(file, "grid", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                            H5Gclose, path, "create group /grid");
    write_vector(grid.get(), "r", f.r, path);
    write_vector(grid.get(), "z", f.z, path);
    write_vector(grid.get(), "r_edges", f.r_edges, path);
    write_vector(grid.get(), "z_edges", f.z_edges, path);
  }
  h5::H5Id fields = checked(H5Gcreate2(file, "fields", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                            H5Gclose, path, "create group /fields");
  for (const FieldDataset& d : f.fields) write_field(fields.get(), d, path);
  if (f.valid.size() != f.r.size() * f.z.size())
    throw std::runtime_error(path + ": valid flags do not match the (nr, nz) grid");
  h5::H5Id valid = write_dataset(fields.get(), "valid", {f.r.size(), f.z.size()}, H5T_STD_U8LE,
                                 H5T_NATIVE_UINT8, f.valid.data(), path);
  write_string_attr(valid.get(), "unit", "1", path);
  write_string_attr(valid.get(), "description",
                    "1 where the bin's fields are meaningful, else 0 (all fields 0)", path);
  if (!f.surface_r.empty()) {
    h5::H5Id surface = checked(H5Gcreate2(file, "surface", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                               H5Gclose, path, "create group /surface");
    write_vector(surface.get(), "r", f.surface_r, path);
    write_vector(surface.get(), "r_edges", f.surface_r_edges, path);
    for (const FieldDataset& d : f.surface) write_field(surface.get(), d, path);
  }
  for (const auto& [name, value] : f.string_attrs) write_string_attr(file, name, value, path);
  for (const auto& [name, value] : f.number_attrs)
    write_scalar_attr(file, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &value, path);
  for (const auto& [name, value] : f.integer_attrs)
    write_scalar_attr(file, name, H5T_STD_I64LE, H5T_NATIVE_INT64, &value, path);
}

// ---------------------------------------------------------------- reading

herr_t collect_link(hid_t, const char* name, const H5L_info_t*, void* data) {
  static_cast<std::vector<std::string>*>(data)->push_back(name);
  return 0;
}

herr_t collect_attr(hid_t, const char* name, const H5A_info_t*, void* data) {
  static_cast<std::vector<std::string>*>(data)->push_back(name);
  return 0;
}

std::vector<std::string> link_names(hid_t group, const std::string& path) {
  std::vector<std::string> names;
  hsize_t idx = 0;
  h5::check(H5Literate(group, H5_INDEX_NAME, H5_ITER_INC, &idx, collect_link, &names), path,
            "list the members of a group");
  return names;
}

std::vector<std::string> attr_names(hid_t obj, const std::string& path) {
  std::vector<std::string> names;
  hsize_t idx = 0;
  h5::check(H5Aiterate2(obj, H5_INDEX_NAME, H5_ITER_INC, &idx, collect_attr, &names), path,
            "list attributes");
  return names;
}

std::vector<hsize_t> dims_of(hid_t dset, const std::string& path) {
  h5::H5Id space = checked(H5Dget_space(dset), H5Sclose, path, "query a dataspace");
  const int rank = h5::check(H5Sget_simple_extent_ndims(space.get()), path, "query a rank");
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  h5::check(H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr), path, "query a shape");
  return dims;
}

template <class T>
std::vector<T> read_dataset(hid_t parent, const std::string& name, hid_t mem_type,
                            std::vector<hsize_t>* dims_out, const std::string& path) {
  h5::H5Id dset =
      checked(H5Dopen2(parent, name.c_str(), H5P_DEFAULT), H5Dclose, path, "open dataset " + name);
  const std::vector<hsize_t> dims = dims_of(dset.get(), path);
  std::size_t n = 1;
  for (const hsize_t d : dims) n *= d;
  std::vector<T> out(n);
  if (n > 0)
    h5::check(H5Dread(dset.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()), path,
              "read dataset " + name);
  if (dims_out != nullptr) *dims_out = dims;
  return out;
}

std::string read_string_attr(hid_t attr, hid_t type, const std::string& path) {
  const std::size_t width = H5Tget_size(type);
  std::string buf(width, '\0');
  h5::H5Id mem = string_type(width, path);
  h5::check(H5Aread(attr, mem.get(), buf.data()), path, "read a string attribute");
  return buf.c_str();
}

std::string read_string_attr_by_name(hid_t obj, const std::string& name, const std::string& path) {
  h5::H5Id attr =
      checked(H5Aopen(obj, name.c_str(), H5P_DEFAULT), H5Aclose, path, "open attribute " + name);
  h5::H5Id type = checked(H5Aget_type(attr.get()), H5Tclose, path, "query attribute " + name);
  return read_string_attr(attr.get(), type.get(), path);
}

void read_root_attrs(hid_t file, FieldsFile& f, const std::string& path) {
  for (const std::string& name : attr_names(file, path)) {
    h5::H5Id attr =
        checked(H5Aopen(file, name.c_str(), H5P_DEFAULT), H5Aclose, path, "open attribute " + name);
    h5::H5Id type = checked(H5Aget_type(attr.get()), H5Tclose, path, "query attribute " + name);
    const H5T_class_t cls = H5Tget_class(type.get());
    if (cls == H5T_STRING) {
      f.string_attrs.push_back({name, read_string_attr(attr.get(), type.get(), path)});
    } else if (cls == H5T_INTEGER) {
      std::int64_t v = 0;
      h5::check(H5Aread(attr.get(), H5T_NATIVE_INT64, &v), path, "read attribute " + name);
      f.integer_attrs.push_back({name, v});
    } else {
      double v = 0.0;
      h5::check(H5Aread(attr.get(), H5T_NATIVE_DOUBLE, &v), path, "read attribute " + name);
      f.number_attrs.push_back({name, v});
    }
  }
}

void read_datasets(hid_t file, const char* group_name, FieldsFile& f,
                   std::vector<FieldDataset>& out, const std::string& path) {
  h5::H5Id group = checked(H5Gopen2(file, group_name, H5P_DEFAULT), H5Gclose, path,
                           std::string("open group /") + group_name);
  const bool surface = std::string(group_name) == "surface";
  for (const std::string& name : link_names(group.get(), path)) {
    if (surface && (name == "r" || name == "r_edges")) {
      (name == "r" ? f.surface_r : f.surface_r_edges) =
          read_dataset<double>(group.get(), name, H5T_NATIVE_DOUBLE, nullptr, path);
      continue;
    }
    if (!surface && name == "valid") {
      f.valid = read_dataset<std::uint8_t>(group.get(), name, H5T_NATIVE_UINT8, nullptr, path);
      continue;
    }
    FieldDataset d;
    d.name = name;
    std::vector<hsize_t> dims;
    d.values = read_dataset<double>(group.get(), name, H5T_NATIVE_DOUBLE, &dims, path);
    d.shape.assign(dims.begin(), dims.end());
    h5::H5Id dset =
        checked(H5Dopen2(group.get(), name.c_str(), H5P_DEFAULT), H5Dclose, path, "open " + name);
    d.unit = read_string_attr_by_name(dset.get(), "unit", path);
    d.description = read_string_attr_by_name(dset.get(), "description", path);
    out.push_back(std::move(d));
  }
}

}  // namespace

void write_fields_h5(const std::string& path, const FieldsFile& f) {
  h5::silence_errors();
  const std::string tmp = path + ".tmp";
  {
    h5::H5Id file = create_file(tmp);
    try {
      write_contents(file.get(), f, tmp);
    } catch (...) {
      file.close();
      std::remove(tmp.c_str());
      throw;
    }
    h5::check(file.close(), tmp, "close the file");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw std::runtime_error(tmp + ": could not rename the finished file onto " + path);
}

FieldsFile read_fields_h5(const std::string& path) {
  h5::silence_errors();
  h5::H5Id file = checked(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose, path,
                          "open the file for reading");
  FieldsFile f;
  h5::H5Id grid =
      checked(H5Gopen2(file.get(), "grid", H5P_DEFAULT), H5Gclose, path, "open group /grid");
  f.r = read_dataset<double>(grid.get(), "r", H5T_NATIVE_DOUBLE, nullptr, path);
  f.z = read_dataset<double>(grid.get(), "z", H5T_NATIVE_DOUBLE, nullptr, path);
  f.r_edges = read_dataset<double>(grid.get(), "r_edges", H5T_NATIVE_DOUBLE, nullptr, path);
  f.z_edges = read_dataset<double>(grid.get(), "z_edges", H5T_NATIVE_DOUBLE, nullptr, path);
  read_datasets(file.get(), "fields", f, f.fields, path);
  if (H5Lexists(file.get(), "surface", H5P_DEFAULT) > 0)
    read_datasets(file.get(), "surface", f, f.surface, path);
  read_root_attrs(file.get(), f, path);
  return f;
}

}  // namespace sbdem
