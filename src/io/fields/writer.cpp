// Writing fields.h5 (layout in sbdem/io/fields_h5.hpp), serially from one rank. The root
// group keeps its attributes in dense storage (attribute phase change 0/0, file format 1.8
// or later), which lifts the 64 KiB limit of compact attributes, so the echoed scene text
// may be of any length. The CF layer is generic over FieldsFile: whatever fields it holds,
// each dataset of /fields with leading dimensions (nr, nz) gets its scales, units, long_name
// and NaN fill; a trailing dimension of size 3 is a cylindrical component, any other size
// gets an index scale dim_N; /surface gets its own scales (r, r_edges) the same way; window
// means get cell_methods. Dimension scales are what netCDF-4 reads as dimensions. The file
// is written to PATH.tmp and renamed onto PATH, then the XDMF sidecar (xdmf.cpp) beside it.
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "../h5/h5.hpp"
#include "../xml_text.hpp"
#include "grid.hpp"
#include "sbdem/io/json.hpp"

namespace sbdem {

const FieldDataset* FieldsFile::find(const std::string& name) const {
  for (const FieldDataset& f : fields)
    if (f.name == name) return &f;
  return nullptr;
}

std::string fields_xdmf_path(const std::string& h5_path) {
  return sidecar_path(h5_path);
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

namespace fields_io {
namespace {

constexpr double kFill = std::numeric_limits<double>::quiet_NaN();
constexpr const char* kComponentNames[2] = {"component", "component2"};

void write_text(const h5::File& f, hid_t obj, const std::string& name, const std::string& value) {
  h5::write_string_attr(f, obj, name, value);
}

// A (n) float64 dataset.
h5::H5Id write_vector(const h5::File& f, hid_t parent, const std::string& name,
                      const std::vector<double>& v) {
  return h5::write_dataset(f, parent, name, {v.size()}, v.data());
}

// The coordinate datasets (dimension scales) of one group, created on demand by name: /fields
// (r, z of the grid, components, index scales) or /surface (r of its radial bins).
class Scales {
 public:
  Scales(const h5::File& file, hid_t group, const std::vector<double>& r,
         const std::vector<double>* z, const char* what)
      : file_(file), group_(group), r_(r), z_(z), what_(what) {}
  // The scale of dimension d of a dataset of this shape.
  hid_t for_dim(const std::vector<std::size_t>& shape, std::size_t d) {
    if (d == 0) return get("r", shape[0]);
    if (d == 1 && z_ != nullptr) return get("z", shape[1]);
    if (shape[d] == 3 && d >= 2 && d - 2 < 2) return get(kComponentNames[d - 2], 3);
    return get("dim_" + std::to_string(shape[d]), shape[d]);
  }
  // A coordinate of its own (a 1-D dataset that is its own dimension scale), with units m.
  void own(const std::string& name, const std::vector<double>& v, const std::string& long_name) {
    h5::H5Id ds = write_vector(file_, group_, name, v);
    write_text(file_, ds.get(), "units", "m");
    write_text(file_, ds.get(), "unit", "m");
    write_text(file_, ds.get(), "long_name", long_name);
    h5::set_scale(file_, ds.get(), name);
  }

 private:
  hid_t get(const std::string& name, std::size_t n) {
    auto it = made_.find(name);
    if (it != made_.end()) return it->second.get();
    h5::H5Id ds = make(name, n);
    h5::set_scale(file_, ds.get(), name);
    return made_.emplace(name, std::move(ds)).first->second.get();
  }
  h5::H5Id make(const std::string& name, std::size_t n) {
    if (name == "r" || (name == "z" && z_ != nullptr)) {
      const bool r = name == "r";
      h5::H5Id ds = write_vector(file_, group_, name, r ? r_ : *z_);
      write_text(file_, ds.get(), "units", "m");
      write_text(file_, ds.get(), "unit", "m");
      write_text(file_, ds.get(), "long_name",
                 std::string(r ? "radius" : "height") + " of the " + what_ + " centre");
      write_text(file_, ds.get(), "axis", r ? "X" : "Y");
      return ds;
    }
    if (name == kComponentNames[0] || name == kComponentNames[1]) {
      h5::H5Id ds = h5::write_vl_strings(file_, group_, name, {"r", "theta", "z"});
      write_text(file_, ds.get(), "long_name",
                 std::string(name == kComponentNames[0] ? "first" : "second") +
                     " index of a vector or tensor in the local cylindrical basis");
      return ds;
    }
    std::vector<std::int32_t> index(n);
    for (std::size_t i = 0; i < n; ++i) index[i] = static_cast<std::int32_t>(i);
    return h5::write_dataset(file_, group_, name, {n}, index.data());
  }

  const h5::File& file_;
  hid_t group_;
  const std::vector<double>& r_;
  const std::vector<double>* z_;
  const char* what_;
  std::map<std::string, h5::H5Id> made_;
};

void attach_scales(const h5::File& file, hid_t dset, const std::vector<std::size_t>& shape,
                   Scales& scales, const std::string& name) {
  for (std::size_t d = 0; d < shape.size(); ++d)
    h5::attach_scale(file, dset, scales.for_dim(shape, d), static_cast<unsigned>(d), name);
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

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

// CF cell_methods and ancillary_variables of a dataset among those of its group: a window
// mean (or a function of window means) is "time: mean" and names its NAME_stderr and
// NAME_neff (and NAME_stderr_time, NAME_stderr_space); the errors, their sample counts and
// the 0/1 flags are statistics of the window that CF's cell methods do not name (no
// standard-error method): they get none.
void write_cf_methods(const h5::File& file, hid_t dset, const FieldDataset& f,
                      const std::vector<FieldDataset>& group) {
  if (ends_with(f.name, "_stderr") || ends_with(f.name, "_neff") || f.name == "valid" ||
      f.name == "stderr_converged" || ends_with(f.name, "_stderr_time") ||
      ends_with(f.name, "_stderr_space"))
    return;
  write_text(file, dset, "cell_methods", "time: mean");
  std::string ancillary;
  for (const char* tail : {"_stderr", "_stderr_time", "_stderr_space", "_neff"})
    for (const FieldDataset& g : group)
      if (g.name == f.name + tail) ancillary += (ancillary.empty() ? "" : " ") + g.name;
  if (!ancillary.empty()) write_text(file, dset, "ancillary_variables", ancillary);
}

// One dataset of /fields (grid: on the (nr, nz) grid) or /surface (grid false, on its r).
void write_field(const h5::File& file, hid_t group, const FieldDataset& f, const FieldsFile& ff,
                 const std::vector<FieldDataset>& siblings, Scales& scales, bool surface) {
  std::size_t n = 1;
  for (const std::size_t d : f.shape) n *= d;
  if (n != f.values.size())
    throw std::runtime_error(file.path() + ": field " + f.name + " has " +
                             std::to_string(f.values.size()) + " values, its shape needs " +
                             std::to_string(n));
  const bool grid = !surface && on_grid(f.shape, ff);
  const bool cf = grid || (surface && !f.shape.empty() && f.shape[0] == ff.surface_r.size());
  const std::vector<double> values = grid ? stored_values(f, ff) : f.values;
  h5::Layout layout{.dims = std::vector<hsize_t>(f.shape.begin(), f.shape.end())};
  if (grid) layout.fill = kFill;
  h5::H5Id dset = h5::create_dataset(file, group, f.name, h5::Type<double>::file(), layout);
  h5::write_whole(file, dset.get(), values.data(), f.name);
  write_text(file, dset.get(), "unit", f.unit);
  write_text(file, dset.get(), "description", f.description);
  if (!cf) return;
  write_text(file, dset.get(), "units", cf_units(f.unit));
  write_text(file, dset.get(), "long_name", f.description);
  if (grid) h5::write_attr(file, dset.get(), "_FillValue", kFill);
  write_cf_methods(file, dset.get(), f, siblings);
  attach_scales(file, dset.get(), f.shape, scales, f.name);
}

void write_grid(const h5::File& file, const FieldsFile& f) {
  h5::H5Id grid = h5::make_group(file, file.id(), "grid");
  const std::pair<const char*, const std::vector<double>*> items[] = {
      {"r", &f.r}, {"z", &f.z}, {"r_edges", &f.r_edges}, {"z_edges", &f.z_edges}};
  const char* names[] = {"radius of the bin centres", "height of the bin centres",
                         "radii of the bin edges", "heights of the bin edges"};
  for (std::size_t k = 0; k < 4; ++k) {
    h5::H5Id ds = write_vector(file, grid.get(), items[k].first, *items[k].second);
    write_text(file, ds.get(), "units", "m");
    write_text(file, ds.get(), "unit", "m");
    write_text(file, ds.get(), "long_name", names[k]);
    h5::set_scale(file, ds.get(), items[k].first);
  }
}

void write_valid(const h5::File& file, hid_t fields, const FieldsFile& f, Scales& scales) {
  h5::H5Id valid =
      h5::write_dataset(file, fields, "valid", {f.r.size(), f.z.size()}, f.valid.data());
  std::string kept;  // the grid fields the file keeps in invalid bins
  std::size_t n_kept = 0;
  for (const FieldDataset& d : f.fields)
    if (!d.masked && on_grid(d.shape, f)) kept += (n_kept++ == 0 ? "" : ", ") + d.name;
  write_text(file, valid.get(), "unit", "1");
  write_text(file, valid.get(), "units", "1");
  write_text(file, valid.get(), "description",
             "1 where the bin's fields are meaningful, else 0 (the fields are NaN there" +
                 (n_kept == 0 ? std::string(")") : ", but for " + kept + ", kept in every bin)"));
  write_text(file, valid.get(), "long_name", "bin holds meaningful fields (1) or not (0)");
  h5::write_attr(file, valid.get(), "flag_values", std::vector<std::uint8_t>{0, 1});
  write_text(file, valid.get(), "flag_meanings", "invalid valid");
  attach_scales(file, valid.get(), {f.r.size(), f.z.size()}, scales, "valid");
}

// A group whose attributes live in dense storage (no 64 KiB limit: it carries the scene text).
h5::H5Id make_dense_group(const h5::File& file, const std::string& name) {
  const std::string what = "create group " + name;
  const h5::H5Id gcpl = h5::checked(H5Pcreate(H5P_GROUP_CREATE), H5Pclose, file.path(), what);
  h5::check(H5Pset_attr_phase_change(gcpl.get(), 0, 0), file.path(), what);
  return h5::checked(H5Gcreate2(file.id(), name.c_str(), H5P_DEFAULT, gcpl.get(), H5P_DEFAULT),
                     H5Gclose, file.path(), what);
}

// The run's metadata (the root attributes) on obj too: xarray.open_dataset(group=...) shows
// only the group's own attributes.
void write_metadata(const h5::File& file, hid_t obj, const FieldsFile& f) {
  for (const auto& [name, value] : f.string_attrs) write_text(file, obj, name, value);
  for (const auto& [name, value] : f.number_attrs) h5::write_attr(file, obj, name, value);
  for (const auto& [name, value] : f.integer_attrs) h5::write_attr(file, obj, name, value);
}

void write_contents(const h5::File& file, const FieldsFile& f) {
  write_grid(file, f);
  h5::H5Id fields = make_dense_group(file, "fields");
  if (f.valid.size() != f.r.size() * f.z.size())
    throw std::runtime_error(file.path() + ": valid flags do not match the (nr, nz) grid");
  Scales scales(file, fields.get(), f.r, &f.z, "bin");
  for (const FieldDataset& d : f.fields)
    write_field(file, fields.get(), d, f, f.fields, scales, false);
  write_valid(file, fields.get(), f, scales);
  bool has_conventions = false;
  for (const auto& [name, value] : f.string_attrs) has_conventions |= name == "Conventions";
  for (const hid_t obj : {file.id(), fields.get()}) {
    if (!has_conventions) write_text(file, obj, "Conventions", "CF-1.8");
    write_metadata(file, obj, f);
  }
  if (!f.surface_r.empty()) {
    h5::H5Id surface = make_dense_group(file, "surface");
    Scales surface_scales(file, surface.get(), f.surface_r, nullptr, "surface bin");
    surface_scales.for_dim({f.surface_r.size()}, 0);
    surface_scales.own("r_edges", f.surface_r_edges, "radii of the surface bin edges");
    for (const FieldDataset& d : f.surface)
      write_field(file, surface.get(), d, f, f.surface, surface_scales, true);
    if (!has_conventions) write_text(file, surface.get(), "Conventions", "CF-1.8");
    write_metadata(file, surface.get(), f);
  }
}

}  // namespace
}  // namespace fields_io

namespace fields_io {
// The checksum of what the finished file holds, read back from it (so it also covers what
// reached the disk), as two root attributes; the tools' reader checks it.
void write_checksum(const std::string& tmp) {
  try {
    h5::File file = h5::File::open(tmp, h5::Access::read_write);
    const std::uint64_t crc = h5::datasets_crc32(file);
    const h5::H5Id root = h5::open_group(file, file.id(), "/");
    h5::write_attr(file, root.get(), "checksum_crc32", crc);
    h5::write_string_attr(file, root.get(), "checksum_method",
                          "crc32 (zlib) chained from 0 over the integer and floating-point "
                          "datasets in sorted order of their paths (no leading slash): each its "
                          "path in UTF-8, then its values little-endian in C order",
                          h5::Pad::nullterm);
    h5::check(file.close(), tmp, "close the file");
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
}
}  // namespace fields_io

void write_fields_h5(const std::string& path, const FieldsFile& f) {
  h5::silence_errors();
  const std::string tmp = path + ".tmp";
  {
    h5::File file = h5::File::create(tmp, {.format_v18 = true, .dense_attributes = true});
    try {
      fields_io::write_contents(file, f);
    } catch (...) {
      file.close();
      std::remove(tmp.c_str());
      throw;
    }
    h5::check(file.close(), tmp, "close the file");
  }
  fields_io::write_checksum(tmp);
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw std::runtime_error(tmp + ": could not rename the finished file onto " + path);
  write_text_file_atomic(fields_xdmf_path(path), fields_io::xdmf_document(base_name(path), f));
}

}  // namespace sbdem
