cmake_minimum_required(VERSION 3.22)
project(stylecast VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(STYLECAST_BUILD_TESTS "Build the unit and integration tests" ON)
option(STYLECAST_BUILD_BENCH "Build the benchmarks (never run by the tests)" ON)
option(STYLECAST_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(STYLECAST_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only; docs/reliability.md)" OFF)

# Every binary lands in build/bin so the README, launch files and tests name one place.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

add_compile_options(-Wall -Wextra)
if(STYLECAST_SANITIZE)
  # -fno-sanitize-recover: undefined behaviour fails the test or fuzzer instead of printing
  # a line and going on.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  # Every executable carries the sanitizers' default options and the path of the leak
  # suppressions (tests/sanitizers/), so tests, the processes they start and the fuzzers all
  # run alike without any environment; ASAN_OPTIONS etc. still override.
  add_library(stylecast_sanitizer_options OBJECT tests/sanitizers/default_options.cpp)
  target_compile_definitions(stylecast_sanitizer_options PRIVATE
    STYLECAST_SANITIZER_DIR="${CMAKE_CURRENT_SOURCE_DIR}/tests/sanitizers")
  # BUILD_INTERFACE: not part of what an installed static library asks its users to link.
  link_libraries($<BUILD_INTERFACE:$<$<STREQUAL:$<TARGET_PROPERTY:TYPE>,EXECUTABLE>:stylecast_sanitizer_options>>)
endif()
if(STYLECAST_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "STYLECAST_FUZZ needs clang (libFuzzer), not ${CMAKE_CXX_COMPILER_ID}: "
                        "cmake --preset asan, or -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
endif()

include(GNUInstallDirs)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(Threads REQUIRED)
find_package(Protobuf REQUIRED)
find_package(cppzmq REQUIRED)
find_package(Boost 1.74 REQUIRED)  # Beast and Asio, header-only: stylecast view (lib/src/view)
find_package(zstd REQUIRED)  # MCAP bags: chunk compression (lib/src/bag)
find_package(ZLIB REQUIRED)  # weights.bin and weights.pt CRCs (lib), and their tests

# Where the tests and benchmarks look for ../shared/data (overridable, e.g. for a fetched copy).
set(STYLECAST_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Motion data root (bandai2/, h36m/)")

add_subdirectory(msgs)
add_subdirectory(lib)
add_subdirectory(tools)
add_subdirectory(sim)
add_subdirectory(node)
add_subdirectory(web)
add_subdirectory(ros1)
# cmake --install, find_package(stylecast), pkg-config, CPack's Debian packages (cmake/install.cmake).
include(cmake/install.cmake)

if(STYLECAST_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(STYLECAST_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(STYLECAST_FUZZ)
  # Coverage instrumentation for the libraries the fuzzers reach, not for the tests and tools
  # (10-15 % faster to build); only tests/fuzz links libFuzzer itself.
  foreach(fuzzed stylecast_motion stylecast_data stylecast_msgs stylecast_transport stylecast_launch stylecast_model
                 stylecast_train stylecast_node)
    target_compile_options(${fuzzed} PRIVATE -fsanitize=fuzzer-no-link)
  endforeach()
  add_subdirectory(tests/fuzz)
endif()
