# build/bin/stylecast: the command-line front end, one file per command family. It links no
# libtorch; the commands that need it (train, eval, predict, model) are build/bin/stylecast-ml,
# which `stylecast` runs for them (main.cpp), so both are built together.
#
# stylecast_cli: what every command-line program here shares (run_app: exit codes and errors;
# subscription: subscribing from the command line), also used by ros1/stylecast-ros1.
add_library(stylecast_cli STATIC run_app.cpp subscription.cpp)
target_include_directories(stylecast_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(stylecast_cli PUBLIC stylecast_transport CLI11::CLI11)
set(front_sources main.cpp bvh_cmd.cpp topic_cmd.cpp score_cmd.cpp launch_cmd.cpp render_cmd.cpp
                  keygen_cmd.cpp proxy_cmd.cpp bag_cmd.cpp view_cmd.cpp)
set(ml_sources ml_main.cpp eval_cmd.cpp eval_bvh_cmd.cpp eval_spread_cmd.cpp style_eval_cmd.cpp train_cmd.cpp predict_cmd.cpp model_cmd.cpp)
add_executable(stylecast ${front_sources})
target_link_libraries(stylecast PRIVATE stylecast_cli stylecast_view stylecast_bag stylecast_render stylecast_launch stylecast_eval stylecast_transport
                                        stylecast_data stylecast_motion CLI11::CLI11 nlohmann_json::nlohmann_json)
add_executable(stylecast-ml ${ml_sources})
target_link_libraries(stylecast-ml PRIVATE stylecast_cli yaml-cpp stylecast_train stylecast_runtime stylecast_model stylecast_eval stylecast_render stylecast_data
                                           stylecast_motion CLI11::CLI11 nlohmann_json::nlohmann_json)
add_dependencies(stylecast stylecast-ml)
# stylecast launch: where ${data} looks (the same root the tests use, then data/ from scripts/fetch-data).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/launch_cmd.cpp PROPERTIES COMPILE_DEFINITIONS
  "STYLECAST_DATA_DIR=\"${STYLECAST_DATA_DIR}\";STYLECAST_SOURCE_DIR=\"${CMAKE_SOURCE_DIR}\"")
