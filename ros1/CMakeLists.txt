# stylecast-ros1: the bridge to ROS 1 (ros1/main.cpp). Built only where Debian's ROS 1 packages
# are installed (libroscpp-dev, libvisualization-msgs-dev, libtf2-msgs-dev: scripts/setup installs them); without
# them everything else builds and the bridge's test is not defined.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ROSCPP QUIET IMPORTED_TARGET roscpp)
find_path(VISUALIZATION_MSGS_INCLUDE_DIR visualization_msgs/MarkerArray.h)
find_path(TF2_MSGS_INCLUDE_DIR tf2_msgs/TFMessage.h)
if(ROSCPP_FOUND AND VISUALIZATION_MSGS_INCLUDE_DIR AND TF2_MSGS_INCLUDE_DIR)
  # markers.cpp: what goes out (MarkerArrays); tf_body.cpp: what comes in (a body in tf).
  add_library(stylecast_ros1_markers STATIC markers.cpp tf_body.cpp)
  target_include_directories(stylecast_ros1_markers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_include_directories(stylecast_ros1_markers SYSTEM PUBLIC ${VISUALIZATION_MSGS_INCLUDE_DIR} ${TF2_MSGS_INCLUDE_DIR})
  target_link_libraries(stylecast_ros1_markers PUBLIC stylecast_live PkgConfig::ROSCPP)
  add_executable(stylecast-ros1 main.cpp)
  target_link_libraries(stylecast-ros1 PRIVATE stylecast_ros1_markers stylecast_cli)
  install(TARGETS stylecast-ros1 RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT ros1)
  message(STATUS "ROS 1 found (roscpp ${ROSCPP_VERSION}): building stylecast-ros1")
else()
  message(STATUS "ROS 1 not found (libroscpp-dev, libvisualization-msgs-dev, libtf2-msgs-dev): stylecast-ros1 is not built")
endif()
