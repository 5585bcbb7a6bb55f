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
stylecast_benchmark(bench_node stylecast_node stylecast_runtime_torch stylecast_motion)  # stylecast_node: the wire edge
target_include_directories(bench_node PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
target_compile_definitions(bench_node PRIVATE STYLECAST_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                           STYLECAST_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(bench_node stylecast-node stylecast-sim)

# The soak: stylecast-sim (50 subjects at 30 fps, faults on) and stylecast-node for --minutes
# (default 10), node memory, windows received vs expected and latency over time (plain program,
# docs/reliability-faults.md). The ctest soak_smoke runs 60 s of it with bounds.
stylecast_benchmark(bench_soak stylecast_transport nlohmann_json::nlohmann_json)
target_include_directories(bench_soak PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
target_compile_definitions(bench_soak PRIVATE STYLECAST_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                           STYLECAST_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(bench_soak stylecast-node stylecast-sim)
if(STYLECAST_BUILD_TESTS)
  # 60 s with the soak's load: memory may grow by at most 16 MiB between the first and the
  # last sample, and at least 85 % of the expected windows must arrive.
  add_test(NAME soak_smoke
           COMMAND bench_soak --seconds 60 --period 10 --max-rss-growth-mib 16 --min-window-fraction 0.85)
  # Alone: its 50 subjects would load the machine under the other tests' timing checks.
  set_tests_properties(soak_smoke PROPERTIES LABELS soak TIMEOUT 240 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
endif()
