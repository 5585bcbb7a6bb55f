find_package(GTest REQUIRED)
include(GoogleTest)

# What every test binary is told: where the motion data, the built binaries and the sources are
# (tests/support/test_support.hpp, integration_paths.hpp), and the shared support headers.
function(stylecast_test_target target)
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_compile_definitions(${target} PRIVATE
    STYLECAST_DATA_DIR="${STYLECAST_DATA_DIR}"
    STYLECAST_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
    STYLECAST_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endfunction()

# One test binary per area: tests/unit/<area>/*.cpp -> build/bin/test_<area>.
function(stylecast_unit_tests area)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/${area}/*.cpp)
  if(NOT sources)
    return()
  endif()
  add_executable(test_${area} ${sources})
  target_link_libraries(test_${area} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
  stylecast_test_target(test_${area})
  gtest_discover_tests(test_${area} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit TIMEOUT 300)
endfunction()

# A multi-process test binary: tests/integration/<source> -> build/bin/<name>, its tests labelled
# integration. LIBS: what it links; RUNS: the executables it starts (built before it); TIMEOUT:
# seconds per test.
function(stylecast_integration_test name source)
  cmake_parse_arguments(A "" "TIMEOUT" "LIBS;RUNS" ${ARGN})
  add_executable(${name} integration/${source})
  target_link_libraries(${name} PRIVATE ${A_LIBS} GTest::gtest GTest::gtest_main)
  stylecast_test_target(${name})
  if(A_RUNS)
    add_dependencies(${name} ${A_RUNS})
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration TIMEOUT ${A_TIMEOUT})
endfunction()

stylecast_unit_tests(bvh stylecast_motion)
stylecast_unit_tests(kinematics stylecast_motion)
stylecast_unit_tests(data stylecast_data)
stylecast_unit_tests(eval stylecast_eval)
stylecast_unit_tests(model stylecast_model stylecast_train)  # the model tests train small models
stylecast_unit_tests(train stylecast_train)
target_link_libraries(test_model PRIVATE nlohmann_json::nlohmann_json ZLIB::ZLIB)  # edits model.json, weights.bin
stylecast_unit_tests(tools stylecast_data stylecast_model_core)
if(TARGET test_tools)
  # The tools tests run build/bin/stylecast and read its --json output.
  add_dependencies(test_tools stylecast)
  target_link_libraries(test_tools PRIVATE nlohmann_json::nlohmann_json)
endif()
stylecast_unit_tests(transport stylecast_transport)
stylecast_unit_tests(bag stylecast_bag ZLIB::ZLIB)  # zlib: the test checks the CRCs itself
stylecast_unit_tests(view stylecast_view)
stylecast_unit_tests(runtime stylecast_runtime_torch)  # the Eigen path against libtorch
# The node's compute path allocates nothing per tick, counted by a malloc of the test's own: its
# own executable (replacing malloc is process-wide), not under a sanitizer (whose allocator it is).
if(NOT STYLECAST_SANITIZE)
  add_executable(test_steady_state steady_state/predictor_allocation_test.cpp)
  target_link_libraries(test_steady_state PRIVATE stylecast_runtime GTest::gtest GTest::gtest_main)
  stylecast_test_target(test_steady_state)
  gtest_discover_tests(test_steady_state DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit TIMEOUT 300)
endif()
stylecast_unit_tests(launch stylecast_launch)
if(TARGET stylecast_node)
  stylecast_unit_tests(node stylecast_node stylecast_runtime_torch)  # the --config reader, a Node in the test process
endif()
stylecast_unit_tests(render stylecast_render PkgConfig::CAIRO)  # cairo: reads the PNGs back
if(TARGET test_render)
  add_dependencies(test_render stylecast)  # render_cli_test runs build/bin/stylecast render
endif()

# Python clients decode what the C++ codec writes: python_decode.py runs the writer, then
# decodes every message type with the protoc-generated modules in build/python.
add_executable(transport_sample_writer integration/transport_sample_writer.cpp)
target_link_libraries(transport_sample_writer PRIVATE stylecast_transport stylecast_bag)  # bags: fuzz_bag seeds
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
  stylecast_integration_test(test_sim_integration sim/sim_integration_test.cpp TIMEOUT 120
    LIBS stylecast_transport nlohmann_json::nlohmann_json RUNS stylecast-sim)
endif()

# stylecast topic list|echo|hz: runs build/bin/stylecast against a publisher in the test
# (and, when it is built, against build/bin/stylecast-sim replaying a take).
stylecast_integration_test(test_topic_tools topic/topic_tools_test.cpp TIMEOUT 120
  LIBS stylecast_transport nlohmann_json::nlohmann_json RUNS stylecast)
if(TARGET stylecast-sim)
  target_compile_definitions(test_topic_tools PRIVATE STYLECAST_HAVE_SIM)
  add_dependencies(test_topic_tools stylecast-sim)
endif()

# Outside judge: Blender's BVH importer reads what we write; its pose bones match our FK.
add_test(NAME blender_bvh_import
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/blender_bvh_check.sh
                 ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${STYLECAST_DATA_DIR} ${CMAKE_CURRENT_BINARY_DIR}/blender)
set_tests_properties(blender_bvh_import PROPERTIES SKIP_RETURN_CODE 77 LABELS integration TIMEOUT 600)

# Outside judge of retargeting: Blender re-exports a take as another rig; eval bvh scores it as
# the original.
add_test(NAME blender_rig_retarget
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/blender_rig_check.sh
                 ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${STYLECAST_DATA_DIR} ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/blender_rig)
set_tests_properties(blender_rig_retarget PROPERTIES SKIP_RETURN_CODE 77 LABELS integration TIMEOUT 600)

# stylecast-node: multi-process tests with build/bin/stylecast-sim feeding the node.
if(TARGET stylecast-node AND TARGET stylecast-sim)
  stylecast_integration_test(test_node_integration node/node_integration_test.cpp TIMEOUT 120
    LIBS stylecast_transport stylecast_motion nlohmann_json::nlohmann_json
    RUNS stylecast stylecast-node stylecast-sim)  # stylecast: proxy
  # Outside judge of live retargeting and resampling: the Blender rig at 60 fps streamed through
  # the node beside the original take, both scored live by stylecast topic score.
  add_test(NAME blender_rig_stream
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/blender_rig_stream.sh
                   ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${STYLECAST_DATA_DIR} ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/blender_rig_stream)
  set_tests_properties(blender_rig_stream PROPERTIES SKIP_RETURN_CODE 77 LABELS integration TIMEOUT 300)
endif()

# stylecast launch: small launch files of sh/sleep processes (exit codes, signals, nothing left
# behind), and the Python example against a live simulator + node started by a launch file.
# (The demo tests also use stylecast-sim and -node when they are built.)
stylecast_integration_test(test_launch_integration launch/launch_integration_test.cpp TIMEOUT 120
  LIBS nlohmann_json::nlohmann_json RUNS stylecast)

add_test(NAME example_python_subscribe
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/launch/python_example_check.sh
                 ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/python ${STYLECAST_DATA_DIR})
set_tests_properties(example_python_subscribe PROPERTIES SKIP_RETURN_CODE 77 LABELS integration TIMEOUT 120)

# Replays of held-out recordings through stylecast-sim and stylecast-node: live scores against
# zero-velocity, the node against the offline model, a style switch, restarts of either process.
if(TARGET stylecast-node AND TARGET stylecast-sim)
  stylecast_integration_test(test_replay_integration replay/replay_integration_test.cpp TIMEOUT 180
    LIBS stylecast_transport stylecast_eval stylecast_data stylecast_model RUNS stylecast-node stylecast-sim)
endif()

# stylecast bag: a simulator and a node recorded, read by npm's @mcap/core (tests/judges, installed
# by scripts/setup), played into a second node; a recorder killed mid-chunk.
if(TARGET stylecast-node AND TARGET stylecast-sim)
  stylecast_integration_test(test_bag_integration bag/bag_integration_test.cpp TIMEOUT 180
    LIBS stylecast_bag nlohmann_json::nlohmann_json RUNS stylecast stylecast-node stylecast-sim)
endif()

# stylecast view: a simulator and a node behind the Foxglove WebSocket server; npm's
# @foxglove/ws-protocol client (tests/judges) subscribes and decodes with protobufjs; Debian's
# chromium (npm's playwright-core) loads the page, vendored into build/share/stylecast/web.
if(TARGET stylecast-node AND TARGET stylecast-sim)
  stylecast_integration_test(test_view_integration view/view_integration_test.cpp TIMEOUT 120
    LIBS nlohmann_json::nlohmann_json RUNS stylecast stylecast-node stylecast-sim stylecast_web_page)
endif()

# stylecast-ros1 (where Debian's ROS 1 is installed): a ROS master, a sim, a node and the bridge;
# ROS's own `rostopic echo` receives the MarkerArray; a take published as /tf (roscpp, this
# test) goes through the bridge into a node.
if(TARGET stylecast-ros1 AND TARGET stylecast-node AND TARGET stylecast-sim)
  stylecast_integration_test(test_ros1_integration ros1/ros1_bridge_test.cpp TIMEOUT 180
    LIBS stylecast_transport stylecast_ros1_markers yaml-cpp RUNS stylecast-ros1 stylecast-node stylecast-sim)
endif()

# Outside judge of the scene's schema: msgs/foxglove/*.proto are what npm's @foxglove/schemas
# (tests/judges) generates, byte for byte.
add_test(NAME foxglove_schemas_match_npm COMMAND node ${CMAKE_SOURCE_DIR}/scripts/foxglove-protos check
                                                 ${CMAKE_SOURCE_DIR}/msgs/foxglove)
set_tests_properties(foxglove_schemas_match_npm PROPERTIES SKIP_RETURN_CODE 77 LABELS integration TIMEOUT 60)

# Reliability: every fault kind of the simulator at up to 10 % at once, a flood of subject ids,
# stalled and slow subscribers (tests/integration/faults); the soak's 60 s smoke run is in
# bench/CMakeLists.txt (label soak).
if(TARGET stylecast-node AND TARGET stylecast-sim)
  stylecast_integration_test(test_faults_integration faults/faults_integration_test.cpp TIMEOUT 180
    LIBS stylecast_transport stylecast_motion nlohmann_json::nlohmann_json RUNS stylecast-node stylecast-sim)
endif()

# CURVE access control: stylecast keygen, a node with allow-lists, a listed and an unlisted
# stylecast-sim, subscribers with and without keys (docs/security.md).
if(TARGET stylecast-node AND TARGET stylecast-sim)
  stylecast_integration_test(test_security_integration security/security_integration_test.cpp TIMEOUT 120
    LIBS stylecast_transport RUNS stylecast stylecast-node stylecast-sim)
endif()

# Nothing lost, nothing twice, in order: 10,000 paced frames and bursts from
# build/bin/delivery_publisher to a subscriber in the test, over tcp loopback.
add_executable(delivery_publisher integration/transport/delivery_publisher.cpp)
target_link_libraries(delivery_publisher PRIVATE stylecast_transport)
stylecast_integration_test(test_delivery transport/delivery_test.cpp TIMEOUT 300
  LIBS stylecast_transport RUNS delivery_publisher)
# The handshake tests in tests/unit/transport play raw libzmq peers (PLAIN, forged keys).
target_link_libraries(test_transport PRIVATE cppzmq)

# Deployment: the node, the simulator and the front end load no libtorch, and only libraries of
# the Debian packages in scripts/robot-packages (the README's robot install line).
add_test(NAME deploy_robot_runtime
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/deploy/robot_runtime_check.sh
                 ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${CMAKE_SOURCE_DIR}/scripts/robot-packages ${CMAKE_SOURCE_DIR}/README.md)
set_tests_properties(deploy_robot_runtime PROPERTIES SKIP_RETURN_CODE 77 LABELS integration TIMEOUT 60)

# Installing: cmake --install into a temporary prefix, examples/cpp built against it with
# find_package(stylecast) and run against the installed node; CPack's Debian packages.
# The example is compiled as this build was: the same compiler, and the sanitizers when the
# installed libraries carry them.
set(example_flags "")
if(STYLECAST_SANITIZE)
  set(example_flags "-fsanitize=address,undefined")
endif()
add_test(NAME install_downstream
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/deploy/install_downstream_check.sh
                 ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR} ${STYLECAST_DATA_DIR} ${CMAKE_CXX_COMPILER} "${example_flags}")
set_tests_properties(install_downstream PROPERTIES SKIP_RETURN_CODE 77 LABELS integration TIMEOUT 180)
add_test(NAME debian_packages
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/deploy/debian_package_check.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
set_tests_properties(debian_packages PROPERTIES SKIP_RETURN_CODE 77 LABELS integration TIMEOUT 180)
