// fields.h5 writer and reader (layout in fields_h5.hpp). Serial HDF5 (default file driver):
// Over 400 lines: the CF writer and the reader of one layout (fields.h5, fields.xdmf).
// the caller writes from one rank. The root group keeps its attributes in dense storage
// (attribute phase change 0/0, file format 1.8 or later), which lifts the 64 KiB limit of
// compact attributes, so the echoed scene text may be of any length.
// Every HDF5 call is checked; a failure throws std::runtime_error with the file, the
// operation and the innermost message of the HDF5 error stack (automatic printing is off).
// The CF layer is generic over FieldsFile: whatever fields it holds, each dataset of /fields
// with leading dimensions (nr, nz) gets its scales, units, long_name and NaN fill; a trailing
// dimension of size 3 is a cylindrical component, any other size gets an index scale dim_N.
// Dimension scales are HDF5's high-level H5DS API (what netCDF-4 reads as dimensions).
#include "sbdem/io/fields_h5.hpp"

#include <hdf5.h>
#include <hdf5_hl.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "h5_common.hpp"
#include "sbdem/core/text.hpp"
#include "sbdem/io/json.hpp"

namespace sbdem {

const FieldDataset* FieldsFile::find(const std::string& name) const {
  for (const FieldDataset& f : fields)
    if (f.name == name) return &f;
  return nullptr;
}

std::string fields_xdmf_path(const std::string& h5_path) {
  const std::string ext = ".h5";
  if (h5_path.size() > ext.size() && h5_path.ends_with(ext))
    return h5_path.substr(0, h5_path.size() - ext.size()) + ".xdmf";
  return h5_path + ".xdmf";
}

std::string cf_units(const std::string& unit) {
  const std::size_t slash = unit.find('/');
  std::vector<std::string> out;
  auto add = [&](const std::string& part, int sign) {
    std::string token;
    std::istringstream in(part);
    while (in >> token) {
      const std::size_t caret = token.find('^');
      const std::string base = token.substr(0, caret);
      int power = 1;
      if (caret != std::string::npos) {
        try {
          power = std::stoi(token.substr(caret + 1));
        } catch (const std::exception&) {
          return false;
        }
      }
      power *= sign;
      if (base == "1" && power == 1) continue;
      if (base == "1" || base.empty()) return false;
      out.push_back(power == 1 ? base : base + std::to_string(power));
    }
    return true;
  };
  std::string num = unit.substr(0, slash),
              den = slash == std::string::npos ? "" : unit.substr(slash + 1);
  for (char& c : num) c = c == '*' ? ' ' : c;
  for (char& c : den) c = c == '*' ? ' ' : c;
  if (!add(num, 1) || !add(den, -1) || den.find('/') != std::string::npos) return unit;
  if (out.empty()) return "1";
  std::string s = out.front();
  for (std::size_t i = 1; i < out.size(); ++i) s += " " + out[i];
  return s;
}

namespace {

// ---------------------------------------------------------------- errors and handles

using h5::checked;
using h5::scalar_space;
using h5::simple_space;

h5::H5Id string_type(std::size_t width, const std::string& path) {
  return h5::string_type(width, H5T_STR_NULLTERM, path);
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

// ---------------------------------------------------------------- CF: scales and fill

constexpr double kFill = std::numeric_limits<double>::quiet_NaN();
constexpr const char* kComponentNames[2] = {"component", "component2"};

// Does a dataset of this shape lie on the (nr, nz) grid (leading dimensions)?
bool on_grid(const std::vector<std::size_t>& shape, const FieldsFile& f) {
  return shape.size() >= 2 && shape[0] == f.r.size() && shape[1] == f.z.size();
}

// Variable-length ASCII strings, a 1-D dataset.
h5::H5Id write_vl_strings(hid_t parent, const std::string& name, const std::vector<std::string>& v,
                          const std::string& path) {
  h5::H5Id type = checked(H5Tcopy(H5T_C_S1), H5Tclose, path, "make a string type");
  h5::check(H5Tset_size(type.get(), H5T_VARIABLE), path, "size a string type");
  std::vector<const char*> ptrs;
  for (const std::string& s : v) ptrs.push_back(s.c_str());
  return write_dataset(parent, name, {v.size()}, type.get(), type.get(), ptrs.data(), path);
}

void write_double_attr(hid_t obj, const std::string& name, double value, const std::string& path) {
  write_scalar_attr(obj, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &value, path);
}

// The coordinate datasets of /fields (dimension scales), created on demand by name.
class Scales {
 public:
  Scales(hid_t group, const FieldsFile& f, const std::string& path)
      : group_(group), f_(f), path_(path) {}
  // The scale of dimension d of a dataset of this shape (-1: none, off the grid).
  hid_t for_dim(const std::vector<std::size_t>& shape, std::size_t d) {
    if (d == 0) return get("r", shape[0]);
    if (d == 1) return get("z", shape[1]);
    if (shape[d] == 3 && d - 2 < 2) return get(kComponentNames[d - 2], 3);
    return get("dim_" + std::to_string(shape[d]), shape[d]);
  }

 private:
  hid_t get(const std::string& name, std::size_t n) {
    auto it = made_.find(name);
    if (it != made_.end()) return it->second.get();
    h5::H5Id ds = make(name, n);
    h5::check(H5DSset_scale(ds.get(), name.c_str()), path_, "make " + name + " a dimension scale");
    return made_.emplace(name, std::move(ds)).first->second.get();
  }
  h5::H5Id make(const std::string& name, std::size_t n) {
    if (name == "r" || name == "z") {
      const bool r = name == "r";
      h5::H5Id ds = write_dataset(group_, name, {n}, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE,
                                  (r ? f_.r : f_.z).data(), path_);
      write_string_attr(ds.get(), "units", "m", path_);
      write_string_attr(ds.get(), "unit", "m", path_);
      write_string_attr(ds.get(), "long_name",
                        r ? "radius of the bin centre" : "height of the bin centre", path_);
      write_string_attr(ds.get(), "axis", r ? "X" : "Y", path_);
      return ds;
    }
    if (name == kComponentNames[0] || name == kComponentNames[1]) {
      h5::H5Id ds = write_vl_strings(group_, name, {"r", "theta", "z"}, path_);
      write_string_attr(ds.get(), "long_name",
                        std::string(name == kComponentNames[0] ? "first" : "second") +
                            " index of a vector or tensor in the local cylindrical basis",
                        path_);
      return ds;
    }
    std::vector<std::int32_t> index(n);
    for (std::size_t i = 0; i < n; ++i) index[i] = static_cast<std::int32_t>(i);
    return write_dataset(group_, name, {n}, H5T_STD_I32LE, H5T_NATIVE_INT32, index.data(), path_);
  }

  hid_t group_;
  const FieldsFile& f_;
  const std::string& path_;
  std::map<std::string, h5::H5Id> made_;
};

void attach_scales(hid_t dset, const std::vector<std::size_t>& shape, Scales& scales,
                   const std::string& name, const std::string& path) {
  for (std::size_t d = 0; d < shape.size(); ++d)
    h5::check(H5DSattach_scale(dset, scales.for_dim(shape, d), static_cast<unsigned>(d)), path,
              "attach a dimension scale to " + name);
}

// The values as stored: NaN in the bins where valid is 0 (grid fields only).
std::vector<double> stored_values(const FieldDataset& d, const FieldsFile& f) {
  std::vector<double> v = d.values;
  if (!d.masked || !on_grid(d.shape, f) || f.valid.empty()) return v;
  const std::size_t per_bin = v.size() / f.valid.size();
  for (std::size_t b = 0; b < f.valid.size(); ++b)
    if (f.valid[b] == 0)
      std::fill_n(v.begin() + static_cast<std::ptrdiff_t>(b * per_bin), per_bin, kFill);
  return v;
}

void write_field(hid_t group, const FieldDataset& f, const FieldsFile& file, Scales& scales,
                 const std::string& path) {
  std::size_t n = 1;
  for (const std::size_t d : f.shape) n *= d;
  if (n != f.values.size())
    throw std::runtime_error(path + ": field " + f.name + " has " +
                             std::to_string(f.values.size()) + " values, its shape needs " +
                             std::to_string(n));
  const std::string what = "write dataset " + f.name;
  const std::vector<hsize_t> dims(f.shape.begin(), f.shape.end());
  const bool grid = on_grid(f.shape, file);
  const std::vector<double> values = stored_values(f, file);
  h5::H5Id space = simple_space(dims, path);
  h5::H5Id dcpl = checked(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, path, what);
  if (grid) h5::check(H5Pset_fill_value(dcpl.get(), H5T_NATIVE_DOUBLE, &kFill), path, what);
  h5::H5Id dset = checked(H5Dcreate2(group, f.name.c_str(), H5T_IEEE_F64LE, space.get(),
                                     H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
                          H5Dclose, path, what);
  h5::check(H5Dwrite(dset.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()),
            path, what);
  write_string_attr(dset.get(), "unit", f.unit, path);
  write_string_attr(dset.get(), "description", f.description, path);
  if (!grid) return;
  write_string_attr(dset.get(), "units", cf_units(f.unit), path);
  write_string_attr(dset.get(), "long_name", f.description, path);
  write_double_attr(dset.get(), "_FillValue", kFill, path);
  attach_scales(dset.get(), f.shape, scales, f.name, path);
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

void write_grid(hid_t file, const FieldsFile& f, const std::string& path) {
  h5::H5Id grid = checked(H5Gcreate2(file, "grid", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose,
                          path, "create group /grid");
  const std::pair<const char*, const std::vector<double>*> items[] = {
      {"r", &f.r}, {"z", &f.z}, {"r_edges", &f.r_edges}, {"z_edges", &f.z_edges}};
  const char* names[] = {"radius of the bin centres", "height of the bin centres",
                         "radii of the bin edges", "heights of the bin edges"};
  for (std::size_t k = 0; k < 4; ++k) {
    write_vector(grid.get(), items[k].first, *items[k].second, path);
    h5::H5Id ds = checked(H5Dopen2(grid.get(), items[k].first, H5P_DEFAULT), H5Dclose, path,
                          std::string("open /grid/") + items[k].first);
    write_string_attr(ds.get(), "units", "m", path);
    write_string_attr(ds.get(), "unit", "m", path);
    write_string_attr(ds.get(), "long_name", names[k], path);
    h5::check(H5DSset_scale(ds.get(), items[k].first), path,
              std::string("make /grid/") + items[k].first + " a dimension scale");
  }
}

void write_contents(hid_t file, const FieldsFile& f, const std::string& path) {
  write_grid(file, f, path);
  h5::H5Id fields = checked(H5Gcreate2(file, "fields", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                            H5Gclose, path, "create group /fields");
  if (f.valid.size() != f.r.size() * f.z.size())
    throw std::runtime_error(path + ": valid flags do not match the (nr, nz) grid");
  Scales scales(fields.get(), f, path);
  for (const FieldDataset& d : f.fields) write_field(fields.get(), d, f, scales, path);
  h5::H5Id valid = write_dataset(fields.get(), "valid", {f.r.size(), f.z.size()}, H5T_STD_U8LE,
                                 H5T_NATIVE_UINT8, f.valid.data(), path);
  write_string_attr(valid.get(), "unit", "1", path);
  write_string_attr(valid.get(), "units", "1", path);
  write_string_attr(valid.get(), "description",
                    "1 where the bin's fields are meaningful, else 0 (the fields are NaN there, "
                    "but for the three volume fractions of the bin)",
                    path);
  write_string_attr(valid.get(), "long_name", "bin holds meaningful fields (1) or not (0)", path);
  attach_scales(valid.get(), {f.r.size(), f.z.size()}, scales, "valid", path);
  bool has_conventions = false;
  for (const auto& [name, value] : f.string_attrs) has_conventions |= name == "Conventions";
  if (!has_conventions) write_string_attr(file, "Conventions", "CF-1.8", path);
  if (!f.surface_r.empty()) {
    h5::H5Id surface = checked(H5Gcreate2(file, "surface", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                               H5Gclose, path, "create group /surface");
    write_vector(surface.get(), "r", f.surface_r, path);
    write_vector(surface.get(), "r_edges", f.surface_r_edges, path);
    for (const FieldDataset& d : f.surface) write_field(surface.get(), d, f, scales, path);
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

bool is_scale(hid_t group, const std::string& name, const std::string& path) {
  h5::H5Id dset =
      checked(H5Dopen2(group, name.c_str(), H5P_DEFAULT), H5Dclose, path, "open " + name);
  return h5::check(H5DSis_scale(dset.get()), path, "query " + name) > 0;
}

// FieldsFile holds 0 where the file holds the NaN of an invalid bin.
void restore_invalid_zeros(FieldsFile& f) {
  for (FieldDataset& d : f.fields) {
    if (!on_grid(d.shape, f) || f.valid.empty()) continue;
    const std::size_t per_bin = d.values.size() / f.valid.size();
    for (std::size_t e = 0; e < d.values.size(); ++e)
      if (f.valid[e / per_bin] == 0 && std::isnan(d.values[e])) d.values[e] = 0.0;
  }
}

// The datasets of /fields (or /surface, with its radial grid) into out.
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
    if (is_scale(group.get(), name, path)) continue;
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

// ---------------------------------------------------------------- XDMF

std::string xml_escape(const std::string& s) {
  std::string out;
  for (const char c : s) {
    if (c == '&')
      out += "&amp;";
    else if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '"')
      out += "&quot;";
    else
      out += c;
  }
  return out;
}

std::string hdf_item(const std::string& dims, const char* number, int precision,
                     const std::string& ref) {
  return "        <DataItem Dimensions=\"" + dims + "\" NumberType=\"" + number +
         "\" Precision=\"" + std::to_string(precision) + "\" Format=\"HDF\">" + xml_escape(ref) +
         "</DataItem>\n";
}

// The mesh of the bins: a structured 2-D mesh (2DSMesh) whose node (i, k) is at x = r_edges[i],
// y = z_edges[k], listed inline. The arrays are r-major (r the slow index), and a 2DCoRectMesh
// or 2DRectMesh of them would put r on ParaView's z axis and z on its y axis (both XDMF
// readers of ParaView 5.11 map a 2-D mesh so); explicit node coordinates keep the maps as
// drawn, r across and z up.
std::string xdmf_mesh(const FieldsFile& f) {
  const std::size_t nr = f.r_edges.size(), nz = f.z_edges.size();
  std::string xy;
  for (const double r : f.r_edges)
    for (const double z : f.z_edges) {
      if (!xy.empty()) xy += ' ';
      xy += shortest(r);
      xy += ' ';
      xy += shortest(z);
    }
  return "      <Topology TopologyType=\"2DSMesh\" Dimensions=\"" + std::to_string(nr) + " " +
         std::to_string(nz) + "\"/>\n      <Geometry GeometryType=\"XY\">\n" +
         "        <DataItem Dimensions=\"" + std::to_string(nr * nz) +
         " 2\" NumberType=\"Float\" Precision=\"8\" Format=\"XML\">" + xy + "</DataItem>\n" +
         "      </Geometry>\n";
}

// One cell attribute per grid dataset of /fields: Scalar, Vector (3) or Tensor (9 = 3 x 3).
std::string xdmf_attribute(const std::string& h5_name, const std::string& name,
                           const std::vector<std::size_t>& shape, bool is_byte) {
  std::size_t comps = 1;
  for (std::size_t d = 2; d < shape.size(); ++d) comps *= shape[d];
  const char* type = comps == 1   ? "Scalar"
                     : comps == 3 ? "Vector"
                     : comps == 9 ? "Tensor"
                                  : nullptr;
  if (type == nullptr) return "";
  std::string dims = std::to_string(shape[0]) + " " + std::to_string(shape[1]);
  if (comps > 1) dims += " " + std::to_string(comps);
  return "      <Attribute Name=\"" + xml_escape(name) + "\" AttributeType=\"" + type +
         "\" Center=\"Cell\">\n" +
         hdf_item(dims, is_byte ? "UChar" : "Float", is_byte ? 1 : 8,
                  h5_name + ":/fields/" + name) +
         "      </Attribute>\n";
}

std::string xdmf_document(const std::string& h5_name, const FieldsFile& f) {
  std::string doc = "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n";
  doc += "<!-- sbdem toroidal averages of " + xml_escape(h5_name) +
         ": cells are the (r, z) bins (r along x, z along y), cell data the datasets of "
         "/fields; components in the cylindrical basis (r, theta, z) -->\n";
  doc += "<Xdmf Version=\"3.0\">\n  <Domain>\n    <Grid Name=\"fields\" GridType=\"Uniform\">\n";
  doc += xdmf_mesh(f);
  for (const FieldDataset& d : f.fields)
    if (on_grid(d.shape, f)) doc += xdmf_attribute(h5_name, d.name, d.shape, false);
  doc += xdmf_attribute(h5_name, "valid", {f.r.size(), f.z.size()}, true);
  return doc + "    </Grid>\n  </Domain>\n</Xdmf>\n";
}

std::string base_name(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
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
  write_text_file_atomic(fields_xdmf_path(path), xdmf_document(base_name(path), f));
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
  restore_invalid_zeros(f);
  read_root_attrs(file.get(), f, path);
  return f;
}

}  // namespace sbdem
