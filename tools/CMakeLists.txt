# build/bin/stylecast: the command-line front end. One file per command family.
file(GLOB tool_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(stylecast ${tool_sources})
target_link_libraries(stylecast PRIVATE stylecast_render stylecast_launch stylecast_train stylecast_model stylecast_eval stylecast_transport stylecast_data stylecast_motion CLI11::CLI11
                                        nlohmann_json::nlohmann_json)
# stylecast launch: where ${data} looks (the same root the tests use, then data/ from scripts/fetch-data).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/launch_cmd.cpp PROPERTIES COMPILE_DEFINITIONS
  "STYLECAST_DATA_DIR=\"${STYLECAST_DATA_DIR}\";STYLECAST_SOURCE_DIR=\"${CMAKE_SOURCE_DIR}\"")
