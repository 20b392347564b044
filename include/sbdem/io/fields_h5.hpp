// The toroidal-average fields file (fields.h5, SPEC section 7), written serially by one rank:
//   /grid/r, /grid/z                 (nr), (nz)        bin centres, m
//   /grid/r_edges, /grid/z_edges     (nr+1), (nz+1)    bin edges, m
//   /fields/NAME                     (nr, nz), (nr, nz, 3) or (nr, nz, 3, 3) float64, row-major,
//                                    components in the local cylindrical basis (r, theta, z);
//                                    each dataset has the string attributes unit and description
//   /fields/valid                    (nr, nz) uint8
//   /surface/r, /surface/r_edges     (ns), (ns+1)      radial bins of the surface profile, m
//   /surface/NAME                    (ns) float64      the surface profile (unit, description)
// Root attributes: strings (fixed-length ASCII, any length: the file uses dense attribute
// storage, so a long scene text fits), float64 and int64 scalars.
// The file is written to PATH.tmp and renamed onto PATH, so a reader never sees a partial
// file. Any HDF5 failure becomes a std::runtime_error naming the file and the operation.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace sbdem {

struct FieldDataset {
  std::string name;                // dataset name under /fields
  std::vector<std::size_t> shape;  // (nr, nz[, 3[, 3]])
  std::vector<double> values;      // row-major, product of shape entries
  std::string unit;                // SI unit ("1": dimensionless)
  std::string description;         // one line: what the field is
};

struct FieldsFile {
  std::vector<double> r, z;              // m, bin centres
  std::vector<double> r_edges, z_edges;  // m, bin edges
  std::vector<FieldDataset> fields;      // /fields/NAME (float64)
  std::vector<std::uint8_t> valid;       // (nr, nz): 1 where the bin's fields are meaningful
  std::vector<double> surface_r, surface_r_edges;  // m, surface profile bins (may be empty)
  std::vector<FieldDataset> surface;               // /surface/NAME (float64)
  std::vector<std::pair<std::string, std::string>> string_attrs;
  std::vector<std::pair<std::string, double>> number_attrs;
  std::vector<std::pair<std::string, std::int64_t>> integer_attrs;

  // The field of that name, or nullptr.
  const FieldDataset* find(const std::string& name) const;
};

// Writes f to path (through path + ".tmp" and a rename). Throws std::runtime_error.
void write_fields_h5(const std::string& path, const FieldsFile& f);
// Reads a file written by write_fields_h5 (datasets in name order, attributes in name order).
FieldsFile read_fields_h5(const std::string& path);

}  // namespace sbdem
