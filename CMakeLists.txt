# sbdem: MPI domain-decomposed DEM for the split-bottom ring shear cell.
cmake_minimum_required(VERSION 3.25)
project(sbdem VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

option(SBDEM_NATIVE "Compile for the build machine's CPU (-march=native)" OFF)
option(SBDEM_BUILD_TESTS "Build the test suite" ON)
option(SBDEM_BUILD_BENCHMARKS "Build the Google Benchmark kernels" ON)
# The lane helpers of the SIMD passes (include/sbdem/core/pack.hpp): auto takes the x86-64
# intrinsics on x86-64 and the portable C++ elsewhere (aarch64: NEON); generic takes the portable
# ones on x86-64 too, to check them against the x86 paths (same bits, tools/cross_test).
set(SBDEM_SIMD auto CACHE STRING "Lane helpers of the SIMD passes: auto or generic")
set_property(CACHE SBDEM_SIMD PROPERTY STRINGS auto generic)
if(NOT SBDEM_SIMD MATCHES "^(auto|generic)$")
  message(FATAL_ERROR "SBDEM_SIMD is '${SBDEM_SIMD}': use auto or generic")
endif()

# Bitwise reproducibility across rank counts and machines needs IEEE arithmetic: no fast-math,
# no FMA contraction that a compiler may apply differently in two code paths or two targets
# (-ffp-contract=off on every target: GCC contracts by default on aarch64).
set(SBDEM_CXX_FLAGS -Wall -Wextra -Wpedantic -Wshadow -ffp-contract=off)
if(SBDEM_SIMD STREQUAL "generic")
  list(APPEND SBDEM_CXX_FLAGS -DSBDEM_SIMD_GENERIC=1)
endif()
if(SBDEM_NATIVE)
  list(APPEND SBDEM_CXX_FLAGS -march=native)
endif()
# GCC 12 fuses the mixed -/+ of a rotation formula (c x - s y, s x + c y) into vfmaddsub in
# spite of -ffp-contract=off wherever FMA is in the instruction set: -march=x86-64-v3 (what a
# cluster compiles for its AVX2 nodes) gave 25 of them in sbdem (wedge wraps, ghosts, the
# drive, the averager), a build that fails script.no_fma. FMA is taken out of the set (x86 only;
# the AVX-512 contact passes, compiled by target attribute, avoid that formula).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  list(APPEND SBDEM_CXX_FLAGS -mno-fma)
endif()

find_package(MPI REQUIRED COMPONENTS C CXX)
set(HDF5_PREFER_PARALLEL TRUE)
find_package(HDF5 REQUIRED COMPONENTS C HL)
if(NOT HDF5_IS_PARALLEL)
  message(FATAL_ERROR "sbdem needs a parallel HDF5 (Debian: libhdf5-openmpi-dev); found a serial one")
endif()
find_package(METIS REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(toml11 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)

include(GNUInstallDirs)
file(GLOB_RECURSE SBDEM_LIB_SOURCES CONFIGURE_DEPENDS src/*.cpp)
list(FILTER SBDEM_LIB_SOURCES EXCLUDE REGEX ".*/app/main\\.cpp$")
# The build's identity for `sbdem --version` and run.json: git describe is taken at every
# build (cmake/build_info.cmake rewrites the generated source only when it changes).
set(SBDEM_GIT_DESCRIBE "" CACHE STRING "Version to record instead of git describe (e.g. for a release tarball)")
set(SBDEM_BUILD_INFO ${CMAKE_CURRENT_BINARY_DIR}/generated/build_info.cpp)
string(JOIN " " SBDEM_FLAGS_TEXT ${SBDEM_CXX_FLAGS})
set(SBDEM_BUILD_INFO_ARGS -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR} -DOUT=${SBDEM_BUILD_INFO}
    -DVERSION=${PROJECT_VERSION} "-DCOMPILER=${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}"
    -DBUILD_TYPE=${CMAKE_BUILD_TYPE} "-DFLAGS=${SBDEM_FLAGS_TEXT}" "-DGIT_DESCRIBE=${SBDEM_GIT_DESCRIBE}")
execute_process(COMMAND ${CMAKE_COMMAND} ${SBDEM_BUILD_INFO_ARGS} -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/build_info.cmake)
add_custom_target(sbdem_build_info
  COMMAND ${CMAKE_COMMAND} ${SBDEM_BUILD_INFO_ARGS} -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/build_info.cmake
  BYPRODUCTS ${SBDEM_BUILD_INFO}
  COMMENT "Recording git describe for sbdem --version"
  VERBATIM)

add_library(sbdem_core STATIC ${SBDEM_LIB_SOURCES} ${SBDEM_BUILD_INFO})
add_dependencies(sbdem_core sbdem_build_info)
target_include_directories(sbdem_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(sbdem_core SYSTEM PUBLIC ${HDF5_INCLUDE_DIRS})
target_compile_options(sbdem_core PUBLIC ${SBDEM_CXX_FLAGS})
target_compile_definitions(sbdem_core PUBLIC SBDEM_VERSION="${PROJECT_VERSION}" OMPI_SKIP_MPICXX=1
                           MPICH_SKIP_MPICXX=1 ${HDF5_DEFINITIONS})
target_link_libraries(sbdem_core PUBLIC MPI::MPI_CXX ${HDF5_C_HL_LIBRARIES} ${HDF5_C_LIBRARIES} METIS::METIS
                      Eigen3::Eigen toml11::toml11 CLI11::CLI11 ZLIB::ZLIB fmt::fmt
                      nlohmann_json::nlohmann_json)

add_executable(sbdem src/app/main.cpp)
target_link_libraries(sbdem PRIVATE sbdem_core)

# The man page, from the program's own --help (cmake/manpage.cmake).
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/sbdem.1
  COMMAND ${CMAKE_COMMAND} -DSBDEM=$<TARGET_FILE:sbdem> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/sbdem.1
          -DVERSION=${PROJECT_VERSION} -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/manpage.cmake
  DEPENDS sbdem ${CMAKE_CURRENT_SOURCE_DIR}/cmake/manpage.cmake
  COMMENT "Writing the man page sbdem.1 from sbdem --help"
  VERBATIM)
add_custom_target(sbdem_manpage ALL DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/sbdem.1)

# cmake --install: the program and its man page, the scenes (which `sbdem run|check|info NAME`
# finds from PREFIX/bin, app/scene_lookup.cpp), the user tools (run from the install tree as
# from a clone: they find the installed sbdem on PATH; the developer tools, which need a clone
# and a build directory, stay out), the documents with docs/ beside the README it links from.
set(SBDEM_DEVELOPER_TOOLS test check_format check_layout fuzz setup bench cross_test slurm_test
    demo)
set(SBDEM_TOOLS_EXCLUDE PATTERN "__pycache__" EXCLUDE PATTERN "*.pyc" EXCLUDE PATTERN "*.egg-info" EXCLUDE
    PATTERN "build" EXCLUDE)
foreach(tool IN LISTS SBDEM_DEVELOPER_TOOLS)
  list(APPEND SBDEM_TOOLS_EXCLUDE PATTERN "${tool}" EXCLUDE)
endforeach()
file(RELATIVE_PATH SBDEM_INPUTS_FROM_BIN ${CMAKE_INSTALL_FULL_BINDIR}
     ${CMAKE_INSTALL_FULL_DATADIR}/sbdem/inputs)
set_source_files_properties(src/app/scene_lookup.cpp PROPERTIES
  COMPILE_DEFINITIONS "SBDEM_INPUTS_FROM_BIN=\"${SBDEM_INPUTS_FROM_BIN}\"")
install(TARGETS sbdem RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/sbdem.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
install(DIRECTORY inputs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/sbdem/inputs)
install(DIRECTORY tools/ DESTINATION ${CMAKE_INSTALL_DATADIR}/sbdem/tools USE_SOURCE_PERMISSIONS
        ${SBDEM_TOOLS_EXCLUDE})
install(FILES README.md LICENSE CHANGELOG.md CITATION.cff DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs)

if(SBDEM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SBDEM_BUILD_BENCHMARKS)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  endif()
endif()
