# Benchmarks (Google Benchmark), never run by the tests: build/bin/bench_<name>.
# One entry per benchmark binary: bench/<name>.cpp -> build/bin/<name>, linked to its libraries.
find_package(benchmark REQUIRED)

function(stylecast_benchmark name)
  add_executable(${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN} benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE STYLECAST_DATA_DIR="${STYLECAST_DATA_DIR}")
endfunction()

stylecast_benchmark(bench_bvh stylecast_motion)
