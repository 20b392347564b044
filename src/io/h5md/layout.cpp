// The structure of particles.h5 (layout.hpp), created by rank 0 with the serial driver:
// /h5md metadata, /parameters, the box, every element's empty dataset (the time-dependent
// ones extendible along time, chunked to about 1 MiB of particle rows, allocated early as
// parallel HDF5 requires), the two clocks hard-linked into the elements that share them,
// and /xdmf for the views. Why serial: the variable-length unit strings and /parameters live
// in the file's global heap, which parallel HDF5 does not write; creating the structure once
// on one rank also makes a new file and a continued one the same code path.
#include "layout.hpp"

#include <algorithm>

#ifndef SBDEM_VERSION
#define SBDEM_VERSION "unknown"
#endif

namespace sbdem::h5md_io {

namespace {
constexpr hsize_t kChunkBytes = 1 << 20;  // target size of one value chunk
constexpr hsize_t kTimeChunk = 1024;      // snapshots per chunk of step and time

// The element whose step and time an element uses: position (series) or radius (once).
const ElementSpec& clock_of(const ElementSpec& e) {
  return e.storage == Storage::once ? kElements[kRadius] : kElements[kPosition];
}
}  // namespace

hid_t file_type(Number t) {
  using h5::Type;
  return t == Number::f64   ? Type<double>::file()
         : t == Number::i64 ? Type<std::int64_t>::file()
                            : Type<std::int8_t>::file();
}
hid_t memory_type(Number t) {
  using h5::Type;
  return t == Number::f64   ? Type<double>::memory()
         : t == Number::i64 ? Type<std::int64_t>::memory()
                            : Type<std::int8_t>::memory();
}

std::string element_path(const ElementSpec& e, const char* leaf) {
  if (e.storage == Storage::fixed || *leaf == '\0') return std::string("/particles/all/") + e.name;
  return std::string("/particles/all/") + e.name + "/" + leaf;
}

std::vector<hsize_t> row_shape(const ElementSpec& e, std::int64_t n_total) {
  std::vector<hsize_t> shape{static_cast<hsize_t>(n_total)};
  if (e.ncomp > 1) shape.push_back(static_cast<hsize_t>(e.ncomp));
  return shape;
}

std::string view_path(const ElementSpec& e, std::int64_t t) {
  return std::string("/xdmf/") + e.name + "_" +
         std::to_string(e.storage == Storage::series ? t : 0);
}

// A virtual dataset whose one mapping is that row of /particles/all/NAME/value in this same
// file (source file name "."): a layout message, no data.
void create_view(const h5::File& f, const ElementSpec& e, std::int64_t row, std::int64_t n_total) {
  const std::vector<hsize_t> shape = row_shape(e, n_total);
  std::vector<hsize_t> source_dims{static_cast<hsize_t>(row) + 1};
  source_dims.insert(source_dims.end(), shape.begin(), shape.end());
  h5::Block block{std::vector<hsize_t>(shape.size() + 1, 0), {1}};
  block.start[0] = static_cast<hsize_t>(row);
  block.count.insert(block.count.end(), shape.begin(), shape.end());
  h5::create_view(f, view_path(e, row), file_type(e.type), shape, element_path(e, "value"),
                  source_dims, block);
}

namespace {

// A dataset (0, row...) extendible along its first axis, chunked (time_chunk, rows...).
h5::H5Id create_series(const h5::File& f, const std::string& name, hid_t type,
                       const std::vector<hsize_t>& row, hsize_t time_chunk) {
  h5::Layout l{.dims = {0}, .maxdims = {h5::kUnlimited}, .chunk = {time_chunk}};
  for (const hsize_t d : row) {
    l.dims.push_back(d);
    l.maxdims.push_back(std::max<hsize_t>(d, 1));  // a chunk needs a non-zero extent
  }
  if (!row.empty()) {  // about kChunkBytes of particle rows per chunk
    const hsize_t row_bytes = 8 * (row.size() > 1 ? row[1] : 1);
    l.chunk.push_back(std::clamp<hsize_t>(kChunkBytes / row_bytes, 1, l.maxdims[1]));
  }
  if (row.size() > 1) l.chunk.push_back(row[1]);
  l.allocate_early = true;
  return h5::create_dataset(f, f.id(), name, type, l);
}

void write_h5md_metadata(const h5::File& f, const std::string& author) {
  h5::H5Id h5md = h5::make_group(f, f.id(), "h5md");
  h5::write_attr(f, h5md.get(), "version", std::vector<std::int32_t>{1, 1});
  h5::H5Id author_group = h5::make_group(f, h5md.get(), "author");
  h5::write_string_attr(f, author_group.get(), "name", author);
  h5::H5Id creator = h5::make_group(f, h5md.get(), "creator");
  h5::write_string_attr(f, creator.get(), "name", "sbdem");
  h5::write_string_attr(f, creator.get(), "version", SBDEM_VERSION);
  h5::H5Id modules = h5::make_group(f, h5md.get(), "modules");
  h5::H5Id units = h5::make_group(f, modules.get(), "units");
  h5::write_attr(f, units.get(), "version", std::vector<std::int32_t>{1, 0});
  h5::write_string_attr(f, units.get(), "system", "SI");
}

void write_box(const h5::File& f, hid_t all) {
  h5::H5Id box = h5::make_group(f, all, "box");
  h5::write_attr(f, box.get(), "dimension", std::int32_t{3});
  h5::write_strings_attr(f, box.get(), "boundary", {"none", "none", "none"});
}

void write_parameters(const h5::File& f, hid_t loc, const std::string& name,
                      const Parameters& params) {
  h5::H5Id group = h5::make_group(f, loc, name);
  for (const auto& [key, value] : params) h5::write_vl_string_dataset(f, group.get(), key, value);
}

// The element datasets, empty: values, the two clocks (step and time of the series, and of
// the constant elements) hard-linked into the elements that share them, and mass.
void create_elements(const h5::File& f, std::int64_t n_total) {
  h5::H5Id particles = h5::make_group(f, f.id(), "particles");
  h5::H5Id all = h5::make_group(f, particles.get(), "all");
  write_box(f, all.get());
  for (const ElementSpec& e : kElements) {
    h5::H5Id ds;
    if (e.storage == Storage::fixed) {
      ds = h5::create_dataset(f, f.id(), element_path(e, ""), file_type(e.type),
                              {.dims = row_shape(e, n_total), .allocate_early = true});
    } else {
      h5::make_group(f, all.get(), e.name);
      ds = create_series(f, element_path(e, "value"), file_type(e.type), row_shape(e, n_total), 1);
    }
    if (*e.unit != '\0') h5::write_vl_string_attr(f, ds.get(), "unit", e.unit);
  }
  for (const std::size_t owner : {kPosition, kRadius}) {
    const ElementSpec& c = kElements[owner];
    create_series(f, element_path(c, "step"), file_type(Number::i64), {}, kTimeChunk);
    h5::H5Id time =
        create_series(f, element_path(c, "time"), file_type(Number::f64), {}, kTimeChunk);
    h5::write_vl_string_attr(f, time.get(), "unit", "s");
  }
  for (const ElementSpec& e : kElements) {
    if (e.storage == Storage::fixed || &clock_of(e) == &e) continue;
    for (const char* leaf : {"step", "time"})
      h5::hard_link(f, element_path(clock_of(e), leaf), element_path(e, leaf));
  }
  h5::make_group(f, f.id(), "xdmf");  // the views of each snapshot for XDMF readers
}

}  // namespace

void write_h5md_header(const h5::File& f, const std::string& author, const Parameters& params) {
  write_h5md_metadata(f, author);
  write_parameters(f, f.id(), "parameters", params);
}

void create_structure(const std::string& path, std::int64_t n_total, const std::string& author,
                      const Parameters& params) {
  h5::File f = h5::File::create(path, {.format_v18 = true});
  write_h5md_metadata(f, author);
  write_parameters(f, f.id(), "parameters", params);
  create_elements(f, n_total);
  h5::check(f.close(), path, "close the file after creating its structure");
}

void record_continuation(const std::string& path, std::int64_t step, const Parameters& params) {
  h5::File f = h5::File::open(path, h5::Access::read_write);
  if (!h5::exists(f.id(), "/parameters")) h5::make_group(f, f.id(), "parameters");
  const std::string name = "/parameters/continued_at_" + std::to_string(step);
  if (h5::exists(f.id(), name)) h5::remove_link(f, name);
  write_parameters(f, f.id(), name, params);
  h5::check(f.close(), path, "close the file after recording the continuation");
}

}  // namespace sbdem::h5md_io
