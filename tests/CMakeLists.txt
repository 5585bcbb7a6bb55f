find_package(GTest REQUIRED)
include(GoogleTest)

# One test binary per area: tests/unit/<area>/*.cpp -> build/bin/test_<area>.
function(stylecast_unit_tests area)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/${area}/*.cpp)
  if(NOT sources)
    return()
  endif()
  add_executable(test_${area} ${sources})
  target_link_libraries(test_${area} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
  target_include_directories(test_${area} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_compile_definitions(test_${area} PRIVATE
    STYLECAST_DATA_DIR="${STYLECAST_DATA_DIR}"
    STYLECAST_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
    STYLECAST_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  gtest_discover_tests(test_${area} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit TIMEOUT 300)
endfunction()

stylecast_unit_tests(bvh stylecast_motion)
stylecast_unit_tests(kinematics stylecast_motion)
stylecast_unit_tests(data stylecast_data)
stylecast_unit_tests(eval stylecast_eval)
stylecast_unit_tests(model stylecast_model stylecast_train)  # the model tests train small models
stylecast_unit_tests(train stylecast_train)
target_link_libraries(test_model PRIVATE nlohmann_json::nlohmann_json)  # edits model.json in a test
stylecast_unit_tests(tools stylecast_motion)
if(TARGET test_tools)
  # The tools tests run build/bin/stylecast and read its --json output.
  add_dependencies(test_tools stylecast)
  target_link_libraries(test_tools PRIVATE nlohmann_json::nlohmann_json)
endif()
stylecast_unit_tests(transport stylecast_transport)
stylecast_unit_tests(runtime stylecast_runtime)
stylecast_unit_tests(launch stylecast_launch)
if(TARGET stylecast_node)
  stylecast_unit_tests(node stylecast_node)  # the --config reader, and a Node in the test process
endif()
stylecast_unit_tests(render stylecast_render PkgConfig::CAIRO)  # cairo: reads the PNGs back
if(TARGET test_render)
  add_dependencies(test_render stylecast)  # render_cli_test runs build/bin/stylecast render
endif()

# Python clients decode what the C++ codec writes: python_decode.py runs the writer, then
# decodes every message type with the protoc-generated modules in build/python.
add_executable(transport_sample_writer integration/transport_sample_writer.cpp)
target_link_libraries(transport_sample_writer PRIVATE stylecast_transport)
target_include_directories(transport_sample_writer PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
add_dependencies(transport_sample_writer stylecast_msgs_python)
add_test(NAME transport_python_decode
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/python_decode.py
                 --writer $<TARGET_FILE:transport_sample_writer> --work-dir ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(transport_python_decode PROPERTIES SKIP_RETURN_CODE 77 LABELS integration TIMEOUT 60
                     ENVIRONMENT PYTHONPATH=${CMAKE_BINARY_DIR}/python)

# stylecast-sim: unit tests of its core (pacing, scenarios, faults) and multi-process tests
# that start build/bin/stylecast-sim and subscribe to it.
if(TARGET stylecast_sim_core)
  stylecast_unit_tests(sim stylecast_sim_core)
  add_executable(test_sim_integration integration/sim/sim_integration_test.cpp)
  target_link_libraries(test_sim_integration PRIVATE stylecast_transport nlohmann_json::nlohmann_json
                        GTest::gtest GTest::gtest_main)
  target_include_directories(test_sim_integration PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_compile_definitions(test_sim_integration PRIVATE
    STYLECAST_DATA_DIR="${STYLECAST_DATA_DIR}"
    STYLECAST_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
  add_dependencies(test_sim_integration stylecast-sim)
  gtest_discover_tests(test_sim_integration DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration TIMEOUT 120)
endif()

# stylecast topic list|echo|hz: runs build/bin/stylecast against a publisher in the test
# (and, when it is built, against build/bin/stylecast-sim replaying a take).
add_executable(test_topic_tools integration/topic/topic_tools_test.cpp)
target_link_libraries(test_topic_tools PRIVATE stylecast_transport nlohmann_json::nlohmann_json
                      GTest::gtest GTest::gtest_main)
target_include_directories(test_topic_tools PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_compile_definitions(test_topic_tools PRIVATE
  STYLECAST_DATA_DIR="${STYLECAST_DATA_DIR}"
  STYLECAST_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(test_topic_tools stylecast)
if(TARGET stylecast-sim)
  target_compile_definitions(test_topic_tools PRIVATE STYLECAST_HAVE_SIM)
  add_dependencies(test_topic_tools stylecast-sim)
endif()
gtest_discover_tests(test_topic_tools DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration TIMEOUT 120)

# Outside judge: Blender's BVH importer reads what we write; its pose bones match our FK.
add_test(NAME blender_bvh_import
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/blender_bvh_check.sh
                 ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${STYLECAST_DATA_DIR} ${CMAKE_CURRENT_BINARY_DIR}/blender)
set_tests_properties(blender_bvh_import PROPERTIES SKIP_RETURN_CODE 77 LABELS integration TIMEOUT 600)

# stylecast-node: multi-process tests with build/bin/stylecast-sim feeding the node.
if(TARGET stylecast-node AND TARGET stylecast-sim)
  add_executable(test_node_integration integration/node/node_integration_test.cpp)
  target_link_libraries(test_node_integration PRIVATE stylecast_transport stylecast_motion
                        nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
  target_include_directories(test_node_integration PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_compile_definitions(test_node_integration PRIVATE
    STYLECAST_DATA_DIR="${STYLECAST_DATA_DIR}"
    STYLECAST_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
    STYLECAST_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(test_node_integration stylecast stylecast-node stylecast-sim)  # stylecast: proxy
  gtest_discover_tests(test_node_integration DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration TIMEOUT 120)
endif()

# stylecast launch: small launch files of sh/sleep processes (exit codes, signals, nothing left
# behind), and the Python example against a live simulator + node started by a launch file.
add_executable(test_launch_integration integration/launch/launch_integration_test.cpp)
target_link_libraries(test_launch_integration PRIVATE nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
target_include_directories(test_launch_integration PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_compile_definitions(test_launch_integration PRIVATE
  STYLECAST_DATA_DIR="${STYLECAST_DATA_DIR}"
  STYLECAST_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
  STYLECAST_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(test_launch_integration stylecast)  # the demo tests also use stylecast-sim and -node when built
gtest_discover_tests(test_launch_integration DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration TIMEOUT 120)

add_test(NAME example_python_subscribe
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/launch/python_example_check.sh
                 ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/python ${STYLECAST_DATA_DIR})
set_tests_properties(example_python_subscribe PROPERTIES SKIP_RETURN_CODE 77 LABELS integration TIMEOUT 120)

# Replays of held-out recordings through stylecast-sim and stylecast-node: live scores against
# zero-velocity, the node against the offline model, a style switch, restarts of either process.
if(TARGET stylecast-node AND TARGET stylecast-sim)
  add_executable(test_replay_integration integration/replay/replay_integration_test.cpp)
  target_link_libraries(test_replay_integration PRIVATE stylecast_transport stylecast_eval stylecast_data
                        stylecast_model GTest::gtest GTest::gtest_main)
  target_include_directories(test_replay_integration PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_compile_definitions(test_replay_integration PRIVATE
    STYLECAST_DATA_DIR="${STYLECAST_DATA_DIR}"
    STYLECAST_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
    STYLECAST_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(test_replay_integration stylecast-node stylecast-sim)
  gtest_discover_tests(test_replay_integration DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration TIMEOUT 180)
endif()

# Reliability: every fault kind of the simulator at up to 10 % at once, a flood of subject ids,
# stalled and slow subscribers (tests/integration/faults); the soak's 60 s smoke run is in
# bench/CMakeLists.txt (label soak).
if(TARGET stylecast-node AND TARGET stylecast-sim)
  add_executable(test_faults_integration integration/faults/faults_integration_test.cpp)
  target_link_libraries(test_faults_integration PRIVATE stylecast_transport stylecast_motion
                        nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
  target_include_directories(test_faults_integration PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_compile_definitions(test_faults_integration PRIVATE
    STYLECAST_DATA_DIR="${STYLECAST_DATA_DIR}"
    STYLECAST_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
    STYLECAST_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(test_faults_integration stylecast-node stylecast-sim)
  gtest_discover_tests(test_faults_integration DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration TIMEOUT 180)
endif()

# CURVE access control: stylecast keygen, a node with allow-lists, a listed and an unlisted
# stylecast-sim, subscribers with and without keys (docs/security.md).
if(TARGET stylecast-node AND TARGET stylecast-sim)
  add_executable(test_security_integration integration/security/security_integration_test.cpp)
  target_link_libraries(test_security_integration PRIVATE stylecast_transport GTest::gtest GTest::gtest_main)
  target_include_directories(test_security_integration PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_compile_definitions(test_security_integration PRIVATE
    STYLECAST_DATA_DIR="${STYLECAST_DATA_DIR}"
    STYLECAST_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
    STYLECAST_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(test_security_integration stylecast stylecast-node stylecast-sim)
  gtest_discover_tests(test_security_integration DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration TIMEOUT 120)
endif()

# Nothing lost, nothing twice, in order: 10,000 paced frames and bursts from
# build/bin/delivery_publisher to a subscriber in the test, over tcp loopback.
add_executable(delivery_publisher integration/transport/delivery_publisher.cpp)
target_link_libraries(delivery_publisher PRIVATE stylecast_transport)
add_executable(test_delivery integration/transport/delivery_test.cpp)
target_link_libraries(test_delivery PRIVATE stylecast_transport GTest::gtest GTest::gtest_main)
target_include_directories(test_delivery PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_compile_definitions(test_delivery PRIVATE STYLECAST_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(test_delivery delivery_publisher)
gtest_discover_tests(test_delivery DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration TIMEOUT 300)
# The handshake tests in tests/unit/transport play raw libzmq peers (PLAIN, forged keys).
target_link_libraries(test_transport PRIVATE cppzmq)
