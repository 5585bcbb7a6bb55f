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
stylecast_unit_tests(tools stylecast_motion)
