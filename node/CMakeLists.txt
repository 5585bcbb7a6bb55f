# stylecast-node: subscribes to pose/skeleton/style topics, publishes predictions and status.
add_library(stylecast_node_config STATIC config.cpp)
target_include_directories(stylecast_node_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(stylecast_node_config PUBLIC stylecast_runtime PRIVATE yaml-cpp CLI11::CLI11)
target_compile_definitions(stylecast_node_config PRIVATE
  STYLECAST_DEFAULT_MODEL="${CMAKE_SOURCE_DIR}/models/bandai-locomotion")

add_executable(stylecast-node main.cpp)
target_link_libraries(stylecast-node PRIVATE stylecast_node_config stylecast_runtime)
