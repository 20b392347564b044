// Writing fields.h5 (layout in sbdem/io/fields_h5.hpp), serially from one rank. The root
// group keeps its attributes in dense storage (attribute phase change 0/0, file format 1.8
// or later), which lifts the 64 KiB limit of compact attributes, so the echoed scene text
// may be of any length. The CF layer is generic over FieldsFile: whatever fields it holds,
// each dataset of /fields with leading dimensions (nr, nz) gets its scales, units, long_name
// and NaN fill; a trailing dimension of size 3 is a cylindrical component, any other size
// gets an index scale dim_N. Dimension scales are what netCDF-4 reads as dimensions. The file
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

// The coordinate datasets of /fields (dimension scales), created on demand by name.
class Scales {
 public:
  Scales(const h5::File& file, hid_t group, const FieldsFile& f)
      : file_(file), group_(group), f_(f) {}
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
    h5::set_scale(file_, ds.get(), name);
    return made_.emplace(name, std::move(ds)).first->second.get();
  }
  h5::H5Id make(const std::string& name, std::size_t n) {
    if (name == "r" || name == "z") {
      const bool r = name == "r";
      h5::H5Id ds = write_vector(file_, group_, name, r ? f_.r : f_.z);
      write_text(file_, ds.get(), "units", "m");
      write_text(file_, ds.get(), "unit", "m");
      write_text(file_, ds.get(), "long_name",
                 r ? "radius of the bin centre" : "height of the bin centre");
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
  const FieldsFile& f_;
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

void write_field(const h5::File& file, hid_t group, const FieldDataset& f, const FieldsFile& ff,
                 Scales& scales) {
  std::size_t n = 1;
  for (const std::size_t d : f.shape) n *= d;
  if (n != f.values.size())
    throw std::runtime_error(file.path() + ": field " + f.name + " has " +
                             std::to_string(f.values.size()) + " values, its shape needs " +
                             std::to_string(n));
  const bool grid = on_grid(f.shape, ff);
  const std::vector<double> values = stored_values(f, ff);
  h5::Layout layout{.dims = std::vector<hsize_t>(f.shape.begin(), f.shape.end())};
  if (grid) layout.fill = kFill;
  h5::H5Id dset = h5::create_dataset(file, group, f.name, h5::Type<double>::file(), layout);
  h5::write_whole(file, dset.get(), values.data(), f.name);
  write_text(file, dset.get(), "unit", f.unit);
  write_text(file, dset.get(), "description", f.description);
  if (!grid) return;
  write_text(file, dset.get(), "units", cf_units(f.unit));
  write_text(file, dset.get(), "long_name", f.description);
  h5::write_attr(file, dset.get(), "_FillValue", kFill);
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
  write_text(file, valid.get(), "unit", "1");
  write_text(file, valid.get(), "units", "1");
  write_text(file, valid.get(), "description",
             "1 where the bin's fields are meaningful, else 0 (the fields are NaN there, "
             "but for the three volume fractions of the bin)");
  write_text(file, valid.get(), "long_name", "bin holds meaningful fields (1) or not (0)");
  attach_scales(file, valid.get(), {f.r.size(), f.z.size()}, scales, "valid");
}

void write_contents(const h5::File& file, const FieldsFile& f) {
  write_grid(file, f);
  h5::H5Id fields = h5::make_group(file, file.id(), "fields");
  if (f.valid.size() != f.r.size() * f.z.size())
    throw std::runtime_error(file.path() + ": valid flags do not match the (nr, nz) grid");
  Scales scales(file, fields.get(), f);
  for (const FieldDataset& d : f.fields) write_field(file, fields.get(), d, f, scales);
  write_valid(file, fields.get(), f, scales);
  bool has_conventions = false;
  for (const auto& [name, value] : f.string_attrs) has_conventions |= name == "Conventions";
  if (!has_conventions) write_text(file, file.id(), "Conventions", "CF-1.8");
  if (!f.surface_r.empty()) {
    h5::H5Id surface = h5::make_group(file, file.id(), "surface");
    write_vector(file, surface.get(), "r", f.surface_r);
    write_vector(file, surface.get(), "r_edges", f.surface_r_edges);
    for (const FieldDataset& d : f.surface) write_field(file, surface.get(), d, f, scales);
  }
  for (const auto& [name, value] : f.string_attrs) write_text(file, file.id(), name, value);
  for (const auto& [name, value] : f.number_attrs) h5::write_attr(file, file.id(), name, value);
  for (const auto& [name, value] : f.integer_attrs) h5::write_attr(file, file.id(), name, value);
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
