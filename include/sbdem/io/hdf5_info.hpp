// The HDF5 library this build runs with (io/ is the only code that calls HDF5).
#pragma once
#include <string>

namespace sbdem {

// "1.10.8 (parallel)": H5get_libversion, and whether the library was built for MPI-IO.
std::string hdf5_library_version();

}  // namespace sbdem
