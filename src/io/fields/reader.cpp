// Reading fields.h5 (layout in sbdem/io/fields_h5.hpp), serially: /grid, then the datasets
// of /fields and /surface in name order (the coordinate datasets, which are dimension scales,
// left out), the NaN of invalid bins put back to the 0 FieldsFile holds there, and the root
// attributes in name order, sorted by class into strings, integers and numbers.
#include <cmath>

#include "../h5/h5.hpp"
#include "grid.hpp"

namespace sbdem {

namespace fields_io {
namespace {

std::vector<double> read_doubles(const h5::File& f, hid_t group, const std::string& name,
                                 std::vector<hsize_t>* dims = nullptr) {
  h5::H5Id dset = h5::open_dataset(f, group, name);
  if (dims != nullptr) *dims = h5::dims_of(f, dset.get(), name);
  return h5::read_all<double>(f, dset.get(), name);
}

std::string string_attr(const h5::File& f, hid_t loc, const std::string& object,
                        const std::string& name) {
  h5::H5Id attr = h5::open_attr(f, loc, object, name);
  return h5::read_strings_attr(f, attr.get(), object + "@" + name).at(0);
}

void read_root_attrs(const h5::File& file, FieldsFile& f) {
  for (const std::string& name : h5::attr_names(file, file.id())) {
    h5::H5Id attr = h5::open_attr(file, file.id(), "/", name);
    const h5::Class cls = h5::attr_class(file, attr.get(), name);
    if (cls == h5::Class::string)
      f.string_attrs.push_back({name, h5::read_strings_attr(file, attr.get(), name).at(0)});
    else if (cls == h5::Class::integer)
      f.integer_attrs.push_back({name, h5::read_attr<std::int64_t>(file, attr.get(), name).at(0)});
    else
      f.number_attrs.push_back({name, h5::read_attr<double>(file, attr.get(), name).at(0)});
  }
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
void read_datasets(const h5::File& file, const char* group_name, FieldsFile& f,
                   std::vector<FieldDataset>& out) {
  h5::H5Id group = h5::open_group(file, file.id(), group_name);
  const bool surface = std::string(group_name) == "surface";
  for (const std::string& name : h5::link_names(file, group.get(), h5::Order::name)) {
    if (surface && (name == "r" || name == "r_edges")) {
      (name == "r" ? f.surface_r : f.surface_r_edges) = read_doubles(file, group.get(), name);
      continue;
    }
    h5::H5Id dset = h5::open_dataset(file, group.get(), name);
    if (!surface && name == "valid") {
      f.valid = h5::read_all<std::uint8_t>(file, dset.get(), name);
      continue;
    }
    if (h5::is_scale(file, dset.get(), name)) continue;
    FieldDataset d;
    d.name = name;
    std::vector<hsize_t> dims;
    d.values = read_doubles(file, group.get(), name, &dims);
    d.shape.assign(dims.begin(), dims.end());
    d.unit = string_attr(file, group.get(), name, "unit");
    d.description = string_attr(file, group.get(), name, "description");
    out.push_back(std::move(d));
  }
}

}  // namespace
}  // namespace fields_io

FieldsFile read_fields_h5(const std::string& path) {
  using namespace fields_io;
  h5::silence_errors();
  const h5::File file = h5::File::open(path, h5::Access::read);
  FieldsFile f;
  h5::H5Id grid = h5::open_group(file, file.id(), "grid");
  f.r = read_doubles(file, grid.get(), "r");
  f.z = read_doubles(file, grid.get(), "z");
  f.r_edges = read_doubles(file, grid.get(), "r_edges");
  f.z_edges = read_doubles(file, grid.get(), "z_edges");
  read_datasets(file, "fields", f, f.fields);
  if (h5::exists(file.id(), "surface")) read_datasets(file, "surface", f, f.surface);
  restore_invalid_zeros(f);
  read_root_attrs(file, f);
  return f;
}

}  // namespace sbdem
