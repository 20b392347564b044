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
// For netCDF/xarray (CF conventions; root attribute Conventions = "CF-1.8"), every dataset of
// /fields whose leading dimensions are (nr, nz) also carries units (CF/UDUNITS spelling of
// unit: "kg m-3", "s-1"), long_name (its description), dimension scales (r, z[, component[,
// component2]]) and, for float64 data, NaN in the bins where valid is 0 with _FillValue NaN
// (FieldsFile itself holds 0 there). The scales are coordinate datasets in /fields:
//   /fields/r, /fields/z             (nr), (nz)        bin centres, m (copies of /grid/r, z)
//   /fields/component, component2    (3)               "r", "theta", "z" (variable-length)
// so xarray.open_dataset(PATH, group="fields") gives r, z and component coordinates (engines
// h5netcdf and netcdf4). /grid/* carry units too and are each their own dimension scale (so
// group="grid" opens as well). /surface/r and /surface/r_edges are the dimension scales of
// /surface (group="surface" opens), whose datasets on r carry units and long_name too. A
// window mean (any dataset but NAME_stderr, NAME_neff, valid and stderr_converged) carries
// cell_methods "time: mean" and ancillary_variables naming its NAME_stderr, NAME_neff; /fields
// and /surface carry the root's attributes (the run's metadata) as well; /fields/valid names
// the fields kept in invalid bins (those not masked) and has flag_values 0, 1.
// Beside PATH, fields.xdmf (PATH with .xdmf for .h5) lets ParaView open the (r, z) maps: a
// mesh of the bins (a 2DSMesh whose nodes are the bin corners, r along x and z along y) with
// every grid field of /fields as cell data (vectors as Vector, tensors as Tensor), referring
// to the datasets of PATH by name.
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
  bool masked = true;  // grid fields: NaN in the file where valid is 0 (false: kept there)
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

// Writes f to path (through path + ".tmp" and a rename), then its XDMF sidecar. Throws
// std::runtime_error.
void write_fields_h5(const std::string& path, const FieldsFile& f);
// Reads a file written by write_fields_h5 (datasets in name order, attributes in name order;
// the coordinate datasets of /fields left out, and the NaN of invalid bins read back as the
// 0 that FieldsFile holds there: the round trip is exact, but for the root attribute
// Conventions, which the writer adds).
FieldsFile read_fields_h5(const std::string& path);

// "DIR/fields.h5" -> "DIR/fields.xdmf".
std::string fields_xdmf_path(const std::string& h5_path);
// CF (UDUNITS) spelling of a unit as FieldDataset writes it: "kg/m^3" -> "kg m-3",
// "1/s" -> "s-1", "m/s" -> "m s-1"; "1", "Pa", "rad/s" -> "rad s-1".
std::string cf_units(const std::string& unit);

}  // namespace sbdem
