# What `cmake --install build [--prefix P]` puts under a prefix, and the Debian packages CPack
# builds from it (`cpack --config build/CPackConfig.cmake`). Three components:
#   runtime  stylecast-node, stylecast-sim, stylecast (front end) and the shipped models as the
#            node reads them (model.json + weights.bin): no libtorch (package stylecast)
#   dev      the client libraries (static), their public headers, msgs/*.proto with their
#            descriptor set and Python modules, find_package(stylecast) and stylecast.pc
#            (package stylecast-dev)
#   ml       stylecast-ml (train, eval, predict, model) and the models' weights.pt: libtorch
#            (package stylecast-ml)
include(CMakePackageConfigHelpers)

set(STYLECAST_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/stylecast)

install(TARGETS stylecast-node stylecast-sim stylecast RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
install(TARGETS stylecast-ml RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT ml)

# The shipped models: the node's default is PREFIX/share/stylecast/models/bandai-locomotion.
install(DIRECTORY ${CMAKE_SOURCE_DIR}/models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/stylecast/models
        COMPONENT runtime FILES_MATCHING PATTERN "model.json" PATTERN "weights.bin" PATTERN "spread.json" PATTERN "README.md"
        PATTERN "train_log.csv" PATTERN "style-classifier" EXCLUDE)
# weights.pt of every model, and the style classifier (libtorch only: `stylecast eval style`).
install(DIRECTORY ${CMAKE_SOURCE_DIR}/models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/stylecast/models
        COMPONENT ml FILES_MATCHING PATTERN "weights.pt" PATTERN "classifier.json")

# Client libraries: what a program that talks to a node, or runs the network itself, links.
# Exported as stylecast::<name>; their PRIVATE dependencies (static libraries) are found again
# by stylecastConfig.cmake.
set(stylecast_exported motion:stylecast_motion msgs:stylecast_msgs transport:stylecast_transport data:stylecast_data
                       model_core:stylecast_model_core runtime:stylecast_runtime)
set(stylecast_export_targets)
foreach(pair ${stylecast_exported})
  string(REPLACE ":" ";" pair "${pair}")
  list(GET pair 0 short)
  list(GET pair 1 target)
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${short})
  list(APPEND stylecast_export_targets ${target})
endforeach()
install(TARGETS ${stylecast_export_targets} EXPORT stylecastTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT stylecastTargets NAMESPACE stylecast:: DESTINATION ${STYLECAST_CMAKE_DIR} COMPONENT dev)

# Public headers of the exported areas (the libtorch areas' headers stay out).
foreach(area common bvh kinematics data transport)
  install(DIRECTORY ${CMAKE_SOURCE_DIR}/lib/include/stylecast/${area} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/stylecast
          COMPONENT dev)
endforeach()
install(FILES ${CMAKE_SOURCE_DIR}/lib/include/stylecast/model/model_info.hpp
              ${CMAKE_SOURCE_DIR}/lib/include/stylecast/model/parameters.hpp
              ${CMAKE_SOURCE_DIR}/lib/include/stylecast/model/adapt_options.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/stylecast/model COMPONENT dev)
install(DIRECTORY ${CMAKE_SOURCE_DIR}/lib/include/stylecast/runtime DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/stylecast
        COMPONENT dev PATTERN "torch_predictor.hpp" EXCLUDE)
install(DIRECTORY ${STYLECAST_MSGS_GEN_DIR}/stylecast/msgs DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/stylecast
        COMPONENT dev FILES_MATCHING PATTERN "*.pb.h")

# The wire schemas: .proto files under their import path, the descriptor set, Python modules.
install(DIRECTORY ${CMAKE_SOURCE_DIR}/msgs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/stylecast/proto/stylecast/msgs
        COMPONENT dev FILES_MATCHING PATTERN "*.proto" PATTERN "foxglove" EXCLUDE)
# Foxglove's scene schemas (what stylecast view publishes on /stylecast/scene), under their own
# import path foxglove/.
install(DIRECTORY ${CMAKE_SOURCE_DIR}/msgs/foxglove DESTINATION ${CMAKE_INSTALL_DATADIR}/stylecast/proto COMPONENT dev
        FILES_MATCHING PATTERN "*.proto")
install(FILES ${STYLECAST_MSGS_DESCRIPTOR_SET} DESTINATION ${CMAKE_INSTALL_DATADIR}/stylecast/proto COMPONENT dev)
install(DIRECTORY ${STYLECAST_MSGS_PYTHON_DIR}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/stylecast/python COMPONENT dev)

configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/stylecastConfig.cmake.in
                              ${CMAKE_BINARY_DIR}/stylecastConfig.cmake INSTALL_DESTINATION ${STYLECAST_CMAKE_DIR}
                              PATH_VARS CMAKE_INSTALL_DATADIR)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/stylecastConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/stylecastConfig.cmake ${CMAKE_BINARY_DIR}/stylecastConfigVersion.cmake
        DESTINATION ${STYLECAST_CMAKE_DIR} COMPONENT dev)
configure_file(${CMAKE_CURRENT_LIST_DIR}/stylecast.pc.in ${CMAKE_BINARY_DIR}/stylecast.pc @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/stylecast.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig COMPONENT dev)

# Debian packages. The runtime's dependencies are the robot packages (scripts/robot-packages,
# checked against what the binaries load by the test deploy_robot_runtime).
file(STRINGS ${CMAKE_SOURCE_DIR}/scripts/robot-packages robot_packages REGEX "^[a-z0-9]")
string(REPLACE ";" ", " robot_depends "${robot_packages}")
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME stylecast)
set(CPACK_PACKAGE_VENDOR "stylecast")
set(CPACK_PACKAGE_CONTACT "stylecast developers <stylecast@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Style-conditioned human motion prediction node for robots (ZeroMQ, protobuf)")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL runtime dev ml)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_NAME stylecast)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_DEPENDS "${robot_depends}")
set(CPACK_DEBIAN_DEV_PACKAGE_NAME stylecast-dev)
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS
    "stylecast (= ${PROJECT_VERSION}), libeigen3-dev, libprotobuf-dev, protobuf-compiler, libzmq3-dev, cppzmq-dev, nlohmann-json3-dev, libopenblas-dev, zlib1g-dev")
set(CPACK_DEBIAN_ML_PACKAGE_NAME stylecast-ml)
set(CPACK_DEBIAN_ML_PACKAGE_DEPENDS "stylecast (= ${PROJECT_VERSION}), libtorch1.13, libgloo0, libcairo2")
set(CPACK_DEBIAN_PACKAGE_SECTION science)
include(CPack)
