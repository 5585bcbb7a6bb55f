# stylecast-sim: replays motion-capture takes as live pose streams (build/bin/stylecast-sim).
# Everything but main.cpp is the static library stylecast_sim_core, so the unit tests exercise
# pacing, scenarios and fault injection without a process or a socket.
file(GLOB sim_core_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM sim_core_sources ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)

add_library(stylecast_sim_core STATIC ${sim_core_sources})
target_include_directories(stylecast_sim_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(stylecast_sim_core
  PUBLIC stylecast_transport stylecast_data stylecast_motion
  PRIVATE yaml-cpp nlohmann_json::nlohmann_json)

add_executable(stylecast-sim main.cpp)
target_link_libraries(stylecast-sim PRIVATE stylecast_sim_core CLI11::CLI11 Threads::Threads)
