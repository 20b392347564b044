// The layout of particles.h5 (documented in sbdem/io/h5md.hpp), shared by its writer and its
// readers: the per-particle H5MD elements as one table (name, components, number type, how
// it is stored over time, its unit), the paths of their datasets and XDMF views, and the
// creation of a file's structure (rank 0 alone, serial driver) and of a continuation record.
#pragma once
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "../h5/h5.hpp"

namespace sbdem::h5md_io {

enum class Storage {
  series,  // time-dependent, one row per snapshot: value (T, N[, 3]) with the shared step, time
  once,    // constant: value (1, N) written at the file's first snapshot, own step (1), time (1)
  fixed,   // time-independent H5MD element: a dataset (N) directly under /particles/all
};
enum class Number { f64, i64, i8 };

// One per-particle H5MD element under /particles/all.
struct ElementSpec {
  const char* name;
  int ncomp;  // 1 (scalar per particle) or 3 (vector)
  Number type;
  Storage storage;
  int offset;        // first of its ncomp entries in SnapshotRow::value (float64 elements)
  const char* unit;  // H5MD unit attribute ("" for none)
};

inline constexpr ElementSpec kElements[] = {
    {"position", 3, Number::f64, Storage::series, 0, "m"},
    {"velocity", 3, Number::f64, Storage::series, 3, "m s-1"},
    {"angular_velocity", 3, Number::f64, Storage::series, 6, "rad s-1"},
    {"species", 1, Number::i8, Storage::series, 0, ""},
    {"radius", 1, Number::f64, Storage::once, 9, "m"},
    {"id", 1, Number::i64, Storage::once, 0, ""},
    {"mass", 1, Number::f64, Storage::fixed, 10, "kg"},
};
inline constexpr std::size_t kNumElements = sizeof(kElements) / sizeof(kElements[0]);
inline constexpr std::size_t kPosition = 0, kSpecies = 3, kRadius = 4, kId = 5, kMass = 6;
static_assert(kElements[kId].type == Number::i64 && kElements[kRadius].storage == Storage::once);

hid_t file_type(Number t);
hid_t memory_type(Number t);
// /particles/all/NAME/LEAF; the element itself for an empty leaf or a time-independent one.
std::string element_path(const ElementSpec& e, const char* leaf);
// Trailing (per-snapshot) dimensions of an element's value: {N} or {N, 3}.
std::vector<hsize_t> row_shape(const ElementSpec& e, std::int64_t n_total);
// The XDMF view of snapshot t of an element: /xdmf/NAME_t, a virtual dataset (N[, 3]); the
// constant elements have the one view /xdmf/NAME_0.
std::string view_path(const ElementSpec& e, std::int64_t t);
// Creates the view of row `row` of an element's value (collective, identical on every rank).
void create_view(const h5::File& f, const ElementSpec& e, std::int64_t row, std::int64_t n_total);

using Parameters = std::vector<std::pair<std::string, std::string>>;
// /h5md (version, author, creator, units module) and /parameters of a new file (serial):
// shared with observables.h5.
void write_h5md_header(const h5::File& f, const std::string& author, const Parameters& params);
// Rank 0 alone: the whole structure of a new file, with the serial driver.
void create_structure(const std::string& path, std::int64_t n_total, const std::string& author,
                      const Parameters& params);
// Rank 0 alone, before a continued run opens the file: its parameters beside the first run's,
// as /parameters/continued_at_STEP/NAME (replacing those of an earlier continuation from the
// same step).
void record_continuation(const std::string& path, std::int64_t step, const Parameters& params);

}  // namespace sbdem::h5md_io
