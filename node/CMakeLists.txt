# stylecast-node: subscribes to pose/skeleton/style topics, publishes predictions and status.
# stylecast_node is the node as a library (node.hpp's Node, config.hpp's reader, wire.hpp's
# message edge of the runtime); the executable
# is its main() alone, so tests and bridges can run a Node in their own process.
add_library(stylecast_node STATIC config.cpp node.cpp wire.cpp)
target_include_directories(stylecast_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(stylecast_node PUBLIC stylecast_runtime stylecast_transport PRIVATE yaml-cpp CLI11::CLI11)
target_compile_definitions(stylecast_node PRIVATE
  STYLECAST_DEFAULT_MODEL="${CMAKE_SOURCE_DIR}/models/bandai-locomotion")

add_executable(stylecast-node main.cpp)
target_link_libraries(stylecast-node PRIVATE stylecast_node)
