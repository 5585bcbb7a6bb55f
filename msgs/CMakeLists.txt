# stylecast_msgs: C++ code generated from msgs/*.proto, plus Python modules in build/python.
#
# The .proto files live flat in msgs/ but are compiled under the virtual path
# stylecast/msgs/ (protoc's --proto_path=<virtual>=<disk> mapping), so that C++ includes
# "stylecast/msgs/pose.pb.h", Python imports stylecast.msgs.pose_pb2 and the .proto files
# import each other as "stylecast/msgs/header.proto": one name for each file everywhere.
# protobuf_generate() cannot express that mapping, hence the custom commands.

set(stylecast_proto_names header geometry skeleton pose style prediction status)

set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(python_dir ${CMAKE_BINARY_DIR}/python)
set(proto_files)
set(cpp_sources)
set(cpp_headers)
set(python_sources)
foreach(name ${stylecast_proto_names})
  list(APPEND proto_files ${CMAKE_CURRENT_SOURCE_DIR}/${name}.proto)
  list(APPEND cpp_sources ${gen_dir}/stylecast/msgs/${name}.pb.cc)
  list(APPEND cpp_headers ${gen_dir}/stylecast/msgs/${name}.pb.h)
  list(APPEND python_sources ${python_dir}/stylecast/msgs/${name}_pb2.py)
endforeach()

set(protoc_paths --proto_path=stylecast/msgs=${CMAKE_CURRENT_SOURCE_DIR})
foreach(dir ${Protobuf_INCLUDE_DIRS})
  list(APPEND protoc_paths --proto_path=${dir})  # google/protobuf/timestamp.proto etc.
endforeach()

add_custom_command(
  OUTPUT ${cpp_sources} ${cpp_headers}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_dir}
  COMMAND protobuf::protoc ${protoc_paths} --cpp_out=${gen_dir} ${proto_files}
  DEPENDS ${proto_files} protobuf::protoc
  COMMENT "protoc: C++ for stylecast/msgs"
  VERBATIM)

# Foxglove's 3-D scene (foxglove.SceneUpdate and what it uses), generated from npm's
# @foxglove/schemas by scripts/foxglove-protos and committed: `stylecast view` publishes the scene
# in the schema Foxglove's 3D panel reads. Under their own import path, foxglove/.
file(GLOB foxglove_proto_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/foxglove/*.proto)
set(foxglove_cpp_sources)
set(foxglove_cpp_headers)
foreach(file ${foxglove_proto_files})
  get_filename_component(name ${file} NAME_WE)
  list(APPEND foxglove_cpp_sources ${gen_dir}/foxglove/${name}.pb.cc)
  list(APPEND foxglove_cpp_headers ${gen_dir}/foxglove/${name}.pb.h)
endforeach()
set(foxglove_protoc_paths --proto_path=foxglove=${CMAKE_CURRENT_SOURCE_DIR}/foxglove)
foreach(dir ${Protobuf_INCLUDE_DIRS})
  list(APPEND foxglove_protoc_paths --proto_path=${dir})
endforeach()
add_custom_command(
  OUTPUT ${foxglove_cpp_sources} ${foxglove_cpp_headers}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_dir}
  COMMAND protobuf::protoc ${foxglove_protoc_paths} --cpp_out=${gen_dir} ${foxglove_proto_files}
  DEPENDS ${foxglove_proto_files} protobuf::protoc
  COMMENT "protoc: C++ for foxglove (the 3-D scene of stylecast view)"
  VERBATIM)

add_library(stylecast_msgs STATIC ${cpp_sources} ${cpp_headers})
# Only the view links the scene's messages.
add_library(stylecast_foxglove_msgs STATIC ${foxglove_cpp_sources} ${foxglove_cpp_headers})
target_include_directories(stylecast_foxglove_msgs SYSTEM PUBLIC $<BUILD_INTERFACE:${gen_dir}>)
target_link_libraries(stylecast_foxglove_msgs PUBLIC protobuf::libprotobuf)
set_target_properties(stylecast_foxglove_msgs PROPERTIES POSITION_INDEPENDENT_CODE ON)
# SYSTEM: users of the messages get no warnings from generated headers.
target_include_directories(stylecast_msgs SYSTEM PUBLIC $<BUILD_INTERFACE:${gen_dir}>
                                                         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(stylecast_msgs PUBLIC protobuf::libprotobuf)
set_target_properties(stylecast_msgs PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Python clients: PYTHONPATH=build/python, then `from stylecast.msgs import pose_pb2`.
# stylecast and stylecast.msgs are namespace packages (no __init__.py), so another
# directory may add its own stylecast.* modules.
add_custom_command(
  OUTPUT ${python_sources}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${python_dir}
  COMMAND protobuf::protoc ${protoc_paths} --python_out=${python_dir} ${proto_files}
  DEPENDS ${proto_files} protobuf::protoc
  COMMENT "protoc: Python for stylecast/msgs"
  VERBATIM)
add_custom_target(stylecast_msgs_python ALL DEPENDS ${python_sources})

# The schemas as one binary FileDescriptorSet (imports included), for tools that decode the
# messages without generated code (MCAP readers, Foxglove); installed with the .proto files.
set(descriptor_set ${CMAKE_CURRENT_BINARY_DIR}/stylecast_msgs.fds)
add_custom_command(
  OUTPUT ${descriptor_set}
  COMMAND protobuf::protoc ${protoc_paths} --include_imports --descriptor_set_out=${descriptor_set} ${proto_files}
  DEPENDS ${proto_files} protobuf::protoc
  COMMENT "protoc: descriptor set of stylecast/msgs"
  VERBATIM)
add_custom_target(stylecast_msgs_descriptor_set ALL DEPENDS ${descriptor_set})
set(STYLECAST_MSGS_GEN_DIR ${gen_dir} PARENT_SCOPE)
set(STYLECAST_MSGS_DESCRIPTOR_SET ${descriptor_set} PARENT_SCOPE)
set(STYLECAST_MSGS_PYTHON_DIR ${python_dir} PARENT_SCOPE)
