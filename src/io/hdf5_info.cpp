// HDF5 library version at run time (it may differ from the headers'; HDF5 itself refuses a
// mismatch of major.minor).
#include "sbdem/io/hdf5_info.hpp"

#include <hdf5.h>

namespace sbdem {

std::string hdf5_library_version() {
  unsigned major = 0, minor = 0, release = 0;
  H5get_libversion(&major, &minor, &release);
#ifdef H5_HAVE_PARALLEL
  const char* kind = " (parallel)";
#else
  const char* kind = " (serial)";
#endif
  return std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(release) + kind;
}

}  // namespace sbdem
