// Serial readers of particles.h5 (layout in sbdem/io/h5md.hpp): the shape (T, N) comes from
// position/value, every other element is checked against it; a snapshot is one row of each
// element read as a hyperslab. Files of earlier versions (no species or mass; radius and id
// at every snapshot) still read. snapshot_append_problem says why a file cannot be continued.
#include <stdexcept>

#include "layout.hpp"
#include "sbdem/io/h5md.hpp"

namespace sbdem {

namespace h5md_io {
namespace {

h5::File open_for_read(const std::string& path) {
  h5::silence_errors();
  return h5::File::open(path, h5::Access::read);
}

// Shape (T, N) of the position element, the reference for every other element.
std::pair<std::int64_t, std::int64_t> snapshots_and_particles(const h5::File& f) {
  const std::string name = element_path(kElements[0], "value");
  h5::H5Id dset = h5::open_dataset(f, f.id(), name);
  const std::vector<hsize_t> dims = h5::dims_of(f, dset.get(), name);
  if (dims.size() != 3 || dims[2] != 3)
    throw std::runtime_error(f.path() + ": " + name + " is not of shape (T, N, 3)");
  return {static_cast<std::int64_t>(dims[0]), static_cast<std::int64_t>(dims[1])};
}

// Row t of an element's value, checked to be of shape (T, N[, 3]); a constant element's one
// row (1, N) (files of earlier versions stored it at every snapshot: then row t); a
// time-independent element's (N) values. An element the file lacks (earlier versions: species,
// mass) reads as empty.
template <class T>
std::vector<T> read_element_row(const h5::File& f, const ElementSpec& e, std::int64_t t,
                                std::int64_t n_snap, std::int64_t n) {
  const std::string name = element_path(e, "value");
  if ((e.storage != Storage::series || e.type == Number::i8) &&
      !h5::exists(f.id(), element_path(e, "")))
    return {};
  h5::H5Id dset = h5::open_dataset(f, f.id(), name);
  const std::vector<hsize_t> dims = h5::dims_of(f, dset.get(), name);
  std::vector<hsize_t> want;
  h5::Block b;
  if (e.storage != Storage::fixed) {
    const bool one_row = e.storage == Storage::once && !dims.empty() && dims[0] == 1;
    want.push_back(one_row ? 1 : static_cast<hsize_t>(n_snap));
    b.start.push_back(one_row ? 0 : static_cast<hsize_t>(t));
    b.count.push_back(1);
  }
  for (const hsize_t d : row_shape(e, n))
    want.push_back(d), b.start.push_back(0), b.count.push_back(d);
  if (dims != want)
    throw std::runtime_error(f.path() + ": " + name + " does not have the shape of position/value");
  std::vector<T> out(static_cast<std::size_t>(n) * static_cast<std::size_t>(e.ncomp));
  h5::read_block(f, dset.get(), memory_type(e.type), b, out.data(), "read " + name);
  return out;
}

std::vector<Vec3> to_vec3(const std::vector<double>& flat) {
  std::vector<Vec3> out(flat.size() / 3);
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = {flat[3 * i], flat[3 * i + 1], flat[3 * i + 2]};
  return out;
}

template <class T>
T read_series_value(const h5::File& f, const char* leaf, std::int64_t t) {
  const std::string name = element_path(kElements[0], leaf);
  h5::H5Id dset = h5::open_dataset(f, f.id(), name);
  T value{};
  h5::read_block(f, dset.get(), h5::Type<T>::memory(), {{static_cast<hsize_t>(t)}, {1}}, &value,
                 "read " + name);
  return value;
}

std::vector<std::string> strings_attr(const h5::File& f, const std::string& object,
                                      const std::string& name) {
  h5::H5Id a = h5::open_attr(f, f.id(), object, name);
  return h5::read_strings_attr(f, a.get(), object + "@" + name);
}

std::vector<std::int32_t> ints_attr(const h5::File& f, const std::string& object,
                                    const std::string& name) {
  h5::H5Id a = h5::open_attr(f, f.id(), object, name);
  return h5::read_attr<std::int32_t>(f, a.get(), object + "@" + name);
}

// Why the open file cannot be continued by a writer of n_total particles ("" if it can).
std::string append_problem(const h5::File& f, std::int64_t n_total) {
  const std::string& path = f.path();
  const auto [n_snap, n] = snapshots_and_particles(f);
  if (n != n_total)
    return path + ": holds " + std::to_string(n) + " particles, the run " + std::to_string(n_total);
  for (const ElementSpec& e : kElements) {
    if (!h5::exists(f.id(), element_path(e, "")))
      return path + ": has no " + element_path(e, "") + " (written by an earlier sbdem)";
    h5::H5Id dset = h5::open_dataset(f, f.id(), element_path(e, "value"));
    const std::vector<hsize_t> dims = h5::dims_of(f, dset.get(), e.name);
    const hsize_t rows = e.storage == Storage::fixed ? 0 : dims.at(0);
    if (e.storage == Storage::series ? rows != static_cast<hsize_t>(n_snap) : rows > 1)
      return path + ": " + element_path(e, "value") + " has " + std::to_string(rows) +
             " rows (written by an earlier sbdem, or cut short)";
  }
  h5::H5Id step = h5::open_dataset(f, f.id(), element_path(kElements[kPosition], "step"));
  if (h5::dims_of(f, step.get(), "step").at(0) != static_cast<hsize_t>(n_snap))
    return path + ": its step dataset does not match its snapshots (cut short?)";
  return "";
}

}  // namespace
}  // namespace h5md_io

using namespace h5md_io;

std::int64_t count_snapshots(const std::string& path) {
  return snapshots_and_particles(open_for_read(path)).first;
}

std::int64_t count_particles(const std::string& path) {
  return snapshots_and_particles(open_for_read(path)).second;
}

ParticleSnapshot read_snapshot(const std::string& path, std::int64_t t) {
  const h5::File f = open_for_read(path);
  const auto [n_snap, n] = snapshots_and_particles(f);
  if (t < 0 || t >= n_snap)
    throw std::runtime_error(path + ": snapshot " + std::to_string(t) +
                             " requested, the file has " + std::to_string(n_snap));
  ParticleSnapshot s;
  s.step = read_series_value<std::int64_t>(f, "step", t);
  s.time_s = read_series_value<double>(f, "time", t);
  s.position = to_vec3(read_element_row<double>(f, kElements[kPosition], t, n_snap, n));
  s.velocity = to_vec3(read_element_row<double>(f, kElements[1], t, n_snap, n));
  s.angular_velocity = to_vec3(read_element_row<double>(f, kElements[2], t, n_snap, n));
  s.radius = read_element_row<double>(f, kElements[kRadius], t, n_snap, n);
  s.id = read_element_row<std::int64_t>(f, kElements[kId], t, n_snap, n);
  s.species = read_element_row<std::int8_t>(f, kElements[kSpecies], t, n_snap, n);
  s.mass = read_element_row<double>(f, kElements[kMass], t, n_snap, n);
  return s;
}

std::string snapshot_append_problem(const std::string& path, std::int64_t n_total) {
  h5::silence_errors();
  if (!h5::is_hdf5(path)) return path + ": missing, or not an HDF5 file";
  try {
    return append_problem(open_for_read(path), n_total);
  } catch (const std::exception& ex) {
    return ex.what();
  }
}

H5mdInfo read_h5md_info(const std::string& path) {
  const h5::File f = open_for_read(path);
  H5mdInfo info;
  const std::vector<std::int32_t> version = ints_attr(f, "/h5md", "version");
  if (version.size() != 2) throw std::runtime_error(path + ": /h5md@version is not of size 2");
  info.version = {version[0], version[1]};
  info.author = strings_attr(f, "/h5md/author", "name").at(0);
  info.creator = strings_attr(f, "/h5md/creator", "name").at(0);
  info.creator_version = strings_attr(f, "/h5md/creator", "version").at(0);
  info.box_dimension = ints_attr(f, "/particles/all/box", "dimension").at(0);
  info.box_boundary = strings_attr(f, "/particles/all/box", "boundary");
  return info;
}

}  // namespace sbdem
