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
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                              $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${target} PUBLIC ${A_DEPS} PRIVATE ${A_PRIVATE_DEPS})
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

# Formats, rotations, skeletons, forward kinematics, the canonical pose vector.
stylecast_area(stylecast_motion DIRS common bvh kinematics DEPS Eigen3::Eigen)
# Datasets: H3.6M exponential maps, SRNN test windows, directories of BVH takes.
stylecast_area(stylecast_data DIRS data DEPS stylecast_motion)
# Benchmarks' metrics and tables (Euler error, MPJPE, baselines).
stylecast_area(stylecast_eval DIRS eval DEPS stylecast_data PRIVATE_DEPS nlohmann_json::nlohmann_json)
# ZeroMQ PUB/SUB, the wire codec, topics, message <-> pose conversions. ZeroMQ stays private.
stylecast_area(stylecast_transport DIRS transport DEPS stylecast_motion stylecast_msgs PRIVATE_DEPS cppzmq)
# Bags: stylecast topics in MCAP files (mcap.dev), written and read here (no MCAP library in
# Debian); zstd compresses the chunks, zlib gives MCAP's CRC-32.
stylecast_area(stylecast_bag DIRS bag DEPS stylecast_transport PRIVATE_DEPS zstd::libzstd_shared ZLIB::ZLIB)
# `stylecast view`: the Foxglove WebSocket protocol and HTTP on one port, on Boost.Beast/Asio
# (header-only, private: no Boost header reaches a user of stylecast_view).
stylecast_area(stylecast_view DIRS view DEPS stylecast_transport stylecast_live stylecast_foxglove_msgs
               PRIVATE_DEPS stylecast_bag Boost::headers Threads::Threads nlohmann_json::nlohmann_json)
# The bus followed per subject: skeletons, forward kinematics of poses and windows (mm), for the
# live consumers (`topic score`, the view's 3-D scene).
stylecast_area(stylecast_live DIRS live DEPS stylecast_transport stylecast_eval)
# Launch files (parsing, variables) and the process supervisor of `stylecast launch`.
stylecast_area(stylecast_launch DIRS launch DEPS stylecast_motion PRIVATE_DEPS yaml-cpp)
# Pictures: stick figures of motions over time and error-curve plots, PNG via cairo (private).
# GLOBAL: tests/unit/render reads the PNGs back with cairo.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET GLOBAL cairo)
stylecast_area(stylecast_render DIRS render DEPS stylecast_motion PRIVATE_DEPS PkgConfig::CAIRO)

# The motion model. Two targets, so that what runs a trained network needs no libtorch:
# - stylecast_model_core (lib/src/model): model.json, weights.bin (parameters.hpp), world
#   poses <-> network rows. The node links this alone.
# - stylecast_model (lib/src/model/torch): the libtorch networks behind MotionModel and
#   StyleClassifier, weights.pt, adaptation in libtorch. libtorch is a private dependency: the
#   public headers of both are free of torch.
# zlib: CRC-32 of weights.bin, and weights.pt's ZIP structure and CRCs checked before libtorch
# reads it (weights_archive.hpp).
find_package(Torch REQUIRED)
stylecast_area(stylecast_model_core DIRS model DEPS stylecast_motion
               PRIVATE_DEPS nlohmann_json::nlohmann_json ZLIB::ZLIB)
stylecast_area(stylecast_model DIRS model/torch DEPS stylecast_model_core stylecast_data
               PRIVATE_DEPS ${TORCH_LIBRARIES} nlohmann_json::nlohmann_json ZLIB::ZLIB)
target_include_directories(stylecast_model PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/model)
# What the trainer may use of the model's insides: the torch networks behind MotionModel and
# StyleClassifier (lib/src/model/torch/internal). No other area links it.
add_library(stylecast_model_internal INTERFACE)
target_include_directories(stylecast_model_internal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/src/model/torch/internal)
# Gloo: data-parallel training (train/data_parallel.cpp) through libtorch's c10d process group,
# whose symbols are in libtorch; Debian's libgloo-dev gives its headers and library.
find_library(GLOO_LIBRARY gloo REQUIRED)
stylecast_area(stylecast_train DIRS train DEPS stylecast_model stylecast_eval
               PRIVATE_DEPS stylecast_model_internal ${TORCH_LIBRARIES} ${GLOO_LIBRARY} yaml-cpp
                            nlohmann_json::nlohmann_json)
# The node's runtime: per-subject MDP state, the Predictor seam (libtorch or Eigen), styles, log;
# free of the wire (node/wire.hpp converts messages).
# runtime/eigen_policy.cpp has Eigen route its float matrix products to BLAS (EIGEN_USE_BLAS):
# Debian's OpenBLAS picks AVX2/AVX-512 kernels at run time, which a portable -O3 build of
# Eigen's own kernels (SSE2) cannot; the same library libtorch already loads.
find_package(BLAS REQUIRED)
stylecast_area(stylecast_runtime DIRS runtime DEPS stylecast_model_core PRIVATE_DEPS BLAS::BLAS ${CMAKE_DL_LIBS})
# The libtorch Predictor (runtime/torch_predictor.hpp): the reference for tests and bench_node.
stylecast_area(stylecast_runtime_torch DIRS runtime/torch DEPS stylecast_runtime stylecast_model)
