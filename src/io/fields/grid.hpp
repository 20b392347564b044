// What fields.h5's writer, reader and XDMF sidecar share (layout in sbdem/io/fields_h5.hpp):
// which datasets lie on the (nr, nz) grid, and the sidecar's document.
#pragma once
#include <string>
#include <vector>

#include "sbdem/io/fields_h5.hpp"

namespace sbdem::fields_io {

// Does a dataset of this shape lie on the (nr, nz) grid (leading dimensions)?
inline bool on_grid(const std::vector<std::size_t>& shape, const FieldsFile& f) {
  return shape.size() >= 2 && shape[0] == f.r.size() && shape[1] == f.z.size();
}

// The XDMF document of the file h5_name (a name beside it) holding f.
std::string xdmf_document(const std::string& h5_name, const FieldsFile& f);

}  // namespace sbdem::fields_io
