find_package(benchmark REQUIRED)
# One Google Benchmark program per bench/bench_*.cpp. Peer comparisons (PCL, Open3D) are scripts in
# bench/peers/, run by hand or by `make bench`; results and commands in BENCHMARK.md.
file(GLOB CLEANPATH_BENCH_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp")
foreach(src IN LISTS CLEANPATH_BENCH_SOURCES)
  get_filename_component(name "${src}" NAME_WE)
  add_executable(${name} "${src}")
  target_link_libraries(${name} PRIVATE cleanpath benchmark::benchmark cleanpath_warnings)
  # Private headers too: bench_preprocess switches the AVX-512 kernels off (preprocess/simd.hpp).
  target_include_directories(${name} PRIVATE "${PROJECT_SOURCE_DIR}/src")
endforeach()
# A measurement, not a Google Benchmark: the plan's coverage on the simulator's true surface (issue 16).
add_executable(true_coverage true_coverage.cpp)
target_link_libraries(true_coverage PRIVATE cleanpath cleanpath_warnings)
# A measurement: the cell cycle with manual turns, an indexed and a coordinated turntable (issue 18).
add_executable(cell_modes cell_modes.cpp)
target_link_libraries(cell_modes PRIVATE cleanpath cleanpath_warnings)
# A measurement: where the part ends (issue 26): outliers and a fixture under the rim, on the true surface.
add_executable(rim rim.cpp)
target_link_libraries(rim PRIVATE cleanpath cleanpath_warnings)
