// The checksums of a checkpoint (see sbdem/io/checkpoint.hpp): FNV-1a 64 over the run header,
// plus per dataset mix(name, rows, sum over rows of mix(FNV-1a(name, row index, row bytes))).
// The row sum is order-free, so ranks add their blocks' sums and the serial reader gets the
// same number from the whole file, whatever the rank count that wrote it.
#pragma once
#include <cstdint>
#include <vector>

#include "layout.hpp"

namespace sbdem::checkpoint_io {

// The run header; its state part (what the trajectory depends on) alone when !with_scene.
std::uint64_t header_hash(const CheckpointInfo& info, std::int64_t n_total, std::int64_t n_walls,
                          bool with_scene);
// The sum of the row hashes of the rows a view holds.
std::uint64_t view_sum(const DatasetView& d);
// header + the parts of the first n views (all when n is larger), sums[i] being view i's sum
// over all rows.
std::uint64_t fold(std::uint64_t header, const std::vector<DatasetView>& views,
                   const std::vector<std::uint64_t>& sums, std::size_t n = SIZE_MAX);

}  // namespace sbdem::checkpoint_io
