# Benchmarks: every bench/bench_NAME.cpp becomes the Google Benchmark executable bench_NAME,
# linked with sbdem_core and the MPI-aware main in bench/support/. They are built, not run by
# ctest; run one with e.g. `tools/mpirun -np 2 build/bench/bench_NAME`.
set(SBDEM_BENCH_MAIN ${CMAKE_CURRENT_SOURCE_DIR}/support/bench_mpi_main.cpp)
add_library(sbdem_bench_main OBJECT ${SBDEM_BENCH_MAIN})
target_link_libraries(sbdem_bench_main PUBLIC sbdem_core benchmark::benchmark)

file(GLOB SBDEM_BENCHMARKS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(source IN LISTS SBDEM_BENCHMARKS)
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE sbdem_bench_main sbdem_core benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE SBDEM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()

# partition_census: decomposition counts for the scaling model (no benchmark, no MPI run).
add_executable(partition_census partition_census.cpp)
target_link_libraries(partition_census PRIVATE sbdem_core)
# mpi_costs: ping-pong, exchange and vote costs on 2 ranks for the same model.
add_executable(mpi_costs mpi_costs.cpp)
target_link_libraries(mpi_costs PRIVATE MPI::MPI_CXX)
