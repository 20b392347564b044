// observables.h5 (see sbdem/io/observables.hpp): the structure of a new file, the truncation
// of a continued one, the appends of flush() and the reader. Each element's value, step and
// time datasets are 1-D, unlimited, chunked by kChunkRows.
#include <filesystem>
#include <stdexcept>

#include "../h5/h5.hpp"
#include "../h5md/layout.hpp"
#include "sbdem/io/observables.hpp"

namespace sbdem {

namespace {

constexpr hsize_t kChunkRows = 256;

std::string element(const std::string& name) {
  return "/observables/" + name;
}

template <class T>
void create_series(const h5::File& f, hid_t group, const char* leaf) {
  h5::create_dataset(f, group, leaf, h5::Type<T>::file(),
                     {.dims = {0}, .maxdims = {H5S_UNLIMITED}, .chunk = {kChunkRows}});
}

void create_structure(const std::string& path, const std::vector<ObservableSpec>& specs,
                      const std::string& author, const h5md_io::Parameters& params) {
  h5::File f = h5::File::create(path, {.format_v18 = true});
  h5md_io::write_h5md_header(f, author, params);
  h5::H5Id obs = h5::make_group(f, f.id(), "observables", true);
  for (const ObservableSpec& s : specs) {
    h5::H5Id g = h5::make_group(f, obs.get(), s.name);
    create_series<double>(f, g.get(), "value");
    create_series<std::int64_t>(f, g.get(), "step");
    create_series<double>(f, g.get(), "time");
    h5::H5Id value = h5::open_dataset(f, g.get(), "value");
    if (!s.unit.empty()) h5::write_vl_string_attr(f, value.get(), "unit", s.unit);
    h5::write_vl_string_attr(f, value.get(), "description", s.description);
    h5::H5Id time = h5::open_dataset(f, g.get(), "time");
    h5::write_vl_string_attr(f, time.get(), "unit", "s");
  }
  h5::check(f.close(), path, "close the file after creating its structure");
}

// Rows of one element past `step` dropped (its step dataset is increasing).
void truncate_after(const h5::File& f, const std::string& name, std::int64_t step) {
  h5::H5Id steps = h5::open_dataset(f, f.id(), element(name) + "/step");
  const std::vector<std::int64_t> s = h5::read_all<std::int64_t>(f, steps.get(), name + "/step");
  hsize_t keep = 0;
  while (keep < s.size() && s[keep] <= step) ++keep;
  if (keep == s.size()) return;
  for (const char* leaf : {"value", "step", "time"}) {
    h5::H5Id d = h5::open_dataset(f, f.id(), element(name) + "/" + leaf);
    h5::set_extent(f, d.get(), {keep}, name + "/" + leaf);
  }
}

template <class T>
void append(const h5::File& f, const std::string& dataset, const std::vector<T>& rows) {
  h5::H5Id d = h5::open_dataset(f, f.id(), dataset);
  const hsize_t n = h5::dims_of(f, d.get(), dataset).at(0);
  h5::set_extent(f, d.get(), {n + rows.size()}, dataset);
  h5::write_block(f, d.get(), h5::Type<T>::memory(), {{n}, {rows.size()}}, rows.data(), dataset);
}

}  // namespace

ObservablesWriter::ObservablesWriter(std::string path, std::vector<ObservableSpec> specs,
                                     const std::string& author,
                                     const std::vector<std::pair<std::string, std::string>>& params,
                                     std::int64_t continue_after_step)
    : path_(std::move(path)), specs_(std::move(specs)), pending_(specs_.size()) {
  h5::silence_errors();
  if (continue_after_step < 0) {
    create_structure(path_, specs_, author, params);
    return;
  }
  h5::File f = h5::File::open(path_, h5::Access::read_write);
  for (const ObservableSpec& s : specs_) truncate_after(f, s.name, continue_after_step);
  h5::check(f.close(), path_, "close the file after dropping the rows past the checkpoint");
}

void ObservablesWriter::add(std::size_t index, std::int64_t step, double time_s, double value) {
  Rows& r = pending_.at(index);
  r.step.push_back(step), r.time_s.push_back(time_s), r.value.push_back(value);
}

void ObservablesWriter::flush() {
  bool any = false;
  for (const Rows& r : pending_) any = any || !r.step.empty();
  if (!any) return;
  h5::File f = h5::File::open(path_, h5::Access::read_write);
  for (std::size_t k = 0; k < specs_.size(); ++k) {
    Rows& r = pending_[k];
    if (r.step.empty()) continue;
    const std::string e = element(specs_[k].name);
    append(f, e + "/value", r.value);
    append(f, e + "/step", r.step);
    append(f, e + "/time", r.time_s);
    r = Rows{};
  }
  h5::check(f.close(), path_, "close the file after appending observables");
}

std::string observables_append_problem(const std::string& path,
                                       const std::vector<ObservableSpec>& specs) {
  if (!std::filesystem::exists(path)) return "it does not exist";
  try {
    h5::silence_errors();
    h5::File f = h5::File::open(path, h5::Access::read);
    for (const ObservableSpec& s : specs)
      for (const char* leaf : {"value", "step", "time"})
        if (!h5::exists(f.id(), element(s.name) + "/" + leaf))
          return "it has no " + element(s.name) + "/" + leaf + " (written by another version)";
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

ObservableSeries read_observable(const std::string& path, const std::string& name) {
  h5::silence_errors();
  h5::File f = h5::File::open(path, h5::Access::read);
  ObservableSeries s;
  const std::string e = element(name);
  h5::H5Id value = h5::open_dataset(f, f.id(), e + "/value");
  s.value = h5::read_all<double>(f, value.get(), e + "/value");
  h5::H5Id step = h5::open_dataset(f, f.id(), e + "/step");
  s.step = h5::read_all<std::int64_t>(f, step.get(), e + "/step");
  h5::H5Id time = h5::open_dataset(f, f.id(), e + "/time");
  s.time_s = h5::read_all<double>(f, time.get(), e + "/time");
  return s;
}

}  // namespace sbdem
