// The layout of checkpoint.h5 (documented in sbdem/io/checkpoint.hpp), shared by its writer,
// its reader and its checksum: the names of its groups and datasets, and every distributed
// dataset in file order as a view (name, row bytes, rows held here, their first global row,
// the dataset's rows), which the writer builds on its block and the reader on the whole file,
// so the two cannot list the datasets differently.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "sbdem/io/checkpoint.hpp"

namespace sbdem::checkpoint_io {

inline constexpr const char* kFormatName = "sbdem checkpoint";

// /springs/walls/W
std::string wall_group(std::size_t w);

// The spring archive as the datasets store it, column by column.
struct SpringColumns {
  std::vector<std::int64_t> lo, hi;                // /springs/pairs/{lo, hi}
  std::vector<std::int8_t> image;                  // /springs/pairs/image
  std::vector<Vec3> spring;                        // /springs/pairs/spring, m
  std::vector<std::vector<std::int64_t>> wall_id;  // /springs/walls/W/id
  std::vector<std::vector<Vec3>> wall_spring;      // /springs/walls/W/spring, m
  bool rolling = false;                            // the rolling datasets exist:
  std::vector<Vec3> rolling_angle;                 // /springs/pairs/rolling, rad
  std::vector<std::vector<Vec3>> wall_rolling;     // /springs/walls/W/rolling, rad
};
SpringColumns columns_of(const ContactHistory& s);

// Rows of one distributed dataset held here.
struct DatasetView {
  std::string name;
  const void* data;
  std::size_t row_bytes;
  std::size_t count;   // rows held here
  std::int64_t first;  // global index of the first of them
  std::int64_t total;  // rows in the dataset
};

// /particles/NAME, one per field of SBDEM_PARTICLE_STATE_FIELDS.
std::vector<DatasetView> particle_views(const ParticleStore& ps, std::int64_t first,
                                        std::int64_t total);
// /springs/pairs/... then /springs/walls/W/... for each wall (the rolling angles after the
// springs, when the run has rolling resistance; a run without has exactly the older layout).
std::vector<DatasetView> spring_views(const SpringColumns& c, std::int64_t pair_first,
                                      std::int64_t pair_total,
                                      const std::vector<std::int64_t>& wall_first,
                                      const std::vector<std::int64_t>& wall_total);
// GROUP/NAME for each named array (held whole).
void add_array_views(std::vector<DatasetView>& v, const std::string& group,
                     const NamedArrays& arrays);

}  // namespace sbdem::checkpoint_io
