# A program of your own against an installed stylecast (cmake --install, or the stylecast-dev
# package): find_package(stylecast) gives the client libraries as stylecast::<name>.
#   cmake -S examples/cpp -B build-example -DCMAKE_PREFIX_PATH=PREFIX && cmake --build build-example
# The test install_downstream (tests/integration/deploy/install_downstream_check.sh) does
# exactly this against a temporary prefix and runs it against a live node.
cmake_minimum_required(VERSION 3.22)
project(stylecast_window_listener LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(stylecast 0.1 REQUIRED)
add_executable(window_listener window_listener.cpp)
target_link_libraries(window_listener PRIVATE stylecast::transport)
