# Cross build for 64-bit ARM Linux (Grace, Graviton, A64FX) with Debian's g++-aarch64-linux-gnu.
# The arm64 libraries (Open MPI, parallel HDF5, METIS, fmt, GoogleTest, with the header-only
# ones) are Debian's arm64 packages unpacked into one folder, SBDEM_ARM64_ROOT (tools/cross_test
# makes it; installing them through dpkg would remove the amd64 Open MPI and HDF5 packages,
# which are not co-installable). Every library and header is looked for there only; programs on
# the build machine. Executables run through qemu-aarch64 with that folder as the guest's root
# for the loader and libraries (CMAKE_CROSSCOMPILING_EMULATOR: ctest and test discovery use it).
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)

if(NOT DEFINED ENV{SBDEM_ARM64_ROOT})
  message(FATAL_ERROR "SBDEM_ARM64_ROOT is not set: the folder of the unpacked arm64 packages "
                      "(tools/cross_test makes it)")
endif()
set(SBDEM_ARM64_ROOT $ENV{SBDEM_ARM64_ROOT})
set(CMAKE_FIND_ROOT_PATH ${SBDEM_ARM64_ROOT} /usr/aarch64-linux-gnu)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

# The link resolves the libraries' own dependencies in the unpacked folder; the executables
# find Open MPI's and HDF5's private library folders at run time by RPATH.
set(_arm64_lib ${SBDEM_ARM64_ROOT}/usr/lib/aarch64-linux-gnu)
foreach(_kind EXE SHARED MODULE)
  set(CMAKE_${_kind}_LINKER_FLAGS_INIT "-Wl,-rpath-link,${_arm64_lib}:${SBDEM_ARM64_ROOT}/lib/aarch64-linux-gnu")
endforeach()

# No compiler wrappers for the target: Open MPI is found through its pkg-config files in the
# unpacked folder (never the build machine's), HDF5 by its files (FindHDF5 knows Debian's
# hdf5/openmpi folders).
set(ENV{PKG_CONFIG_LIBDIR} ${_arm64_lib}/pkgconfig:${SBDEM_ARM64_ROOT}/usr/share/pkgconfig)
set(ENV{PKG_CONFIG_SYSROOT_DIR} ${SBDEM_ARM64_ROOT})
set(ENV{PKG_CONFIG_PATH} "")
set(MPI_C_COMPILER "" CACHE FILEPATH "")
set(MPI_CXX_COMPILER "" CACHE FILEPATH "")
set(MPI_mpi_LIBRARY ${_arm64_lib}/openmpi/lib/libmpi.so CACHE FILEPATH "")
set(MPI_CXX_SKIP_MPICXX ON CACHE BOOL "")
set(HDF5_C_COMPILER_EXECUTABLE "" CACHE FILEPATH "")
set(HDF5_NO_FIND_PACKAGE_CONFIG_FILE ON)
set(HDF5_ROOT ${_arm64_lib}/hdf5/openmpi)

find_program(SBDEM_QEMU_AARCH64 NAMES qemu-aarch64 qemu-aarch64-static)
if(SBDEM_QEMU_AARCH64)
  set(CMAKE_CROSSCOMPILING_EMULATOR ${SBDEM_QEMU_AARCH64} -L ${SBDEM_ARM64_ROOT})
endif()
