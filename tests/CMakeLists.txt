# Test registration. Files are found by name, so adding a test is adding a file:
#   tests/test_NAME.cpp    GoogleTest executable test_NAME, run on one rank (Open MPI singleton,
#                          no mpirun); every TEST is its own ctest entry, test_NAME.SUITE.TEST.
#                          Label unit.
#   tests/mpi_NAME.cpp     GoogleTest executable mpi_NAME, run through tools/mpirun as ctest
#                          tests mpi_NAME.np1 ... mpi_NAME.np4 (SBDEM_MPI_TEST_RANKS).  Label mpi.
#   tests/scripts/NAME.sh  bash script, ctest test script.NAME.  Label script.
# Each executable or script runs in its own directory, build/tests/work/NAME (mpi: NAME.npN),
# shared by the TESTs of one executable, so a test names its files after itself. All tests see
# SBDEM_SOURCE_DIR (to find inputs/); mpi and script tests also SBDEM_BUILD_DIR; scripts also
# SBDEM_BIN (the sbdem executable) and SBDEM_MPIRUN (tools/mpirun).
find_package(GTest REQUIRED)
include(GoogleTest)

set(SBDEM_MPI_TEST_RANKS 1 2 3 4 CACHE STRING "Rank counts every tests/mpi_* executable runs with")
set(SBDEM_TEST_TIMEOUT 300 CACHE STRING "Default per-test timeout in seconds")

set(SBDEM_MPIRUN ${PROJECT_SOURCE_DIR}/tools/mpirun)
set(SBDEM_TEST_WORK ${CMAKE_CURRENT_BINARY_DIR}/work)
set(SBDEM_TEST_ENV "SBDEM_SOURCE_DIR=${PROJECT_SOURCE_DIR}" "SBDEM_BUILD_DIR=${PROJECT_BINARY_DIR}")

# The MPI-aware GoogleTest main, compiled once and linked into every test executable.
add_library(sbdem_gtest_main OBJECT support/gtest_mpi_main.cpp)
target_link_libraries(sbdem_gtest_main PUBLIC sbdem_core GTest::gtest)

function(sbdem_test_executable name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE sbdem_gtest_main sbdem_core GTest::gtest)
  file(MAKE_DIRECTORY ${SBDEM_TEST_WORK}/${name})
endfunction()

# Serial tests: one ctest entry per TEST, listed when ctest runs (PRE_TEST) rather than after
# each link, so a test executable that crashes cannot fail the build of sbdem. (If one cannot
# list its tests, ctest stops with "Error running test executable" and its path.)
file(GLOB SBDEM_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(source IN LISTS SBDEM_UNIT_TESTS)
  get_filename_component(name ${source} NAME_WE)
  sbdem_test_executable(${name} ${source})
  gtest_discover_tests(${name}
    WORKING_DIRECTORY ${SBDEM_TEST_WORK}/${name}
    DISCOVERY_MODE PRE_TEST
    DISCOVERY_TIMEOUT 60
    TEST_PREFIX ${name}.
    # One variable only: CMake 3.25 flattens list-valued properties given here.
    PROPERTIES TIMEOUT ${SBDEM_TEST_TIMEOUT} LABELS unit ENVIRONMENT "SBDEM_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endforeach()

# Parallel tests: the whole executable once per rank count, through tools/mpirun.
file(GLOB SBDEM_MPI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/mpi_*.cpp)
foreach(source IN LISTS SBDEM_MPI_TESTS)
  get_filename_component(name ${source} NAME_WE)
  sbdem_test_executable(${name} ${source})
  foreach(np IN LISTS SBDEM_MPI_TEST_RANKS)
    set(dir ${SBDEM_TEST_WORK}/${name}.np${np})
    file(MAKE_DIRECTORY ${dir})
    add_test(NAME ${name}.np${np}
             COMMAND ${SBDEM_MPIRUN} -np ${np} $<TARGET_FILE:${name}>
             WORKING_DIRECTORY ${dir})
    set_tests_properties(${name}.np${np} PROPERTIES
      PROCESSORS ${np} LABELS mpi TIMEOUT ${SBDEM_TEST_TIMEOUT} ENVIRONMENT "${SBDEM_TEST_ENV}")
  endforeach()
endforeach()

# Script tests: end-to-end checks of the sbdem executable.
file(GLOB SBDEM_SCRIPT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/scripts/*.sh)
foreach(script IN LISTS SBDEM_SCRIPT_TESTS)
  get_filename_component(name ${script} NAME_WE)
  set(dir ${SBDEM_TEST_WORK}/script.${name})
  file(MAKE_DIRECTORY ${dir})
  add_test(NAME script.${name} COMMAND bash ${script} WORKING_DIRECTORY ${dir})
  set_tests_properties(script.${name} PROPERTIES
    LABELS script TIMEOUT ${SBDEM_TEST_TIMEOUT}
    ENVIRONMENT "${SBDEM_TEST_ENV};SBDEM_BIN=$<TARGET_FILE:sbdem>;SBDEM_MPIRUN=${SBDEM_MPIRUN}")
endforeach()
