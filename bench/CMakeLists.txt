# Benchmarks (Google Benchmark), never run by the tests: build/bin/bench_<name>.
# One entry per benchmark binary: bench/<name>.cpp -> build/bin/<name>, linked to its libraries.
find_package(benchmark REQUIRED)

function(stylecast_benchmark name)
  add_executable(${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN} benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE STYLECAST_DATA_DIR="${STYLECAST_DATA_DIR}")
endfunction()

stylecast_benchmark(bench_bvh stylecast_motion)

# The node's figures: compute per window, end-to-end latency (starts stylecast-sim and
# stylecast-node), capacity. Plain program with its own percentile table.
stylecast_benchmark(bench_node stylecast_runtime stylecast_motion)
target_include_directories(bench_node PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
target_compile_definitions(bench_node PRIVATE STYLECAST_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                           STYLECAST_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(bench_node stylecast-node stylecast-sim)
