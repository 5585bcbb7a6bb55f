# libFuzzer targets (STYLECAST_FUZZ=ON, clang): build-*/bin/fuzz_<reader>. Run them with
# scripts/fuzz, which seeds their corpora from the repository's and ../shared's real files;
# docs/reliability.md says what each covers.
if(NOT STYLECAST_SANITIZE)
  message(WARNING "STYLECAST_FUZZ without STYLECAST_SANITIZE: the fuzzers find crashes and broken "
                  "contracts, not memory errors or undefined behaviour (use the 'asan' preset)")
endif()

add_custom_target(stylecast_fuzzers)

function(stylecast_fuzzer name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer-no-link)  # header code inlined here counts too
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_dependencies(stylecast_fuzzers ${name})
endfunction()

stylecast_fuzzer(fuzz_bvh fuzz_bvh.cpp stylecast_motion)
stylecast_fuzzer(fuzz_codec fuzz_codec.cpp stylecast_transport stylecast_view)
stylecast_fuzzer(fuzz_launch fuzz_launch.cpp stylecast_launch)
stylecast_fuzzer(fuzz_bag fuzz_bag.cpp stylecast_bag)
# node/config.cpp through its library (stylecast_node), the trainer's reader through stylecast_train.
stylecast_fuzzer(fuzz_config fuzz_config.cpp stylecast_node stylecast_train)
stylecast_fuzzer(fuzz_model_dir fuzz_model_dir.cpp stylecast_model)
stylecast_fuzzer(fuzz_model_weights fuzz_model_dir.cpp stylecast_model)
target_compile_definitions(fuzz_model_weights PRIVATE STYLECAST_FUZZ_WEIGHTS)
# The node's reader of weights.bin and the Eigen network built from it (no libtorch).
stylecast_fuzzer(fuzz_node_weights fuzz_node_weights.cpp stylecast_runtime ZLIB::ZLIB)
foreach(target fuzz_model_dir fuzz_model_weights fuzz_node_weights)
  target_compile_definitions(${target} PRIVATE STYLECAST_FUZZ_MODEL_DIR="${CMAKE_SOURCE_DIR}/models/bandai-locomotion")
endforeach()
