# The core library, one static target per area: lib/include/stylecast/<area>, lib/src/<area>.
# Areas that do not need libtorch never see its headers (compile time, and users' freedom).

function(stylecast_area target)
  cmake_parse_arguments(A "" "" "DIRS;DEPS;PRIVATE_DEPS" ${ARGN})
  set(sources)
  foreach(dir ${A_DIRS})
    file(GLOB dir_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/${dir}/*.cpp)
    list(APPEND sources ${dir_sources})
  endforeach()
  add_library(${target} STATIC ${sources})
  target_include_directories(${target} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(${target} PUBLIC ${A_DEPS} PRIVATE ${A_PRIVATE_DEPS})
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

# Formats, rotations, skeletons, forward kinematics, the canonical pose vector.
stylecast_area(stylecast_motion DIRS common bvh kinematics DEPS Eigen3::Eigen)
# Datasets: H3.6M exponential maps, SRNN test windows, directories of BVH takes.
stylecast_area(stylecast_data DIRS data DEPS stylecast_motion)
# Benchmarks' metrics and tables (Euler error, MPJPE, baselines).
stylecast_area(stylecast_eval DIRS eval DEPS stylecast_data PRIVATE_DEPS nlohmann_json::nlohmann_json)
